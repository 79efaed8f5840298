#pragma once
/// Sampled surface distances (docs/quality.md "Distance"): area-uniform deterministic samples and
/// symmetric nearest-surface distances through an AABB tree (CGAL, inside src/measure only).
/// Used by the stages that report how far a result lies from what it came from (low-poly
/// models vs the remeshed surface, simplified vs dense) and by `owtbuild eval`.
#include <owt/soup.hpp>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace owt {

struct DistanceParams {
  double samples_per_m2 = 50;       ///< area-uniform sample density on each surface
  std::size_t max_samples = 2000000;  ///< per surface; density is lowered to fit
  uint64_t seed = 1;                ///< deterministic sampling
  /// Surfaces with more faces are searched tile by tile (XY tiles of about this many faces, so
  /// the search trees' memory follows the tile, not the surface; the distances are the same).
  /// 0 = one tree over the whole surface.
  std::size_t tile_faces = 1000000;
  int threads = 0;
};

struct DistanceStats {
  double mean = 0, rms = 0, median = 0, p90 = 0, p95 = 0, max = 0;  ///< percentiles by nearest rank
  std::size_t samples = 0;
};

struct SymmetricDistance {
  DistanceStats a_to_b, b_to_a, both;  ///< both = the union of the two sample sets
};

/// Symmetric nearest-surface distance between two triangle soups (area-uniform samples on
/// each, exact point-triangle distances through an AABB tree). Throws UsageError on an empty soup.
SymmetricDistance symmetric_distance(const TriangleSoup& a, const TriangleSoup& b,
                                     const DistanceParams& params = {});

/// Distance from each point to the nearest face of `target` (+inf when it has no face of
/// positive area), through XY tiles of about `tile_faces` faces when it has more (0 = one tree).
std::vector<double> nearest_distances(const TriangleSoup& target, const std::vector<Vec3>& points,
                                      std::size_t tile_faces = 1000000, int threads = 0);

/// The area-uniform samples symmetric_distance takes on its first surface (params.samples_per_m2,
/// max_samples, seed). Throws UsageError on a surface without area.
std::vector<Vec3> surface_samples(const TriangleSoup& soup, const DistanceParams& params = {});

/// Distance from each of `points` to the nearest face of `capture` among those whose bounding
/// box meets the points' box grown by `margin` (m) on every side: "is there captured surface
/// where the model puts one". With no such face every distance is +inf. Throws UsageError on a
/// negative margin.
DistanceStats distance_to_nearby_faces(const std::vector<Vec3>& points, const TriangleSoup& capture, double margin,
                                       const DistanceParams& params = {});

/// Area-uniform deterministic sample points on a soup (for measures and tests).
std::vector<Vec3> sample_surface(const TriangleSoup& soup, std::size_t count, uint64_t seed);

/// Statistics of a set of distances (nearest-rank median, p90, p95; mean/rms/max). Empty input gives zeros.
DistanceStats distance_stats(std::vector<double> distances);

}  // namespace owt
