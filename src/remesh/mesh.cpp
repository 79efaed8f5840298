/// SurfaceMesh <-> TriangleSoup conversion and the manifold check that guards it.
#include <owt/error.hpp>
#include <owt/mesh.hpp>

#include "remesh/remesh_internal.hpp"

#include <algorithm>
#include <deque>
#include <numeric>
#include <string>

namespace owt {

ManifoldCheck check_manifold(const TriangleSoup& soup) {
  ManifoldCheck r;
  const auto& T = soup.triangles;
  std::vector<Tri> good;
  good.reserve(T.size());
  for (const Tri& t : T) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      ++r.degenerate_faces;
      continue;
    }
    good.push_back(t);
  }
  // Edges: (undirected key, direction bit, face).
  struct E {
    uint64_t key;
    uint32_t face;
    bool fwd;
  };
  std::vector<E> e;
  e.reserve(3 * good.size());
  for (uint32_t f = 0; f < good.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      uint64_t a = good[f][k], b = good[f][(k + 1) % 3];
      e.push_back({std::min(a, b) << 32 | std::max(a, b), f, a < b});
    }
  std::sort(e.begin(), e.end(), [](const E& x, const E& y) { return x.key < y.key; });
  std::vector<uint32_t> parent(good.size());
  std::iota(parent.begin(), parent.end(), 0u);
  auto find = [&](uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (std::size_t i = 0; i < e.size();) {
    std::size_t j = i;
    while (j < e.size() && e[j].key == e[i].key) ++j;
    std::size_t n = j - i;
    if (n == 1) ++r.boundary_edges;
    if (n >= 3) ++r.nonmanifold_edges;
    if (n == 2 && e[i].fwd == e[i + 1].fwd) ++r.inconsistent_edges;
    for (std::size_t k = i + 1; k < j; ++k) {
      uint32_t a = find(e[i].face), b = find(e[k].face);
      if (a != b) parent[std::max(a, b)] = std::min(a, b);
    }
    i = j;
  }
  for (uint32_t f = 0; f < good.size(); ++f)
    if (find(f) == f) ++r.components;
  // Vertex fans.
  const std::size_t nv = soup.positions.size();
  std::vector<uint32_t> off(nv + 1, 0);
  for (const Tri& t : good)
    for (int k = 0; k < 3; ++k) ++off[t[k] + 1];
  std::partial_sum(off.begin(), off.end(), off.begin());
  std::vector<uint32_t> list(off.back()), fill(off.begin(), off.end() - 1);
  for (uint32_t f = 0; f < good.size(); ++f)
    for (int k = 0; k < 3; ++k) list[fill[good[f][k]]++] = f;
  std::vector<uint32_t> fan;
  for (uint32_t v = 0; v < nv; ++v) {
    std::size_t n = off[v + 1] - off[v];
    if (n >= 2 && remesh_detail::vertex_fans(v, list.data() + off[v], n, good, fan) > 1)
      ++r.nonmanifold_vertices;
  }
  return r;
}

SurfaceMesh mesh_from_soup(const TriangleSoup& soup) {
  const std::size_t nv = soup.positions.size();
  for (std::size_t f = 0; f < soup.triangles.size(); ++f)
    for (uint32_t v : soup.triangles[f])
      if (v >= nv)
        throw InputError("mesh", "face " + std::to_string(f) + " references vertex " +
                                     std::to_string(v) + " of " + std::to_string(nv));
  ManifoldCheck mc = check_manifold(soup);
  if (!mc.manifold())
    throw InputError("mesh", "not an oriented 2-manifold (" + std::to_string(mc.nonmanifold_edges) +
                                 " non-manifold edges, " + std::to_string(mc.nonmanifold_vertices) +
                                 " non-manifold vertices, " + std::to_string(mc.inconsistent_edges) +
                                 " inconsistently oriented edges, " +
                                 std::to_string(mc.degenerate_faces) + " degenerate faces)");
  SurfaceMesh mesh;
  mesh.reserve(nv, 3 * soup.triangles.size() / 2 + 1, soup.triangles.size());
  std::vector<SurfaceMesh::VertexHandle> vh(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    const Vec3& p = soup.positions[i];
    vh[i] = mesh.add_vertex(SurfaceMesh::Point(p.x, p.y, p.z));
  }
  // Add faces in breadth-first order over edge adjacency, so each new face (after the first of
  // a component) touches the mesh built so far along an edge: OpenMesh then never has to
  // re-link fans of a vertex.
  const auto& T = soup.triangles;
  std::vector<std::pair<uint64_t, uint32_t>> e;
  e.reserve(3 * T.size());
  for (uint32_t f = 0; f < T.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      uint64_t a = T[f][k], b = T[f][(k + 1) % 3];
      e.push_back({std::min(a, b) << 32 | std::max(a, b), f});
    }
  std::sort(e.begin(), e.end());
  std::vector<uint32_t> nb(3 * T.size(), UINT32_MAX);
  std::vector<uint8_t> nn(T.size(), 0);
  for (std::size_t i = 0; i + 1 < e.size(); ++i)
    if (e[i].first == e[i + 1].first) {
      uint32_t a = e[i].second, b = e[i + 1].second;
      nb[3 * a + nn[a]++] = b;
      nb[3 * b + nn[b]++] = a;
    }
  std::vector<char> seen(T.size(), 0);
  std::deque<uint32_t> queue;
  std::size_t failed = 0;
  for (uint32_t s = 0; s < T.size(); ++s) {
    if (seen[s]) continue;
    seen[s] = 1;
    queue.push_back(s);
    while (!queue.empty()) {
      uint32_t f = queue.front();
      queue.pop_front();
      auto fh = mesh.add_face(vh[T[f][0]], vh[T[f][1]], vh[T[f][2]]);
      if (!fh.is_valid()) ++failed;
      for (int k = 0; k < nn[f]; ++k)
        if (!seen[nb[3 * f + k]]) {
          seen[nb[3 * f + k]] = 1;
          queue.push_back(nb[3 * f + k]);
        }
    }
  }
  if (failed)
    throw InputError("mesh", std::to_string(failed) + " faces could not be added to the halfedge mesh");
  return mesh;
}

TriangleSoup soup_from_mesh(const SurfaceMesh& mesh) {
  TriangleSoup s;
  std::vector<uint32_t> id(mesh.n_vertices(), UINT32_MAX);
  for (auto v : mesh.vertices()) {
    if (mesh.has_vertex_status() && mesh.status(v).deleted()) continue;
    id[v.idx()] = uint32_t(s.positions.size());
    const auto& p = mesh.point(v);
    s.positions.push_back(Vec3(p[0], p[1], p[2]));
  }
  s.triangles.reserve(mesh.n_faces());
  for (auto f : mesh.faces()) {
    if (mesh.has_face_status() && mesh.status(f).deleted()) continue;
    Tri t{};
    int k = 0;
    for (auto v : mesh.fv_range(f)) {
      if (k < 3) t[k] = id[v.idx()];
      ++k;
    }
    if (k == 3) s.triangles.push_back(t);
  }
  return s;
}

}  // namespace owt
