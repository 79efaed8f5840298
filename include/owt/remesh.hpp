#pragma once
/// Remeshing (`owtbuild remesh`): turns the raw, open, overlapping, partly flipped triangle soup
/// into one clean, single-sided, manifold surface (see docs/remesh.md).
///
///  1. unsigned distance narrow band over the soup at `voxel_size` (exact point-triangle
///     distances per 8^3 leaf, or OpenVDB's meshToVolume), stored in sparse OpenVDB grids;
///  2. a sign per band voxel that survives flipped faces and duplicate overlapping sheets;
///  3. single-sided marching cubes on the sparse band, triangles only where the zero crossing
///     is backed by input surface (unsigned distance at the crossing <= surface_gate voxels);
///  4. cleanup: fan splitting at pinched vertices, largest connected component (+ optional
///     components above a size), halfedge mesh.
#include <owt/mesh.hpp>
#include <owt/soup.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace owt {

enum class SignMethod {
  /// Per voxel: the `sign_neighbours` nearest faces vote on the normal direction (sign-blind
  /// principal axis, oriented by area-weighted majority), faces far from that axis are dropped,
  /// a plane is fitted to the remaining centroids and the sign (and value) is taken from it.
  plane_vote,
  /// Generalized winding number of the (locally re-oriented) soup, evaluated with a
  /// Barnes-Hut style tree (dipole far field, exact solid angles near).
  winding_number,
};

/// Where plane_vote puts the plane of each voxel (docs/remesh.md, "Plane fit").
enum class PlaneFit {
  /// Through the area-weighted centroids of the voted faces: averages vertex noise of small
  /// faces away, but on the large facets of decimated photogrammetry exports it cuts across
  /// their creases (centimetres off, and it steps where the set of nearest faces changes).
  centroids,
  /// Through the points of the voted faces nearest to the voxel, with weights that fall to
  /// zero at the k-th nearest face (so the fit changes continuously from voxel to voxel): the
  /// surface follows the input's facets to a millimetre, noise included.
  nearest_points,
};

enum class BandMethod {
  /// Own rasterisation: per 8^3 leaf, exact point-triangle distances inside each face's box
  /// grown by the band width, pruned by plane and box lower bounds. Only the voxels the sign
  /// step needs are computed. Same distances as `openvdb`, several times faster.
  exact,
  /// openvdb::tools::meshToVolume with UNSIGNED_DISTANCE_FIELD (kept for comparison).
  openvdb,
};

struct RemeshParams {
  double voxel_size = 0.05;       ///< metres; must be > 0
  int sign_neighbours = 8;        ///< faces per voxel for plane_vote (>= 3)
  SignMethod sign = SignMethod::plane_vote;  ///< see docs/remesh.md for the comparison
  PlaneFit plane_fit = PlaneFit::centroids;  ///< plane_vote only; see PlaneFit
  BandMethod band = BandMethod::exact;       ///< how the unsigned distance band is computed
  /// Triangles are emitted only where the unsigned distance at every crossing of a cell's
  /// polygon is <= surface_gate * voxel_size (open rims end cleanly, nothing is invented).
  double surface_gate = 1.0;
  /// Outlier cut for the normal vote: faces whose normal makes more than this angle (degrees)
  /// with the voted axis (either direction) do not enter the plane fit.
  double outlier_angle_deg = 50.0;
  /// Besides the largest component, also keep every component with more faces than this
  /// (0 = keep only the largest).
  std::size_t keep_components_above = 0;
  /// Memory budget in bytes for the remesh; 0 = 75% of physical memory. A voxel size whose
  /// estimate (estimate_remesh_memory) exceeds it is refused with a UsageError.
  double max_memory_bytes = 0;
  /// Build the halfedge mesh (RemeshResult::mesh). false: only RemeshResult::soup, the same
  /// surface as an indexed soup (the run's path: the simplifier reads it block by block, and a
  /// 30M-face halfedge mesh would cost about 3 GB).
  bool halfedge_mesh = true;
  int threads = 0;  ///< 0 = all cores
};

struct RemeshResult {
  SurfaceMesh mesh;    ///< the surface (when RemeshParams::halfedge_mesh)
  TriangleSoup soup;   ///< the surface as an indexed, manifold soup (when not halfedge_mesh)
  std::size_t band_voxels = 0;          ///< voxels of the unsigned distance band (openvdb: its
                                        ///< whole narrow band; exact: the voxels within
                                        ///< (surface_gate + 1) voxels, = signed_voxels)
  std::size_t signed_voxels = 0;        ///< voxels that received a sign (near the surface)
  std::size_t faces_before_cleanup = 0; ///< marching cubes triangles after gating
  std::size_t faces_gated = 0;          ///< marching cubes triangles refused by the gate
  std::size_t faces_pinch_removed = 0;  ///< triangles removed to resolve pinched vertices
  std::size_t components_before = 0;
  std::size_t components_dropped = 0;
  std::size_t faces_dropped = 0;        ///< faces in dropped components (floaters, sinkers)
  std::size_t faces = 0, vertices = 0;  ///< of the final mesh
  double estimated_memory_bytes = 0;
  double seconds_band = 0, seconds_sign = 0, seconds_mc = 0, seconds_cleanup = 0;
  std::vector<std::string> warnings;
};

/// Names as on the command line and in report.json ("plane_vote", "winding_number"; "exact", "openvdb").
const char* to_string(SignMethod method);
const char* to_string(BandMethod method);
const char* to_string(PlaneFit fit);  ///< "centroids", "nearest_points"

/// Runs the whole stage. Throws UsageError for bad parameters (non-positive voxel, a voxel size
/// whose memory estimate exceeds the budget — the message names a voxel size that fits — or a
/// grid too large for the index range). An empty soup gives an empty mesh and a warning.
RemeshResult remesh(const TriangleSoup& soup, const RemeshParams& params = {});

/// Estimated peak bytes remesh() needs for `soup` at voxel size `voxel` (from the soup's area
/// and face count; the band is sparse, so memory grows with area / voxel^2, not with volume).
double estimate_remesh_memory(const TriangleSoup& soup, double voxel);

/// The smallest voxel size (rounded up to 5 mm) whose memory estimate fits `budget_bytes`.
double voxel_size_for_memory(const TriangleSoup& soup, double budget_bytes);

}  // namespace owt
