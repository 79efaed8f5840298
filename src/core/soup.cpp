// TriangleSoup helpers: bounding box, area, concatenation, XY crop, vertex compaction.
#include <owt/error.hpp>
#include <owt/soup.hpp>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <queue>
#include <unordered_map>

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

namespace {

// Index of `m` in `materials` (same name, texture path and embedded data), appending it if new.
int32_t shared_material_index(std::vector<Material>& materials, const Material& m) {
  for (std::size_t d = 0; d < materials.size(); ++d) {
    const Material& dm = materials[d];
    if (dm.name == m.name && dm.texture_path == m.texture_path && dm.texture_data == m.texture_data)
      return static_cast<int32_t>(d);
  }
  materials.push_back(m);
  return static_cast<int32_t>(materials.size() - 1);
}

}  // namespace

TriangleSoup concatenate_soups(const std::vector<TriangleSoup>& parts) {
  TriangleSoup dst;
  const std::size_t n = parts.size();
  // Offsets of every part, and the shared material table (serial: tiny).
  std::vector<std::size_t> v_off(n + 1, 0), f_off(n + 1, 0);
  std::vector<std::vector<int32_t>> remap(n);
  bool want_materials = false, want_uvs = false;
  for (std::size_t i = 0; i < n; ++i) {
    v_off[i + 1] = v_off[i] + parts[i].positions.size();
    f_off[i + 1] = f_off[i] + parts[i].triangles.size();
    for (const Material& m : parts[i].materials) remap[i].push_back(shared_material_index(dst.materials, m));
    want_materials |= parts[i].has_materials();
    want_uvs |= parts[i].has_uvs();
  }
  dst.positions.resize(v_off[n]);
  dst.triangles.resize(f_off[n]);
  if (want_materials) dst.face_material.assign(f_off[n], -1);
  if (want_uvs) dst.corner_uvs.assign(3 * f_off[n], Vec2f{});
  // Copy the parts in parallel into their slices.
  tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
    const TriangleSoup& src = parts[i];
    std::copy(src.positions.begin(), src.positions.end(), dst.positions.begin() + std::ptrdiff_t(v_off[i]));
    const uint32_t v0 = static_cast<uint32_t>(v_off[i]);
    Tri* out = dst.triangles.data() + f_off[i];
    for (std::size_t f = 0; f < src.triangles.size(); ++f) {
      const Tri& t = src.triangles[f];
      out[f] = {t[0] + v0, t[1] + v0, t[2] + v0};
    }
    if (src.has_materials())
      for (std::size_t f = 0; f < src.triangles.size(); ++f) {
        const int32_t m = src.face_material[f];
        dst.face_material[f_off[i] + f] = m >= 0 ? remap[i][std::size_t(m)] : -1;
      }
    if (src.has_uvs())
      std::copy(src.corner_uvs.begin(), src.corner_uvs.end(), dst.corner_uvs.begin() + std::ptrdiff_t(3 * f_off[i]));
  });
  return dst;
}

