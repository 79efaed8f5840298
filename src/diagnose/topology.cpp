/// `owtbuild info` topology measures over a raw triangle soup (owt::inspect): edge use counts,
/// orientation consistency, vertex fans, components, degenerate and duplicate faces, area, bbox.
/// The soup is never turned into a halfedge mesh: everything works on vertex indices as stored,
/// through a vertex -> corner table (counting sort, no std::map) processed vertex by vertex in
/// parallel with TBB. See docs/diagnose.md for the definitions and the algorithm.
#include <owt/diagnose.hpp>
#include <owt/union_find.hpp>
#include <owt/error.hpp>

#include "diagnose/internal.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

namespace owt {
namespace {

using diagnose_detail::exactly_collinear;
using diagnose_detail::run_with_threads;

constexpr uint32_t kNone = std::numeric_limits<uint32_t>::max();

inline bool distinct_indices(const Tri& t) { return t[0] != t[1] && t[1] != t[2] && t[0] != t[2]; }

/// Per-thread accumulator of the per-edge pass.
struct EdgeCounts {
  std::size_t boundary = 0, nonmanifold = 0, inconsistent = 0;
  std::vector<uint32_t> boundary_sides;  ///< side ids (3*face + k) of the boundary edges
  void join(EdgeCounts& o) {
    boundary += o.boundary;
    nonmanifold += o.nonmanifold;
    inconsistent += o.inconsistent;
    boundary_sides.insert(boundary_sides.end(), o.boundary_sides.begin(), o.boundary_sides.end());
  }
};

struct EdgeRec {
  uint32_t other;  ///< the larger vertex index of the edge
  uint32_t side;   ///< 3*face + k: side k goes from corner k to corner k+1
  bool forward;    ///< traversed from the smaller to the larger index
};

/// Throws UsageError when the soup is too large for 32-bit side ids or a face references a
/// vertex that does not exist.
void check_soup(const TriangleSoup& soup) {
  const auto& T = soup.triangles;
  const std::size_t F = T.size(), V = soup.positions.size();
  if (F > (std::numeric_limits<uint32_t>::max() - 3) / 3 || V >= kNone)
    throw UsageError("inspect: mesh too large (" + std::to_string(F) + " faces, " + std::to_string(V) +
                     " vertices; the limit is 2^32/3 faces)");
  for (std::size_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k)
      if (T[f][k] >= V)
        throw UsageError("inspect: face " + std::to_string(f) + " references vertex " + std::to_string(T[f][k]) +
                         " but the soup has " + std::to_string(V) + " vertices");
}

/// Vertex -> corner table: the corners (3*face + k) of vertex v are corners[start[v] .. start[v+1]),
/// in increasing face order (counting sort).
struct VertexCorners {
  std::vector<uint32_t> start, corners;
};

/// Builds the vertex -> corner table of the soup.
VertexCorners vertex_corners(const TriangleSoup& soup) {
  const auto& T = soup.triangles;
  const std::size_t F = T.size(), V = soup.positions.size();
  VertexCorners vc;
  vc.start.assign(V + 1, 0);
  auto& start = vc.start;
  for (const Tri& t : T)
    for (int k = 0; k < 3; ++k) ++start[t[k] + 1];
  for (std::size_t v = 0; v < V; ++v) start[v + 1] += start[v];
  vc.corners.resize(3 * F);
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  for (std::size_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k) vc.corners[fill[T[f][k]]++] = static_cast<uint32_t>(3 * f + k);
  return vc;
}

constexpr std::size_t kBlock = 8192;  ///< items per block of the deterministic block sums

/// Degenerate faces and total area (block sums added in block order, so independent of the thread count).
void face_measures(const TriangleSoup& soup, MeshDiagnostics& d) {
  const auto& T = soup.triangles;
  const std::size_t F = T.size();
  const std::size_t blocks = (F + kBlock - 1) / kBlock;
  std::vector<double> area(blocks, 0.0);
  std::vector<std::size_t> degenerate(blocks, 0);
  tbb::parallel_for(std::size_t(0), blocks, [&](std::size_t b) {
    double a = 0;
    std::size_t deg = 0;
    for (std::size_t f = b * kBlock, e = std::min(F, f + kBlock); f < e; ++f) {
      const Tri& t = T[f];
      if (!distinct_indices(t)) {
        ++deg;
        continue;
      }
      const Vec3 &p = soup.positions[t[0]], &q = soup.positions[t[1]], &r = soup.positions[t[2]];
      if (!is_finite(p) || !is_finite(q) || !is_finite(r) || exactly_collinear(p, q, r)) {
        ++deg;
        continue;
      }
      a += triangle_area(p, q, r);
    }
    area[b] = a;
    degenerate[b] = deg;
  });
  d.area_m2 = 0;
  for (double a : area) d.area_m2 += a;
  d.degenerate_faces = std::accumulate(degenerate.begin(), degenerate.end(), std::size_t(0));
}

/// Bounding box of the referenced vertices and the number of unreferenced ones.
void vertex_measures(const TriangleSoup& soup, const std::vector<uint32_t>& start, MeshDiagnostics& d) {
  const std::size_t V = soup.positions.size();
  const std::size_t vblocks = (V + kBlock - 1) / kBlock;
  std::vector<Box3> boxes(vblocks);
  std::vector<std::size_t> unref(vblocks, 0);
  tbb::parallel_for(std::size_t(0), vblocks, [&](std::size_t b) {
    Box3 box;
    std::size_t u = 0;
    for (std::size_t v = b * kBlock, e = std::min(V, v + kBlock); v < e; ++v) {
      if (start[v] == start[v + 1]) {
        ++u;
        continue;
      }
      box.extend(soup.positions[v]);
    }
    boxes[b] = box;
    unref[b] = u;
  });
  for (const Box3& b : boxes)
    if (!b.empty()) {
      d.bbox.extend(b.min);
      d.bbox.extend(b.max);
    }
  d.unreferenced_vertices = std::accumulate(unref.begin(), unref.end(), std::size_t(0));
}

/// Faces with the same vertex set as an earlier one (sorted index triples, sorted).
std::size_t duplicate_faces(const std::vector<Tri>& T) {
  const std::size_t F = T.size();
  std::vector<unsigned __int128> keys(F);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, F, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t f = r.begin(); f < r.end(); ++f) {
      Tri t = T[f];
      std::sort(t.begin(), t.end());
      keys[f] = (static_cast<unsigned __int128>(t[0]) << 64) | (static_cast<unsigned __int128>(t[1]) << 32) | t[2];
    }
  });
  tbb::parallel_sort(keys.begin(), keys.end());
  std::size_t dup = 0;
  for (std::size_t i = 1; i < F; ++i) dup += keys[i] == keys[i - 1];
  return dup;
}

