#pragma once
/// SurfaceMesh: the clean halfedge mesh (OpenMesh, double precision points) that every stage
/// after remeshing works on. Only manifold, consistently oriented surfaces are stored in it;
/// raw input stays a TriangleSoup (owt/soup.hpp).
#include <owt/soup.hpp>

#include <OpenMesh/Core/Mesh/TriMesh_ArrayKernelT.hh>

#include <cstddef>
#include <string>

namespace owt {

/// OpenMesh traits: double precision points and normals (coordinates are metres in the local
/// frame of the production, which can be kilometres from the origin).
struct SurfaceMeshTraits : public OpenMesh::DefaultTraits {
  typedef OpenMesh::Vec3d Point;
  typedef OpenMesh::Vec3d Normal;
};
using SurfaceMesh = OpenMesh::TriMesh_ArrayKernelT<SurfaceMeshTraits>;

/// Manifoldness of an indexed soup, on vertex indices as stored (no welding).
struct ManifoldCheck {
  std::size_t boundary_edges = 0;        ///< edges used by exactly one face
  std::size_t nonmanifold_edges = 0;     ///< edges used by 3 or more faces
  std::size_t inconsistent_edges = 0;    ///< 2-face edges traversed in the same direction by both
  std::size_t nonmanifold_vertices = 0;  ///< vertices whose faces form more than one fan
  std::size_t degenerate_faces = 0;      ///< faces with a repeated vertex index
  std::size_t components = 0;            ///< faces connected through shared edges
  bool manifold() const {
    return nonmanifold_edges == 0 && inconsistent_edges == 0 && nonmanifold_vertices == 0 &&
           degenerate_faces == 0;
  }
};
/// Counts the defects above. Precondition: indices < positions.size().
ManifoldCheck check_manifold(const TriangleSoup& soup);

/// Builds the halfedge mesh (positions, faces; UVs and materials are not carried).
/// Throws owt::InputError (file "mesh") when the soup is not an oriented 2-manifold
/// (see check_manifold) or an index is out of range.
SurfaceMesh mesh_from_soup(const TriangleSoup& soup);

/// Positions and triangles of the mesh (deleted elements skipped, vertices renumbered).
TriangleSoup soup_from_mesh(const SurfaceMesh& mesh);

}  // namespace owt