void append_soup(TriangleSoup& dst, const TriangleSoup& src) {
  // Both as parts of one concatenation (copies dst once; fine for the few callers).
  std::vector<TriangleSoup> parts(2);
  parts[0] = std::move(dst);
  parts[1] = src;
  dst = concatenate_soups(parts);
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

std::vector<TriangleSoup> split_by_face_group(const TriangleSoup& soup, const std::vector<int32_t>& group,
                                             std::size_t groups) {
  std::vector<TriangleSoup> out(groups);
  std::vector<uint32_t> remap(soup.positions.size(), UINT32_MAX);
  std::vector<std::vector<uint32_t>> faces_of(groups);
  for (std::size_t f = 0; f < group.size() && f < soup.triangles.size(); ++f)
    if (group[f] >= 0 && std::size_t(group[f]) < groups) faces_of[std::size_t(group[f])].push_back(uint32_t(f));
  for (std::size_t g = 0; g < groups; ++g) {
    TriangleSoup& part = out[g];
    part.triangles.reserve(faces_of[g].size());
    for (uint32_t f : faces_of[g]) {
      Tri t = soup.triangles[f];
      for (uint32_t& v : t) {
        if (remap[v] == UINT32_MAX) {
          remap[v] = uint32_t(part.positions.size());
          part.positions.push_back(soup.positions[v]);
        }
        v = remap[v];
      }
      part.triangles.push_back(t);
    }
    for (uint32_t f : faces_of[g])
      for (uint32_t v : soup.triangles[f]) remap[v] = UINT32_MAX;
  }
  return out;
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

std::size_t bisect_long_edges(TriangleSoup& soup, double max_edge, std::size_t max_faces) {
  if (!(max_edge > 0) || !std::isfinite(max_edge)) throw UsageError("bisect_long_edges: max edge must be > 0");
  const bool uvs = soup.has_uvs(), mats = soup.has_materials();
  auto key = [](uint32_t a, uint32_t b) { return a < b ? (uint64_t(a) << 32) | b : (uint64_t(b) << 32) | a; };
  std::unordered_map<uint64_t, std::vector<uint32_t>> faces_of;  // undirected edge -> faces using it
  struct Long {
    double length;
    uint64_t edge;
    bool operator<(const Long& o) const { return length != o.length ? length < o.length : edge > o.edge; }
  };
  std::priority_queue<Long> longest;
  auto add = [&](uint32_t a, uint32_t b, uint32_t f) {
    auto& list = faces_of[key(a, b)];
    if (list.empty()) {
      const double l = norm(soup.positions[b] - soup.positions[a]);
      if (l > max_edge) longest.push({l, key(a, b)});
    }
    list.push_back(f);
  };
  for (uint32_t f = 0; f < soup.triangles.size(); ++f)
    for (int k = 0; k < 3; ++k) add(soup.triangles[f][k], soup.triangles[f][(k + 1) % 3], f);
  std::size_t splits = 0;
  while (!longest.empty()) {
    const Long top = longest.top();
    longest.pop();
    auto it = faces_of.find(top.edge);
    if (it == faces_of.end()) continue;  // already split
    const std::vector<uint32_t> incident = std::move(it->second);
    faces_of.erase(it);
    const uint32_t a0 = uint32_t(top.edge >> 32), b0 = uint32_t(top.edge & 0xffffffffu);
    const uint32_t m = uint32_t(soup.positions.size());
    soup.positions.push_back(0.5 * (soup.positions[a0] + soup.positions[b0]));
    ++splits;
    for (uint32_t f : incident) {
      if (soup.triangles.size() >= max_faces)
        throw UsageError("bisect_long_edges: more than " + std::to_string(max_faces) + " faces");
      const Tri t = soup.triangles[f];
      int k = 0;  // the corner where the split edge starts, in the face's own orientation
      while (k < 3 && !(key(t[k], t[(k + 1) % 3]) == top.edge)) ++k;
      if (k == 3) continue;
      const uint32_t a = t[k], b = t[(k + 1) % 3], c = t[(k + 2) % 3];
      const uint32_t g = uint32_t(soup.triangles.size());
      Tri tf = t, tg = t;
      tf[(k + 1) % 3] = m;  // (a, m, c)
      tg[k] = m;            // (m, b, c)
      soup.triangles[f] = tf;
      soup.triangles.push_back(tg);
      if (mats) soup.face_material.push_back(soup.face_material[f]);
      if (uvs) {
        const Vec2f ua = soup.corner_uvs[3 * f + k], ub = soup.corner_uvs[3 * f + (k + 1) % 3];
        const Vec2f um{0.5f * (ua.u + ub.u), 0.5f * (ua.v + ub.v)};
        for (int j = 0; j < 3; ++j) soup.corner_uvs.push_back(soup.corner_uvs[3 * f + j]);
        soup.corner_uvs[3 * f + (k + 1) % 3] = um;
        soup.corner_uvs[3 * std::size_t(g) + k] = um;
      }
      // Edge bookkeeping: (b, c) now belongs to g instead of f; (a, m), (m, b), (m, c) are new.
      auto& bc = faces_of[key(b, c)];
      std::replace(bc.begin(), bc.end(), f, g);
      add(a, m, f);
      add(m, b, g);
      add(m, c, f);
      faces_of[key(m, c)].push_back(g);
    }
  }
  return splits;
}

}  // namespace owt
