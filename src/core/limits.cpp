// Process-wide resource limits: the memory budget (from --max-memory) and the thread bound.
#include <owt/limits.hpp>
#include <owt/report.hpp>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <thread>

namespace owt {

namespace {
std::atomic<double> g_budget{0};
}

double memory_budget_bytes() {
  double b = g_budget.load();
  if (b > 0) return b;
  double ram = physical_memory_bytes();
  // Unknown RAM: a conservative 4 GiB.
  return ram > 0 ? 0.75 * ram : 4.0 * 1024 * 1024 * 1024;
}

void set_memory_budget_bytes(double bytes) { g_budget.store(bytes > 0 && std::isfinite(bytes) ? bytes : 0); }

std::string format_bytes(double bytes) {
  static const char* units[] = {"B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  int u = 0;
  double v = bytes;
  while (std::fabs(v) >= 1024 && u < 6) {
    v /= 1024;
    ++u;
  }
  char buf[64];
  if (u == 0) std::snprintf(buf, sizeof buf, "%.0f B", v);
  else std::snprintf(buf, sizeof buf, "%.3g %s", v, units[u]);
  return buf;
}

int max_threads() {
  unsigned hw = std::thread::hardware_concurrency();
  return int(std::clamp<unsigned>(4 * std::max(hw, 1u), 4u, 256u));
}

int clamp_threads(int requested, std::string* warning) {
  if (requested <= 0) return 0;
  const int cap = max_threads();
  if (requested <= cap) return requested;
  if (warning)
    *warning = "--threads " + std::to_string(requested) + " is more than " + std::to_string(cap) +
               " (4 x the " + std::to_string(std::thread::hardware_concurrency()) +
               " hardware threads, at most 256); using " + std::to_string(cap);
  return cap;
}

}  // namespace owt
