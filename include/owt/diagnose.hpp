#pragma once
/// Mesh diagnostics over a raw triangle soup, without repairing it (`owtbuild info`).
///
/// Definitions (all on vertex indices as stored, no welding):
///  - edge: unordered pair of vertex indices used by a face side;
///  - boundary edge: used by exactly 1 face; non-manifold edge: used by 3 or more faces;
///  - inconsistent edge: a 2-face edge traversed in the same direction by both faces
///    (a flipped neighbour);
///  - non-manifold vertex: a vertex whose incident faces form more than one fan when walked
///    across manifold edges (bowtie), counted once per vertex;
///  - component: faces connected through shared vertices;
///  - degenerate face: repeated vertex index or zero area (exactly collinear corners);
///  - duplicate face: same vertex set as an earlier face (each extra copy counts once);
///  - self-intersecting pair: two non-degenerate faces whose triangles intersect other than in a
///    shared vertex or along a shared edge (exact predicates).
#include <owt/soup.hpp>

#include <cstddef>

namespace owt {

struct InspectParams {
  bool self_intersections = true;  ///< the most expensive test; can be switched off
  int threads = 0;                 ///< 0 = all cores
};

struct MeshDiagnostics {
  std::size_t vertices = 0, faces = 0;
  std::size_t components = 0;
  std::size_t boundary_edges = 0, boundary_loops = 0;
  std::size_t nonmanifold_edges = 0, nonmanifold_vertices = 0, inconsistent_edges = 0;
  std::size_t degenerate_faces = 0, duplicate_faces = 0;
  std::size_t unreferenced_vertices = 0;
  std::size_t self_intersecting_pairs = 0;
  std::size_t largest_component_faces = 0;
  double area_m2 = 0;
  bool closed = false;  ///< no boundary and no non-manifold edge, at least one face
  Box3 bbox;
  double seconds_topology = 0, seconds_self_intersections = 0;
};

/// Computes every measure above. Precondition: face indices < positions.size().
MeshDiagnostics inspect(const TriangleSoup& soup, const InspectParams& params = {});

/// Only the self-intersecting pair count (CGAL box intersection + exact triangle tests).
std::size_t count_self_intersecting_pairs(const TriangleSoup& soup, int threads = 0);

}  // namespace owt
