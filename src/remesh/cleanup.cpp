/// Cleanup of the marching cubes output: pinched vertices (the gate can keep two opposite cells
/// around a crossing and drop the two others, leaving a vertex with two fans) are resolved by
/// removing the smaller fans; edge-connected components are labelled for the component filter.
#include "remesh/remesh_internal.hpp"
#include <owt/union_find.hpp>

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <numeric>

namespace owt::remesh_detail {
/// Fan labelling around vertex v: faces fv[0..n) (all containing v) are grouped by shared
/// edges (v,w). Returns the number of fans; fan[i] = group of fv[i] (0-based, dense).
std::size_t vertex_fans(uint32_t v, const uint32_t* fv, std::size_t n, const std::vector<Tri>& tris,
                        std::vector<uint32_t>& fan) {
  // Small local union-find over the n faces; (other vertex, face) pairs sorted to find the
  // faces sharing an edge (v, w). Scratch buffers are thread-local: no allocation per vertex.
  thread_local std::vector<std::pair<uint32_t, uint32_t>> other;
  thread_local UnionFind<uint32_t> sets;
  thread_local std::vector<uint32_t> id;
  fan.resize(n);
  other.clear();
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < 3; ++k)
      if (tris[fv[i]][k] != v) other.push_back({tris[fv[i]][k], uint32_t(i)});
  std::sort(other.begin(), other.end());
  sets.reset(n);
  for (std::size_t i = 1; i < other.size(); ++i)
    if (other[i].first == other[i - 1].first) sets.unite(other[i].second, other[i - 1].second);
  std::size_t groups = 0;
  id.assign(n, UINT32_MAX);
  for (std::size_t i = 0; i < n; ++i) {
    uint32_t r = sets.find(uint32_t(i));
    if (id[r] == UINT32_MAX) id[r] = uint32_t(groups++);
    fan[i] = id[r];
  }
  return groups;
}

std::size_t split_pinched_vertices(McMesh& m) {
  // Each pass checks its candidate vertices in parallel against the faces alive at the start of
  // the pass and removes, at every pinched one, all fans but the largest; the removed faces'
  // vertices are the candidates of the next pass. The result does not depend on thread timing.
  std::size_t removed_total = 0;
  const std::size_t nv = m.positions.size();
  std::vector<uint32_t> cand(nv);
  std::iota(cand.begin(), cand.end(), 0u);
  for (int pass = 0; pass < 50 && !cand.empty(); ++pass) {
    std::vector<uint32_t> off(nv + 1, 0);
    for (const Tri& t : m.tris)
      for (int k = 0; k < 3; ++k) ++off[t[k] + 1];
    std::partial_sum(off.begin(), off.end(), off.begin());
    std::vector<uint32_t> list(off.back()), fill(off.begin(), off.end() - 1);
    for (uint32_t f = 0; f < m.tris.size(); ++f)
      for (int k = 0; k < 3; ++k) list[fill[m.tris[f][k]]++] = f;
    fill = {};
    std::vector<std::atomic<char>> dead(m.tris.size());
    for (auto& d : dead) d.store(0, std::memory_order_relaxed);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, cand.size(), 1024), [&](const auto& r) {
      std::vector<uint32_t> fan;
      std::vector<std::size_t> size;
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        const uint32_t v = cand[i];
        const std::size_t n = off[v + 1] - off[v];
        if (n < 2) continue;
        std::size_t g = vertex_fans(v, list.data() + off[v], n, m.tris, fan);
        if (g < 2) continue;
        size.assign(g, 0);
        for (uint32_t x : fan) ++size[x];
        std::size_t keep = std::size_t(std::max_element(size.begin(), size.end()) - size.begin());
        for (std::size_t j = 0; j < n; ++j)
          if (fan[j] != keep) dead[list[off[v] + j]].store(1, std::memory_order_relaxed);
      }
    });
    std::vector<char> touched(nv, 0);
    std::size_t w = 0, removed = 0;
    for (std::size_t f = 0; f < m.tris.size(); ++f) {
      if (dead[f].load(std::memory_order_relaxed)) {
        ++removed;
        for (uint32_t v : m.tris[f]) touched[v] = 1;
      } else {
        m.tris[w++] = m.tris[f];
      }
    }
    m.tris.resize(w);
    removed_total += removed;
    cand.clear();
    for (uint32_t v = 0; v < nv; ++v)
      if (touched[v]) cand.push_back(v);
  }
  return removed_total;
}

std::size_t face_components(const McMesh& m, std::vector<uint32_t>& label) {
  // Every vertex is a single fan (split_pinched_vertices ran), so faces sharing a vertex are
  // connected through edges: a union-find over vertices gives the edge-connected components.
  const std::size_t nf = m.tris.size();
  UnionFind<uint32_t> uf(m.positions.size());
  for (const Tri& t : m.tris) {
    uf.unite(t[0], t[1]);
    uf.unite(t[0], t[2]);
  }
  label.assign(nf, 0);
  std::vector<uint32_t> id(m.positions.size(), UINT32_MAX);
  std::size_t n = 0;
  for (uint32_t f = 0; f < nf; ++f) {
    uint32_t r = uf.find(m.tris[f][0]);
    if (id[r] == UINT32_MAX) id[r] = uint32_t(n++);
    label[f] = id[r];
  }
  return n;
}

}  // namespace owt::remesh_detail
