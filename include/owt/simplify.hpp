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
///  - parallel: with more than one block, the mesh is cut into XY blocks, each simplified on its
///    own with its border vertices locked, then the whole mesh once more with the removed
///    vertices of the first pass still carried (so the bound holds over both passes).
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
  /// Faces per block of the first, parallel pass; meshes with fewer faces (or threads = 1)
  /// are simplified in one pass.
  std::size_t block_faces = 250000;
  /// Refuse a collapse when one of the triangles it creates would cross another face of the
  /// surface (a hash grid of face boxes, cells of 4 * max_error; coplanar overlaps are not seen).
  bool prevent_self_intersections = true;
  int threads = 0;  ///< 0 = all cores
};

struct SimplifyResult {
  SurfaceMesh mesh;
  std::size_t faces_before = 0, faces_after = 0;
  std::size_t vertices_before = 0, vertices_after = 0;
  std::size_t blocks = 1;              ///< blocks of the first pass (1 = single pass)
  std::size_t crease_edges = 0;        ///< dense edges marked as creases
  double max_error = 0;                ///< the bound used (metres)
  double seconds_blocks = 0, seconds_final = 0;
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
