#pragma once
// Generated scenes shared by tests and benchmarks.
#include <owt/soup.hpp>

#include <algorithm>
#include <cstdint>
#include <functional>

namespace owt_test {

inline uint64_t splitmix(uint64_t& x) {
  uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
inline double uniform(uint64_t& x) { return double(splitmix(x) >> 11) * (1.0 / 9007199254740992.0); }

/// A noisy height field of `cells` x `cells` cells of size `cell` cut into tiles x tiles tiles
/// that overlap by `overlap` cells; each tile has its own (unwelded) vertices, jittered by
/// `jitter` cells, with `noise` metres of height noise on height(x, y), and its own diagonal
/// pattern, like independently reconstructed photogrammetry tiles.
inline owt::TriangleSoup tiled_terrain(int cells, int tiles, int overlap, uint64_t seed, double cell, double jitter,
                                       double noise, const std::function<double(double, double)>& height) {
  owt::TriangleSoup s;
  const int per = cells / tiles;
  for (int ty = 0; ty < tiles; ++ty)
    for (int tx = 0; tx < tiles; ++tx) {
      const int i0 = std::max(0, tx * per - overlap), i1 = std::min(cells, (tx + 1) * per + overlap);
      const int j0 = std::max(0, ty * per - overlap), j1 = std::min(cells, (ty + 1) * per + overlap);
      uint64_t rng = seed * 1000003ULL + static_cast<uint64_t>(ty * tiles + tx);
      const uint32_t base = static_cast<uint32_t>(s.positions.size());
      const int w = i1 - i0 + 1;
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const double x = cell * (i + jitter * (uniform(rng) - 0.5)), y = cell * (j + jitter * (uniform(rng) - 0.5));
          s.positions.push_back({x, y, height(x, y) + noise * (uniform(rng) - 0.5)});
        }
      const int pattern = (ty * tiles + tx) % 3;
      for (int j = j0; j < j1; ++j)
        for (int i = i0; i < i1; ++i) {
          const uint32_t a = base + uint32_t((j - j0) * w + (i - i0)), b = a + 1, c = a + uint32_t(w) + 1,
                         d = a + uint32_t(w);
          const bool diag = pattern == 0 ? true : pattern == 1 ? false : (splitmix(rng) & 1);
          if (diag) {
            s.triangles.push_back({a, b, c});
            s.triangles.push_back({a, c, d});
          } else {
            s.triangles.push_back({a, b, d});
            s.triangles.push_back({b, c, d});
          }
        }
    }
  return s;
}

}  // namespace owt_test
