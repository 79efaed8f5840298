#pragma once
/// TriangleSoup: the raw, unrepaired input mesh. It may be non-manifold, self-intersecting,
/// contain duplicate or degenerate faces and overlapping tiles; nothing here assumes otherwise.
/// Coordinates are metres in the local frame of the production (relative to the SRS origin).
#include <owt/vec.hpp>

#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace owt {

/// A surface material. The texture image is referenced by path and decoded lazily
/// (see owt/image.hpp), so ingest of a large production does not decode every JPEG.
struct Material {
  std::string name;
  std::string texture_path;  ///< absolute path of the diffuse texture; empty = untextured
  std::array<float, 3> diffuse{1.f, 1.f, 1.f};
  /// Encoded image bytes (PNG/JPEG) when the texture is embedded (glTF); texture_path then
  /// only names it for messages.
  std::shared_ptr<const std::string> texture_data;
  bool textured() const { return texture_data || !texture_path.empty(); }
};

/// Indexed triangle soup with optional per-face material and per-corner UVs.
struct TriangleSoup {
  std::vector<Vec3> positions;
  std::vector<Tri> triangles;
  /// Per face material index into `materials`, or -1; empty or triangles.size().
  std::vector<int32_t> face_material;
  /// Per corner UV (3 per face, face-major); empty when the soup has no texture coordinates.
  std::vector<Vec2f> corner_uvs;
  std::vector<Material> materials;

  std::size_t num_vertices() const { return positions.size(); }
  std::size_t num_faces() const { return triangles.size(); }
  bool has_uvs() const { return !corner_uvs.empty(); }
  bool has_materials() const { return !face_material.empty(); }
  int32_t material_of(std::size_t f) const { return face_material.empty() ? -1 : face_material[f]; }
  Vec3 corner(std::size_t f, int k) const { return positions[triangles[f][k]]; }
  Box3 bbox() const;
  /// Total area of all faces (degenerate faces contribute 0).
  double area() const;
};

/// Concatenates soups (in order) into one: indices offset, materials shared when they have the
/// same name, texture path and data. Parts are copied in parallel.
TriangleSoup concatenate_soups(const std::vector<TriangleSoup>& parts);

/// Appends `other` to `dst`, offsetting indices and remapping materials (materials with the same
/// name and texture are shared). UVs/materials are padded when only one side has them.
void append_soup(TriangleSoup& dst, const TriangleSoup& other);

/// Keeps only faces whose centroid lies inside the XY rectangle [xmin,xmax]x[ymin,ymax];
/// drops unreferenced vertices. Returns the number of faces removed.
std::size_t crop_xy(TriangleSoup& soup, double xmin, double ymin, double xmax, double ymax);

/// The geometry (positions, triangles; no UVs or materials) of each face group: part g holds the
/// faces f with group[f] == g (in face order), with only the vertices they use. Faces whose group
/// is negative or >= groups belong to no part.
std::vector<TriangleSoup> split_by_face_group(const TriangleSoup& soup, const std::vector<int32_t>& group,
                                             std::size_t groups);

/// Removes vertices no face references and renumbers the faces.
void compact_vertices(TriangleSoup& soup);

/// Splits every edge longer than `max_edge` at its midpoint, longest first, in all the faces that
/// share it (edges are shared through vertex indices), until no edge is longer: longest-edge
/// bisection, so a closed indexed mesh stays closed (no T-junctions), orientation is kept and
/// angles stay bounded below by half the smallest input angle. Face materials are copied to both
/// halves, corner UVs interpolated. Returns the number of edges split. Throws UsageError when
/// `max_edge` is not > 0 or when the result would exceed `max_faces` faces.
std::size_t bisect_long_edges(TriangleSoup& soup, double max_edge, std::size_t max_faces = 1u << 24);

}  // namespace owt
