#pragma once
/// Small key-packing and hashing helpers shared by the sources of libowt and libowt_eval
/// (internal header): edge keys of index pairs and the SplitMix64 finaliser.
#include <algorithm>
#include <cstdint>

namespace owt::hash_detail {

/// Two 32-bit values in one 64-bit key, `hi` in the upper half: keys sort by hi, then lo.
inline uint64_t pack_pair(uint32_t hi, uint32_t lo) { return (uint64_t(hi) << 32) | uint64_t(lo); }

/// Key of the directed edge u -> v; the opposite half-edge is edge_key(v, u).
inline uint64_t edge_key(uint32_t u, uint32_t v) { return pack_pair(u, v); }

/// Key of the undirected edge {u, v}: the same for (u, v) and (v, u).
inline uint64_t undirected_edge_key(uint32_t u, uint32_t v) { return pack_pair(std::min(u, v), std::max(u, v)); }

/// SplitMix64 finaliser: a well-mixed 64-bit hash of `x`, the same on every platform.
inline uint64_t mix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

}  // namespace owt::hash_detail
