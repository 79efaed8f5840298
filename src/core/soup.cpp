// TriangleSoup helpers: bounding box, area, concatenation, XY crop, vertex compaction.
#include <owt/soup.hpp>

#include <map>
#include <tuple>

namespace owt {

Box3 TriangleSoup::bbox() const {
  Box3 b;
  for (const Vec3& p : positions) b.extend(p);
  return b;
}

double TriangleSoup::area() const {
  double a = 0;
  for (const Tri& t : triangles) a += triangle_area(positions[t[0]], positions[t[1]], positions[t[2]]);
  return a;
}

void append_soup(TriangleSoup& dst, const TriangleSoup& src) {
  const std::size_t f0 = dst.triangles.size();
  const uint32_t v0 = static_cast<uint32_t>(dst.positions.size());
  // Material remap: share identical (name, texture) materials.
  std::vector<int32_t> remap(src.materials.size(), -1);
  for (std::size_t m = 0; m < src.materials.size(); ++m) {
    const Material& sm = src.materials[m];
    for (std::size_t d = 0; d < dst.materials.size(); ++d) {
      const Material& dm = dst.materials[d];
      if (dm.name == sm.name && dm.texture_path == sm.texture_path && dm.texture_data == sm.texture_data) {
        remap[m] = static_cast<int32_t>(d);
        break;
      }
    }
    if (remap[m] < 0) {
      remap[m] = static_cast<int32_t>(dst.materials.size());
      dst.materials.push_back(sm);
    }
  }
  dst.positions.insert(dst.positions.end(), src.positions.begin(), src.positions.end());
  dst.triangles.reserve(f0 + src.triangles.size());
  for (const Tri& t : src.triangles) dst.triangles.push_back({t[0] + v0, t[1] + v0, t[2] + v0});

  const bool want_materials = dst.has_materials() || src.has_materials();
  if (want_materials) {
    dst.face_material.resize(f0, -1);
    for (std::size_t f = 0; f < src.triangles.size(); ++f) {
      int32_t m = src.material_of(f);
      dst.face_material.push_back(m >= 0 ? remap[m] : -1);
    }
  }
  const bool want_uvs = dst.has_uvs() || src.has_uvs();
  if (want_uvs) {
    dst.corner_uvs.resize(3 * f0);
    if (src.has_uvs())
      dst.corner_uvs.insert(dst.corner_uvs.end(), src.corner_uvs.begin(), src.corner_uvs.end());
    else
      dst.corner_uvs.resize(3 * dst.triangles.size());
  }
}

void compact_vertices(TriangleSoup& soup) {
  std::vector<uint32_t> remap(soup.positions.size(), UINT32_MAX);
  std::vector<Vec3> kept;
  kept.reserve(soup.positions.size());
  for (Tri& t : soup.triangles)
    for (uint32_t& v : t) {
      if (remap[v] == UINT32_MAX) {
        remap[v] = static_cast<uint32_t>(kept.size());
        kept.push_back(soup.positions[v]);
      }
      v = remap[v];
    }
  soup.positions.swap(kept);
}

std::size_t crop_xy(TriangleSoup& soup, double xmin, double ymin, double xmax, double ymax) {
  std::size_t out = 0;
  const std::size_t n = soup.triangles.size();
  for (std::size_t f = 0; f < n; ++f) {
    Vec3 c = (soup.corner(f, 0) + soup.corner(f, 1) + soup.corner(f, 2)) / 3.0;
    if (!(c.x >= xmin && c.x <= xmax && c.y >= ymin && c.y <= ymax)) continue;
    soup.triangles[out] = soup.triangles[f];
    if (soup.has_materials()) soup.face_material[out] = soup.face_material[f];
    if (soup.has_uvs())
      for (int k = 0; k < 3; ++k) soup.corner_uvs[3 * out + k] = soup.corner_uvs[3 * f + k];
    ++out;
  }
  soup.triangles.resize(out);
  if (soup.has_materials()) soup.face_material.resize(out);
  if (soup.has_uvs()) soup.corner_uvs.resize(3 * out);
  compact_vertices(soup);
  return n - out;
}

}  // namespace owt
