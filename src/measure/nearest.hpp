#pragma once
/// Internal to libowt (src/measure, used by src/eval too): nearest-triangle queries on a soup (CGAL AABB tree behind a pimpl, so
/// CGAL stays inside src/measure/distance.cpp), and the counter-based random numbers of the samplers. The texture measures (texture.cpp) take the true surface point
/// and face of each sample from it (closest point + face index, see docs/quality.md).
#include <owt/soup.hpp>

#include "core/hash.hpp"

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

namespace owt::measure_detail {

using hash_detail::mix64;
/// Counter-based random numbers (SplitMix64 finaliser): the same value in [0, 1) for a
/// (seed, index, stream) whatever the thread count or the platform's <random>.
inline double unit_random(uint64_t seed, uint64_t index, uint64_t stream) {
  const uint64_t h = mix64(mix64(seed * 0x2545F4914F6CDD1Dull + stream) ^ index);
  return static_cast<double>(h >> 11) * (1.0 / 9007199254740992.0);
}

class NearestTriangle {
 public:
  /// Builds the tree over the non-degenerate faces of `soup`. The triangles are copied (shifted
  /// to a local origin for precision), so `soup` need not outlive this object.
  explicit NearestTriangle(const TriangleSoup& soup);
  ~NearestTriangle();
  NearestTriangle(const NearestTriangle&) = delete;
  NearestTriangle& operator=(const NearestTriangle&) = delete;

  /// True when the soup had no face of positive area (every query then returns +inf).
  bool empty() const;

  struct Hit {
    double distance = 0;
    std::size_t face = 0;  ///< index into the soup's triangles
    Vec3 point;            ///< closest point on the surface
  };
  Hit nearest(const Vec3& p) const;
  /// Distance of each point to the surface, in parallel (`threads` 0 = all cores).
  std::vector<double> distances(const std::vector<Vec3>& points, int threads) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// Runs body(i) for i in [0,n) on `threads` workers (0 = all cores) with TBB.
void parallel_for_index(std::size_t n, int threads, const std::function<void(std::size_t, std::size_t)>& body);

}  // namespace owt::measure_detail
