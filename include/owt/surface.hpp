#pragma once
/// Surface: the clean (remeshed, and once simplified) mesh that every stage after the remesh
/// reads and annotates. Its face adjacency is built once here; segmentation writes its per-face
/// label / segment / building arrays and its planes (with their wall / roof types) into it, and
/// the texture, plane-atlas and low-poly stages read those same decisions.
#include <owt/adjacency.hpp>
#include <owt/segment.hpp>
#include <owt/soup.hpp>

namespace owt {

struct Surface {
  TriangleSoup mesh;          ///< manifold, consistently oriented; positions and triangles only
  FaceAdjacency adjacency;    ///< face_adjacency(mesh), built once by make_surface
  Segmentation segmentation;  ///< empty until the segment stage ran
  bool segmented() const { return segmentation.label.size() == mesh.num_faces() && mesh.num_faces() > 0; }
};

/// Wraps a clean mesh: builds its face adjacency (`threads` 0 = all cores).
Surface make_surface(TriangleSoup mesh, int threads = 0);

}  // namespace owt
