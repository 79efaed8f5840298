/// SurfaceMesh <-> TriangleSoup conversion and the manifold check that guards it.
#include <owt/error.hpp>
#include <owt/union_find.hpp>
#include <owt/mesh.hpp>

#include "core/hash.hpp"
#include "remesh/remesh_internal.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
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
      const uint32_t a = good[f][k], b = good[f][(k + 1) % 3];
      e.push_back({hash_detail::undirected_edge_key(a, b), f, a < b});
    }
  std::sort(e.begin(), e.end(), [](const E& x, const E& y) { return x.key < y.key; });
  UnionFind<uint32_t> sets(good.size());
  for (std::size_t i = 0; i < e.size();) {
    std::size_t j = i;
    while (j < e.size() && e[j].key == e[i].key) ++j;
    std::size_t n = j - i;
    if (n == 1) ++r.boundary_edges;
    if (n >= 3) ++r.nonmanifold_edges;
    if (n == 2 && e[i].fwd == e[i + 1].fwd) ++r.inconsistent_edges;
    for (std::size_t k = i + 1; k < j; ++k) sets.unite(e[i].face, e[k].face);
    i = j;
  }
  for (uint32_t f = 0; f < good.size(); ++f)
    if (sets.find(f) == f) ++r.components;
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

namespace {

[[noreturn]] void throw_not_manifold(const TriangleSoup& soup) {
  ManifoldCheck mc = check_manifold(soup);
  throw InputError("mesh", "not an oriented 2-manifold (" + std::to_string(mc.nonmanifold_edges) +
                               " non-manifold edges, " + std::to_string(mc.nonmanifold_vertices) +
                               " non-manifold vertices, " + std::to_string(mc.inconsistent_edges) +
                               " inconsistently oriented edges, " +
                               std::to_string(mc.degenerate_faces) + " degenerate faces)");
}

}  // namespace