/// The per-edge pass, each edge handled at its smaller vertex: boundary, non-manifold and
/// inconsistently oriented edges, and mate[side] = the face across each side of a manifold edge.
EdgeCounts edge_pass(const std::vector<Tri>& T, const VertexCorners& vc, std::vector<uint32_t>& mate) {
  const auto& start = vc.start;
  const auto& corners = vc.corners;
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, start.size() - 1, 1024), EdgeCounts{},
      [&](const tbb::blocked_range<std::size_t>& r, EdgeCounts acc) {
        std::vector<EdgeRec> recs;
        for (std::size_t vv = r.begin(); vv < r.end(); ++vv) {
          const uint32_t v = static_cast<uint32_t>(vv);
          recs.clear();
          for (uint32_t i = start[v]; i < start[v + 1]; ++i) {
            const uint32_t c = corners[i], f = c / 3, k = c % 3;
            const Tri& t = T[f];
            if (!distinct_indices(t)) continue;
            const uint32_t next = t[(k + 1) % 3], prev = t[(k + 2) % 3];
            if (next > v) recs.push_back({next, 3 * f + k, true});
            if (prev > v) recs.push_back({prev, 3 * f + (k + 2) % 3, false});
          }
          std::sort(recs.begin(), recs.end(), [](const EdgeRec& a, const EdgeRec& b) {
            return a.other != b.other ? a.other < b.other : a.side < b.side;
          });
          for (std::size_t i = 0; i < recs.size();) {
            std::size_t j = i + 1;
            while (j < recs.size() && recs[j].other == recs[i].other) ++j;
            const std::size_t n = j - i;
            if (n == 1) {
              ++acc.boundary;
              acc.boundary_sides.push_back(recs[i].side);
            } else if (n == 2) {
              if (recs[i].forward == recs[i + 1].forward) ++acc.inconsistent;
              mate[recs[i].side] = recs[i + 1].side / 3;
              mate[recs[i + 1].side] = recs[i].side / 3;
            } else {
              ++acc.nonmanifold;
            }
            i = j;
          }
        }
        return acc;
      },
      [](EdgeCounts a, EdgeCounts b) {
        a.join(b);
        return a;
      });
}

