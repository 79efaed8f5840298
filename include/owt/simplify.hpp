#pragma once
/// Simplification (`owtbuild simplify`, the stage after the remesh): bounded-error,
/// feature-preserving halfedge collapse (OpenMesh Decimater) that turns the voxel-rate remesh
/// into a mesh whose size follows its shape (see docs/simplify.md).
///
///  - priority: Garland-Heckbert quadric of the collapse (OpenMesh ModQuadric);
///  - hard bounds, each checked on every collapse:
///    * distance: every vertex of the dense input stays within `max_error` of the simplified
///      surface (the removed vertices are carried with the face nearest to them and re-tested,
///      as in OpenMesh's ModHausdorff); simplified vertices are dense vertices, so the
///      simplified surface stays on the dense one up to the chord error the same test bounds;
///    * triangle quality: every triangle a collapse creates has its smallest angle >=
///      `min_angle_deg`, or no smaller than the smallest angle of the triangles it replaces;
///    * orientation: no face normal turns by more than `max_normal_change_deg` in one collapse
///      (no flipped faces);
///    * self-intersection: no triangle a collapse creates crosses another face (a local test
///      through a hash grid of face boxes; `prevent_self_intersections`);
///    * creases: edges whose dihedral angle exceeds `crease_angle_deg` are features; a vertex on
///      a crease moves only along the crease;
///    * boundaries: a boundary vertex collapses only along its boundary edge (the loop stays
///      within `max_error` of where it was); topology checks of OpenMesh keep the mesh manifold.
///  - blocks: the mesh is cut into square XY blocks on a grid fixed in its frame, each
///    simplified on its own (in parallel) with its border vertices locked; then again over the
///    grid shifted by half a block; then the same two grids again over the result, the last
///    pass moving only the vertices the third had to lock. The removed vertices stay carried
///    across the passes, so the bound holds over all of them. The result does not depend on the thread
///    count; faces and equal-cost collapses are taken in an order fixed by their positions, so
///    a crop of the same dense surface is simplified like the whole away from its edge.
#include <owt/mesh.hpp>

#include <cstddef>
#include <string>
#include <vector>

namespace owt {

struct SimplifyParams {
  /// Largest distance (metres) between the dense and the simplified surfaces, both directions;
  /// 0 = half of `voxel_size`.
  double max_error = 0;
  /// Voxel size of the remesh (metres); only used for the default of `max_error`.
  double voxel_size = 0.05;
  /// Smallest angle (degrees) of a triangle created by a collapse (unless it replaces a
  /// triangle that was already worse). 0 = no bound.
  double min_angle_deg = 10;
  /// Largest turn of a face normal in one collapse (degrees); keeps faces from flipping.
  double max_normal_change_deg = 45;
  /// Edges with a dihedral angle above this (degrees) are creases that collapses keep;
  /// 180 = no crease edges.
  double crease_angle_deg = 60;
  /// Side (metres) of the square XY blocks the surface is simplified in, on a grid fixed in the
  /// mesh's frame (lines at multiples of it, then shifted by half); 0 = 100 voxels (5 m at the
  /// default voxel). Blocks much smaller than the buildings cost faces (docs/simplify.md).
  double block_size = 0;
  /// Refuse a collapse when one of the triangles it creates would cross another face of the
  /// surface (a hash grid of face boxes, cells of 4 * max_error; coplanar overlaps are not seen).
  bool prevent_self_intersections = true;
  /// Where the RMS bound (a fifth of `max_error`) is kept: false = over the dense points of each
  /// collapse's ring; true = over all the dense points of each block of each pass (a budget the
  /// whole block shares). Per block gives 40-55 % fewer faces at the same RMS target, but the
  /// segmentation of real captures is tuned on the per-ring result (docs/simplify.md).
  bool rms_per_block = false;
  int threads = 0;  ///< 0 = all cores
};

struct SimplifyResult {
  SurfaceMesh mesh;
  std::size_t faces_before = 0, faces_after = 0;
  std::size_t vertices_before = 0, vertices_after = 0;
  std::size_t blocks = 1;              ///< blocks of the first pass
  std::size_t crease_edges = 0;        ///< dense edges marked as creases
  double max_error = 0;                ///< the bound used (metres)
  double seconds_blocks = 0;  ///< the first two block passes (over the dense surface)
  double seconds_final = 0;   ///< the last two block passes
};

/// Simplifies `dense` (a manifold, consistently oriented mesh, e.g. the remesh output; it may
/// have boundaries and several components). Throws UsageError for bad parameters
/// (max_error < 0, voxel_size <= 0 when max_error is 0, angles outside their range, threads < 0).
/// An empty mesh gives an empty mesh.
SimplifyResult simplify(const SurfaceMesh& dense, const SimplifyParams& params = {});

/// The same over an indexed soup (built with mesh_from_soup: throws InputError when it is not
/// an oriented 2-manifold).
SimplifyResult simplify(const TriangleSoup& dense, const SimplifyParams& params = {});

/// Smallest interior angle of a triangle, in degrees (0 for a degenerate one).
double min_triangle_angle_deg(const Vec3& a, const Vec3& b, const Vec3& c);

}  // namespace owt
