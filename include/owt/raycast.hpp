#pragma once
/// RayCaster: one Embree 3 BVH over a triangle soup, for the bakes and renders that read the
/// source surface (src/texture/raycast.cpp is the only translation unit that includes Embree).
#include <owt/soup.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>

namespace owt {

/// Nearest hit of a query: face index (-1 = none), distance and the barycentric weights of
/// corners 1 and 2 of that face.
struct RayHit {
  int32_t face = -1;
  float t = 0, b1 = 0, b2 = 0;
};

/// Embree scene over a soup. Coordinates are shifted by the soup's bbox centre so that float
/// precision holds far from the origin. Thread safe for queries after construction; the soup
/// must outlive nothing (positions are copied into Embree's buffers).
class RayCaster {
 public:
  /// Builds the BVH (in the calling TBB arena, so its thread limit bounds the build).
  /// Throws std::runtime_error when Embree cannot create a device.
  explicit RayCaster(const TriangleSoup& soup);
  ~RayCaster();
  RayCaster(const RayCaster&) = delete;
  RayCaster& operator=(const RayCaster&) = delete;
  /// For each point: rays along +normal and -normal from the point (length `dist`); the nearer
  /// hit wins. `packets`: rtcIntersect8 over groups of 8 queries, else rtcIntersect1.
  void nearest_both_ways(const Vec3* points, const Vec3* normals, std::size_t n, double dist, bool packets,
                         RayHit* out) const;
  /// First hit of each ray origin + t * direction, t in (0, max_t]; directions need not be unit.
  void first_hits(const Vec3* origins, const Vec3* directions, std::size_t n, double max_t, RayHit* out) const;
  /// True when this Embree build traces 8-wide packets natively.
  bool native_packets() const;
  /// BVH builds by this process so far (every RayCaster constructed), for the run report.
  static std::size_t builds();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace owt