SurfaceMesh mesh_from_soup(const TriangleSoup& soup) {
  const std::size_t nv = soup.positions.size();
  const auto& T = soup.triangles;
  const std::size_t nf = T.size();
  if (nf >= (std::size_t(1) << 30))
    throw InputError("mesh", "too many faces for the halfedge mesh (" + std::to_string(nf) + ")");
  for (std::size_t f = 0; f < nf; ++f)
    for (uint32_t v : T[f])
      if (v >= nv)
        throw InputError("mesh", "face " + std::to_string(f) + " references vertex " +
                                     std::to_string(v) + " of " + std::to_string(nv));
  // Corner c = 3f + k is the directed edge T[f][k] -> T[f][k+1]. Outgoing corners per vertex (CSR).
  constexpr uint32_t kNone = UINT32_MAX;
  auto src = [&](uint32_t c) { return T[c / 3][c % 3]; };
  auto dst = [&](uint32_t c) { return T[c / 3][(c % 3 + 1) % 3]; };
  auto prev = [](uint32_t c) { return c - c % 3 + (c % 3 + 2) % 3; };
  auto next = [](uint32_t c) { return c - c % 3 + (c % 3 + 1) % 3; };
  std::vector<uint32_t> off(nv + 1, 0);
  for (const Tri& t : T) {
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) throw_not_manifold(soup);
    for (int k = 0; k < 3; ++k) ++off[t[k] + 1];
  }
  std::partial_sum(off.begin(), off.end(), off.begin());
  std::vector<uint32_t> out(3 * nf), fill(off.begin(), off.end() - 1);
  for (uint32_t c = 0; c < 3 * nf; ++c) out[fill[src(c)]++] = c;
  fill = {};
  // Opposite corners: (a -> b) pairs with the one (b -> a); a second (a -> b) or (b -> a) means a
  // non-manifold or inconsistently oriented edge.
  std::vector<uint32_t> opp(3 * nf, kNone);
  std::atomic<bool> bad{false};
  tbb::parallel_for(tbb::blocked_range<uint32_t>(0, uint32_t(3 * nf), 4096), [&](const auto& r) {
    for (uint32_t c = r.begin(); c < r.end(); ++c) {
      const uint32_t a = src(c), b = dst(c);
      int same = 0, rev = 0;
      uint32_t o = kNone;
      for (uint32_t i = off[a]; i < off[a + 1]; ++i) same += dst(out[i]) == b;
      for (uint32_t i = off[b]; i < off[b + 1]; ++i)
        if (dst(out[i]) == a) {
          ++rev;
          o = out[i];
        }
      if (same != 1 || rev > 1) bad = true;
      opp[c] = o;
    }
  });
  if (bad) throw_not_manifold(soup);
  // Every vertex must be one fan: walking around it through opposite corners reaches all of its
  // outgoing corners. Also finds, for boundary vertices, the face corner ending there that has
  // no opposite (its twin is the vertex's outgoing boundary halfedge).
  std::vector<uint32_t> in_boundary(nv, kNone);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nv, 4096), [&](const auto& r) {
    for (std::size_t v = r.begin(); v < r.end(); ++v) {
      const uint32_t n = off[v + 1] - off[v];
      if (n == 0) continue;
      const uint32_t start = out[off[v]];
      uint32_t seen = 1, c = start;
      bool closed = false;
      for (;;) {  // rotate: c = (v -> w); prev(c) = (u -> v); its opposite = (v -> u)
        uint32_t p = prev(c);
        if (opp[p] == kNone) {
          in_boundary[v] = p;
          break;
        }
        c = opp[p];
        if (c == start) {
          closed = true;
          break;
        }
        if (++seen > n) break;
      }
      if (!closed) {  // the other way round from start: opposite of start, then its next
        c = start;
        while (opp[c] != kNone && seen <= n) {
          c = next(opp[c]);
          ++seen;
        }
      }
      if (seen != n) bad = true;
    }
  });
  if (bad) throw_not_manifold(soup);

  SurfaceMesh mesh;
  std::size_t ne = 0;
  for (uint32_t c = 0; c < 3 * nf; ++c) ne += opp[c] == kNone || c < opp[c];
  mesh.reserve(nv, ne, nf);
  for (std::size_t i = 0; i < nv; ++i) {
    const Vec3& p = soup.positions[i];
    mesh.add_vertex(SurfaceMesh::Point(p.x, p.y, p.z));
  }
  using HH = SurfaceMesh::HalfedgeHandle;
  using VH = SurfaceMesh::VertexHandle;
  std::vector<int> he(3 * nf, -1);  // halfedge index of each corner
  for (uint32_t c = 0; c < 3 * nf; ++c) {
    if (opp[c] != kNone && opp[c] < c) continue;
    HH h = mesh.new_edge(VH(int(src(c))), VH(int(dst(c))));
    he[c] = h.idx();
    if (opp[c] != kNone) he[opp[c]] = h.idx() ^ 1;
  }
  for (uint32_t f = 0; f < nf; ++f) {
    auto fh = mesh.new_face();
    mesh.set_halfedge_handle(fh, HH(he[3 * f]));
    for (int k = 0; k < 3; ++k) {
      mesh.set_face_handle(HH(he[3 * f + k]), fh);
      mesh.set_next_halfedge_handle(HH(he[3 * f + k]), HH(he[3 * f + (k + 1) % 3]));
    }
  }
  // Boundary halfedges: the twin of corner (a -> b) runs b -> a; it continues with the boundary
  // halfedge leaving a, the twin of the boundary corner ending at a.
  for (uint32_t c = 0; c < 3 * nf; ++c) {
    if (opp[c] != kNone) continue;
    const uint32_t a = src(c);
    mesh.set_next_halfedge_handle(HH(he[c] ^ 1), HH(he[in_boundary[a]] ^ 1));
  }
  for (std::size_t v = 0; v < nv; ++v) {
    if (off[v + 1] == off[v]) continue;
    const int h = in_boundary[v] != kNone ? (he[in_boundary[v]] ^ 1) : he[out[off[v]]];
    mesh.set_halfedge_handle(VH(int(v)), HH(h));
  }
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