/// Non-manifold vertices: vertices whose incident faces form more than one fan across manifold
/// edges. Sets fan_rep[c] to the first corner of the fan that corner c belongs to (a node
/// "vertex within one fan").
std::size_t nonmanifold_vertices(const std::vector<Tri>& T, const VertexCorners& vc, const std::vector<uint32_t>& mate,
                                 std::vector<uint32_t>& fan_rep) {
  const auto& start = vc.start;
  const auto& corners = vc.corners;
  return tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, start.size() - 1, 1024), std::size_t(0),
      [&](const tbb::blocked_range<std::size_t>& r, std::size_t acc) {
        std::vector<uint32_t> faces, sides, cs;
        UnionFind<uint32_t> sets;
        for (std::size_t v = r.begin(); v < r.end(); ++v) {
          faces.clear();
          sides.clear();
          cs.clear();
          for (uint32_t i = start[v]; i < start[v + 1]; ++i) {
            const uint32_t c = corners[i], f = c / 3, k = c % 3;
            if (!distinct_indices(T[f])) continue;
            faces.push_back(f);  // increasing: corners are stored in face order
            cs.push_back(c);
            sides.push_back(3 * f + k);
            sides.push_back(3 * f + (k + 2) % 3);
          }
          const std::size_t n = faces.size();
          if (n == 1) fan_rep[cs[0]] = cs[0];
          if (n < 2) continue;
          sets.reset(n);
          std::size_t fans = n;
          for (std::size_t i = 0; i < n; ++i)
            for (int s = 0; s < 2; ++s) {
              const uint32_t g = mate[sides[2 * i + s]];
              if (g == kNone) continue;
              const auto it = std::lower_bound(faces.begin(), faces.end(), g);
              if (it == faces.end() || *it != g) continue;  // cannot happen: g shares the edge at v
              if (sets.unite(static_cast<uint32_t>(i), static_cast<uint32_t>(it - faces.begin()))) --fans;
            }
          for (std::size_t i = 0; i < n; ++i) fan_rep[cs[i]] = cs[sets.find(static_cast<uint32_t>(i))];
          if (fans > 1) ++acc;
        }
        return acc;
      },
      [](std::size_t a, std::size_t b) { return a + b; });
}

/// Components (faces connected through shared vertices): their number and the faces of the largest.
void components(const TriangleSoup& soup, MeshDiagnostics& d) {
  const std::size_t V = soup.positions.size();
  UnionFind<uint32_t> uf(V);
  for (const Tri& t : soup.triangles) {
    uf.unite(t[0], t[1]);
    uf.unite(t[0], t[2]);
  }
  std::vector<uint32_t> count(V, 0);
  for (const Tri& t : soup.triangles) ++count[uf.find(t[0])];
  std::size_t comps = 0, largest = 0;
  for (std::size_t v = 0; v < V; ++v)
    if (count[v]) {
      ++comps;
      largest = std::max<std::size_t>(largest, count[v]);
    }
  d.components = comps;
  d.largest_component_faces = largest;
}

/// Boundary loops: boundary edges joined at their end vertices, a vertex split into its fans
/// (so two loops touching at a bowtie vertex stay two).
std::size_t boundary_loops(const std::vector<uint32_t>& boundary_sides, const std::vector<uint32_t>& fan_rep) {
  const std::size_t nc = fan_rep.size();
  UnionFind<uint32_t> loops(nc);
  auto node = [&](uint32_t side, int end) {
    const uint32_t f = side / 3, k = side % 3;
    return fan_rep[3 * f + (k + end) % 3];
  };
  for (uint32_t s : boundary_sides) loops.unite(node(s, 0), node(s, 1));
  std::vector<char> seen(nc, 0);
  std::size_t nloops = 0;
  for (uint32_t s : boundary_sides) {
    const uint32_t r = loops.find(node(s, 0));
    if (!seen[r]) {
      seen[r] = 1;
      ++nloops;
    }
  }
  return nloops;
}

/// Everything except the self-intersection count; runs inside the caller's arena.
void topology(const TriangleSoup& soup, MeshDiagnostics& d) {
  const auto& T = soup.triangles;
  const std::size_t F = T.size(), V = soup.positions.size();
  d.vertices = V;
  d.faces = F;
  check_soup(soup);
  const VertexCorners vc = vertex_corners(soup);
  face_measures(soup, d);
  vertex_measures(soup, vc.start, d);
  d.duplicate_faces = duplicate_faces(T);

  std::vector<uint32_t> mate(3 * F, kNone);
  const EdgeCounts ec = edge_pass(T, vc, mate);
  d.boundary_edges = ec.boundary;
  d.nonmanifold_edges = ec.nonmanifold;
  d.inconsistent_edges = ec.inconsistent;

  std::vector<uint32_t> fan_rep(3 * F, kNone);
  d.nonmanifold_vertices = nonmanifold_vertices(T, vc, mate, fan_rep);
  components(soup, d);
  d.boundary_loops = boundary_loops(ec.boundary_sides, fan_rep);
  d.closed = F > 0 && d.boundary_edges == 0 && d.nonmanifold_edges == 0;
}

}  // namespace

MeshDiagnostics inspect(const TriangleSoup& soup, const InspectParams& params) {
  using Clock = std::chrono::steady_clock;
  MeshDiagnostics d;
  const auto t0 = Clock::now();
  run_with_threads(params.threads, [&] { topology(soup, d); });
  const auto t1 = Clock::now();
  d.seconds_topology = std::chrono::duration<double>(t1 - t0).count();
  if (params.self_intersections) {
    d.self_intersecting_pairs = count_self_intersecting_pairs(soup, params.threads);
    d.seconds_self_intersections = std::chrono::duration<double>(Clock::now() - t1).count();
  }
  return d;
}

}  // namespace owt
