#pragma once
/// Resource limits of one owtbuild process: the memory budget that bounds what is read and
/// decoded (files, texture images), and the bound on worker threads.
#include <cstdint>
#include <string>

namespace owt {

/// The process-wide memory budget in bytes: the value set by set_memory_budget_bytes (from
/// `--max-memory`), or 75 % of physical RAM when none was set. Readers use it to refuse inputs
/// before allocating for them: a file larger than half the budget (read_file_bytes), an image whose
/// decode needs more than half the budget, and all textures of a mesh together beyond half the
/// budget (load_textures).
double memory_budget_bytes();
/// Sets the budget (bytes > 0), or restores the default (bytes <= 0).
void set_memory_budget_bytes(double bytes);

/// A human-readable size with binary units and 3 significant digits: "12.9 GiB", "512 B".
std::string format_bytes(double bytes);

/// The largest sensible `--threads`: 4 x the hardware threads, at most 256 (and at least 4).
int max_threads();
/// `requested` clamped to [0, max_threads()] (0 = all cores, unchanged). When it had to be
/// lowered, `warning` (if not null) receives a one-line explanation naming both numbers.
int clamp_threads(int requested, std::string* warning);

}  // namespace owt
