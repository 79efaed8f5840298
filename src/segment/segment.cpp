/// The segmentation pipeline (docs/segment.md): face dual graph with Katz–Tal capacities,
/// deterministic plane region growing, ground min-cut, plane refinement (alpha-expansion or
/// sequential binary cuts), merging/absorbing segments, curved clutter segments (quadric fit),
/// building instances, segmented.ply.
#include "core/hash.hpp"
#include "core/param_check.hpp"
#include "segment/circle_fit.hpp"
#include "segment/segment_internal.hpp"

#include <owt/error.hpp>
#include <owt/union_find.hpp>
#include <owt/io.hpp>
#include <owt/log.hpp>
#include <owt/outer_boundary.hpp>
#include <owt/polygon.hpp>
#include <owt/segment.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <cstdlib>
#include <new>
#include <queue>
#include <set>
#include <unordered_map>

#include <sys/mman.h>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>
#include <tbb/task_arena.h>

namespace owt {

namespace {
using namespace segment_detail;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
constexpr double kInf = 1e30;

/// Allocator of the stage's large per-face arrays: blocks of 2 MiB or more are 2 MiB aligned and
/// advised as transparent huge pages (MADV_HUGEPAGE; THP is "madvise" on Debian). First-touch page
/// faults are otherwise a large part of the stage on big meshes (they dominated it in a VM: with
/// huge pages the 1 M-face bench mesh took 0.75 s CPU instead of 1.19 s). Same values either way.
template <class T>
struct BigAlloc {
  using value_type = T;
  BigAlloc() = default;
  template <class U>
  BigAlloc(const BigAlloc<U>&) noexcept {}
  static constexpr std::size_t kHuge = std::size_t(2) << 20;
  T* allocate(std::size_t count) {
    const std::size_t bytes = count * sizeof(T);
    void* p = nullptr;
    if (bytes >= kHuge) {
      p = std::aligned_alloc(kHuge, (bytes + kHuge - 1) / kHuge * kHuge);
      if (p) madvise(p, (bytes + kHuge - 1) / kHuge * kHuge, MADV_HUGEPAGE);
    } else {
      p = std::malloc(bytes ? bytes : 1);
    }
    if (!p) throw std::bad_alloc();
    return static_cast<T*>(p);
  }
  void deallocate(T* p, std::size_t) noexcept { std::free(p); }
  template <class U>
  bool operator==(const BigAlloc<U>&) const noexcept { return true; }
  template <class U>
  bool operator!=(const BigAlloc<U>&) const noexcept { return false; }
};
template <class T>
using Big = std::vector<T, BigAlloc<T>>;

/// Parallel loop over [0, n) (grain 4096); the body must write disjoint data only.
template <class F>
void pfor(std::size_t n, F&& body) {
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i) body(i);
  });
}

/// Deterministic parallel sum: fixed chunks of 2^16 items summed in order inside each chunk, the
/// chunk sums then added in chunk order, so the result does not depend on the thread count.
template <class F>
double chunk_sum(std::size_t n, F&& term) {
  constexpr std::size_t C = std::size_t(1) << 16;
  const std::size_t chunks = (n + C - 1) / C;
  std::vector<double> part(chunks, 0.0);
  tbb::parallel_for(std::size_t(0), chunks, [&](std::size_t c) {
    double s = 0;
    for (std::size_t i = c * C, e = std::min(n, (c + 1) * C); i < e; ++i) s += term(i);
    part[c] = s;
  });
  double s = 0;
  for (double v : part) s += v;
  return s;
}

/// Face dual graph: per face up to three neighbours across edges shared by exactly two faces.
struct DualGraph {
  std::size_t n = 0;
  Big<Vec3> nrm, cen;
  Big<double> area;
  Big<float> zlo, zhi;
  Big<std::array<int32_t, 3>> nb;
  Big<std::array<float, 3>> len;  ///< shared edge length
  Big<std::array<float, 3>> kt;   ///< Katz–Tal factor 1 / (1 + angdist / mean angdist)
  double mean_edge = 0;
};

DualGraph build_graph(const TriangleSoup& soup, const FaceAdjacency& adjacency, double convex_eta,
                      std::vector<std::string>& warnings) {
  DualGraph g;
  const std::size_t n = soup.num_faces();
  g.n = n;
  g.nrm.resize(n); g.cen.resize(n); g.area.resize(n); g.zlo.resize(n); g.zhi.resize(n);
  g.nb.resize(n); g.len.resize(n); g.kt.resize(n);
  pfor(n, [&](std::size_t f) {
    Vec3 a = soup.corner(f, 0), b = soup.corner(f, 1), c = soup.corner(f, 2);
    Vec3 av = triangle_area_vector(a, b, c);
    g.area[f] = 0.5 * norm(av);
    g.nrm[f] = normalized(av);
    g.cen[f] = (a + b + c) / 3.0;
    g.zlo[f] = float(std::min({a.z, b.z, c.z}));
    g.zhi[f] = float(std::max({a.z, b.z, c.z}));
    g.nb[f] = {-1, -1, -1};
    g.len[f] = {0, 0, 0};
  });
  if (chunk_sum(n, [&](std::size_t f) { return g.area[f] * g.nrm[f].z; }) < 0) {
    warnings.push_back("segment: the surface is oriented downwards; normals flipped");
    pfor(n, [&](std::size_t f) { g.nrm[f] = -g.nrm[f]; });
  }
  // Neighbours from the shared adjacency; per edge its length and Katz–Tal angular distance.
  Big<std::array<float, 3>> ad(n);
  pfor(n, [&](std::size_t f) {
    ad[f] = {0, 0, 0};
    const auto& t = soup.triangles[f];
    for (int k = 0; k < 3; ++k) {
      const int32_t other = adjacency[f][k];
      if (other < 0) continue;
      const uint32_t h = uint32_t(other);
      float l = float(norm(soup.positions[t[k]] - soup.positions[t[(k + 1) % 3]]));
      double c = std::clamp(dot(g.nrm[f], g.nrm[h]), -1.0, 1.0);
      bool concave = dot(g.nrm[f], g.cen[h] - g.cen[f]) > 1e-9 || dot(g.nrm[h], g.cen[f] - g.cen[h]) > 1e-9;
      g.nb[f][k] = other;
      g.len[f][k] = l;
      ad[f][k] = float((concave ? 1.0 : convex_eta) * (1 - c));
    }
  });
  // Every interior edge appears in two slots: sums over slots are twice the sums over edges.
  const double slots = chunk_sum(n, [&](std::size_t f) {
    return double((g.nb[f][0] >= 0) + (g.nb[f][1] >= 0) + (g.nb[f][2] >= 0));
  });
  const double ad_sum = chunk_sum(n, [&](std::size_t f) { return double(ad[f][0]) + ad[f][1] + ad[f][2]; });
  const double len_sum = chunk_sum(n, [&](std::size_t f) { return double(g.len[f][0]) + g.len[f][1] + g.len[f][2]; });
  double mean_ad = slots > 0 ? std::max(ad_sum / slots, 1e-6) : 1.0;
  g.mean_edge = slots > 0 ? len_sum / slots : 1.0;
  pfor(n, [&](std::size_t f) {
    for (int k = 0; k < 3; ++k) g.kt[f][k] = float(1.0 / (1.0 + ad[f][k] / mean_ad));
  });
  return g;
}

/// A planar region: area-weighted sums and the plane fitted from them.
struct Region {
  double a = 0;
  Vec3 sn, sc;  ///< sum of area * normal, area * centroid
  Vec3 n{0, 0, 1};
  double d = 0;
  float zmin = INFINITY, zmax = -INFINITY;
  Box3 box;  ///< of the face centroids
  void add(const DualGraph& g, std::size_t f) {
    a += g.area[f]; sn += g.area[f] * g.nrm[f]; sc += g.area[f] * g.cen[f];
    zmin = std::min(zmin, g.zlo[f]); zmax = std::max(zmax, g.zhi[f]);
    box.extend(g.cen[f]);
  }
  /// Mean width: area over the diagonal of the centroid box (a rounded edge strip is thin).
  double width() const { return box.empty() ? 0 : a / std::max(norm(box.extent()), 1e-9); }
  void fit() {
    if (a <= 0) return;
    Vec3 m = normalized(sn);
    if (norm(m) > 0) n = m;
    d = -dot(n, sc / a);
  }
  double dist(const Vec3& p) const { return std::fabs(dot(n, p) + d); }
};

/// Deterministic region growing over `eligible` faces: seeds in order of local flatness,
/// breadth-first growth by plane distance and normal angle, plane refitted as the region grows.
/// Returns region id per face (-1 none); regions below min_area are dropped.
std::vector<int32_t> grow_regions(const DualGraph& g, const std::vector<uint8_t>& eligible, const SegmentParams& P,
                                  std::vector<Region>& regions) {
  const std::size_t n = g.n;
  std::vector<int32_t> reg(n, -1);
  regions.clear();
  const std::size_t cnt = std::size_t(chunk_sum(n, [&](std::size_t f) { return eligible[f] ? 1.0 : 0.0; }));
  if (!cnt) return reg;
  const double mean_area = chunk_sum(n, [&](std::size_t f) { return eligible[f] ? g.area[f] : 0.0; }) / double(cnt);
  // Seeds by flatness (ties by face index: the pairs are unique, so the parallel sort is
  // deterministic); faces that cannot seed get +inf and are cut off after the sort.
  Big<std::pair<float, uint32_t>> seeds(n);
  pfor(n, [&](std::size_t f) {
    seeds[f] = {INFINITY, uint32_t(f)};
    if (!eligible[f] || g.area[f] <= 0) return;
    double s = 0; int c = 0;
    for (int k = 0; k < 3; ++k) if (g.nb[f][k] >= 0) { s += 1 - dot(g.nrm[f], g.nrm[g.nb[f][k]]); ++c; }
    if (c >= 2) seeds[f].first = float(s / c);
  });
  tbb::parallel_sort(seeds.begin(), seeds.end());
  seeds.erase(std::partition_point(seeds.begin(), seeds.end(), [](const auto& p) { return p.first < INFINITY; }),
              seeds.end());
  const double cos_t = std::cos(P.plane_angle_deg * M_PI / 180.0);
  std::vector<uint8_t> tried(n, 0);
  std::vector<uint32_t> members, queue;
  for (const auto& sd : seeds) {
    uint32_t s = sd.second;
    if (reg[s] >= 0 || tried[s]) continue;
    Region r;
    r.add(g, s);
    for (int k = 0; k < 3; ++k) { int32_t h = g.nb[s][k]; if (h >= 0 && eligible[h] && reg[h] < 0) r.sn += g.area[h] * g.nrm[h]; }
    r.fit();
    r.d = -dot(r.n, g.cen[s]);
    r.sn = g.area[s] * g.nrm[s];
    int32_t id = int32_t(regions.size());
    members.assign(1, s);
    reg[s] = id;
    double fitted_area = r.a;
    for (std::size_t qi = 0; qi < members.size(); ++qi) {
      uint32_t f = members[qi];
      for (int k = 0; k < 3; ++k) {
        int32_t h = g.nb[f][k];
        if (h < 0 || !eligible[h] || reg[h] >= 0) continue;
        if (r.dist(g.cen[h]) > P.plane_distance) continue;
        if (g.area[h] > 0.2 * mean_area && dot(g.nrm[h], r.n) < cos_t) continue;
        reg[h] = id;
        members.push_back(uint32_t(h));
        r.add(g, h);
        if (r.a > 1.3 * fitted_area && members.size() >= 8) { r.fit(); fitted_area = r.a; }
      }
    }
    r.fit();
    if (r.a < P.min_plane_area) {
      for (uint32_t f : members) { reg[f] = -1; tried[f] = 1; }
      continue;
    }
    regions.push_back(r);
  }
  return reg;
}

using UnionFind = owt::UnionFind<int32_t>;

/// Recomputes regions from a per-face assignment and renumbers them compactly (order of the
/// smallest face index), dropping empty ids. Returns the number of regions.
std::size_t rebuild_regions(const DualGraph& g, std::vector<int32_t>& seg, std::vector<Region>& regions) {
  std::vector<int32_t> remap;
  int32_t next = 0;
  std::vector<Region> out;
  for (std::size_t f = 0; f < g.n; ++f) {
    int32_t s = seg[f];
    if (s < 0) continue;
    if (std::size_t(s) >= remap.size()) remap.resize(s + 1, -1);
    if (remap[s] < 0) { remap[s] = next++; out.emplace_back(); }
    seg[f] = remap[s];
    out[seg[f]].add(g, f);
  }
  for (auto& r : out) r.fit();
  regions = std::move(out);
  return regions.size();
}

/// Data cost of face f on plane r (area-weighted; distance in plane_distance units, normal term).
double plane_cost(const DualGraph& g, std::size_t f, const Region& r, double dist_unit) {
  double t = r.dist(g.cen[f]) / dist_unit;
  return g.area[f] * (std::min(t * t, 9.0) + 4.0 * (1.0 - dot(g.nrm[f], r.n)));
}

/// Graph-cut refinement of plane boundaries inside each building. Faces whose label may change
/// are those with another building segment within `refine_band` rings.
void refine_planes(const DualGraph& g, const SegmentParams& P, const std::vector<int32_t>& bld, std::vector<int32_t>& seg,
                   const std::vector<Region>& regions) {
  const std::size_t n = g.n;
  constexpr int K = 4;
  Big<std::array<int32_t, K>> cand(n), prev(n);
  pfor(n, [&](std::size_t f) { cand[f].fill(-1); if (seg[f] >= 0 && bld[f] >= 0) cand[f][0] = seg[f]; });
  auto insert = [](std::array<int32_t, K>& c, int32_t s) {
    for (int k = 0; k < K; ++k) { if (c[k] == s) return; if (c[k] < 0) { c[k] = s; return; } }
  };
  for (int it = 0; it < std::max(1, P.refine_band); ++it) {
    std::swap(cand, prev);
    // each face rebuilds its own list from the previous round: same result on any thread count
    pfor(n, [&](std::size_t f) {
      cand[f] = prev[f];
      if (bld[f] < 0 || seg[f] < 0) return;
      for (int k = 0; k < 3; ++k) {
        int32_t h = g.nb[f][k];
        if (h < 0 || bld[h] != bld[f]) continue;
        for (int32_t s : prev[h]) if (s >= 0) insert(cand[f], s);
      }
    });
  }
  prev = {};
  auto has = [&](std::size_t f, int32_t s) { for (int32_t c : cand[f]) if (c == s) return true; return false; };
  const double wscale = P.refine_smoothness * g.mean_edge;
  auto w_of = [&](std::size_t f, int k) { return wscale * g.len[f][k] * g.kt[f][k]; };

  if (P.refine == RefineMethod::alpha_expansion) {
    int nb_buildings = 0;
    for (int32_t b : bld) nb_buildings = std::max(nb_buildings, b + 1);
    std::vector<std::vector<uint32_t>> free_of(nb_buildings);
    for (std::size_t f = 0; f < n; ++f) if (bld[f] >= 0 && seg[f] >= 0 && cand[f][1] >= 0) free_of[bld[f]].push_back(uint32_t(f));
    std::vector<int32_t> local(n, -1);
    for (int b = 0; b < nb_buildings; ++b) {
      const auto& nodes = free_of[b];
      if (nodes.size() < 2) continue;
      std::vector<int32_t> labels_of;  // local label -> segment
      for (uint32_t f : nodes) for (int32_t s : cand[f]) if (s >= 0) labels_of.push_back(s);
      std::sort(labels_of.begin(), labels_of.end());
      labels_of.erase(std::unique(labels_of.begin(), labels_of.end()), labels_of.end());
      if (labels_of.size() < 2) continue;
      for (std::size_t i = 0; i < nodes.size(); ++i) local[nodes[i]] = int32_t(i);
      std::vector<std::vector<double>> cost(labels_of.size(), std::vector<double>(nodes.size()));
      std::vector<CutEdge> edges;
      std::vector<std::size_t> lab(nodes.size());
      for (std::size_t i = 0; i < nodes.size(); ++i) {
        uint32_t f = nodes[i];
        for (std::size_t l = 0; l < labels_of.size(); ++l) {
          int32_t s = labels_of[l];
          cost[l][i] = has(f, s) ? plane_cost(g, f, regions[s], P.plane_distance) : 1e6 * (g.area[f] + 1e-6);
          if (s == seg[f]) lab[i] = l;
        }
        for (int k = 0; k < 3; ++k) {
          int32_t h = g.nb[f][k];
          if (h < 0 || bld[h] != b || seg[h] < 0) continue;
          if (local[h] >= 0) { if (uint32_t(h) > f) edges.push_back({int32_t(i), local[h], w_of(f, k)}); continue; }
          for (std::size_t l = 0; l < labels_of.size(); ++l) if (labels_of[l] != seg[h]) cost[l][i] += w_of(f, k);
        }
      }
      alpha_expansion(edges, cost, lab);
      for (std::size_t i = 0; i < nodes.size(); ++i) { seg[nodes[i]] = labels_of[lab[i]]; local[nodes[i]] = -1; }
    }
    return;
  }
  // Sequential binary cuts, one per adjacent segment pair (in id order).
  std::vector<std::pair<int32_t, int32_t>> pairs;
  for (std::size_t f = 0; f < n; ++f) {
    if (seg[f] < 0 || bld[f] < 0) continue;
    for (int k = 0; k < 3; ++k) {
      int32_t h = g.nb[f][k];
      if (h >= 0 && seg[h] >= 0 && bld[h] == bld[f] && seg[h] != seg[f])
        pairs.emplace_back(std::min(seg[f], seg[h]), std::max(seg[f], seg[h]));
    }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  std::vector<std::vector<uint32_t>> faces_of(regions.size());
  for (std::size_t f = 0; f < n; ++f) if (seg[f] >= 0 && bld[f] >= 0 && cand[f][1] >= 0) faces_of[seg[f]].push_back(uint32_t(f));
  std::vector<int32_t> local(n, -1);
  for (auto [A, B] : pairs) {
    std::vector<uint32_t> nodes;
    for (int32_t s : {A, B})
      for (uint32_t f : faces_of[s]) if ((seg[f] == A || seg[f] == B) && has(f, A) && has(f, B)) nodes.push_back(f);
    std::sort(nodes.begin(), nodes.end());
    nodes.erase(std::unique(nodes.begin(), nodes.end()), nodes.end());
    if (nodes.size() < 2) continue;
    for (std::size_t i = 0; i < nodes.size(); ++i) local[nodes[i]] = int32_t(i);
    std::vector<double> c0(nodes.size()), c1(nodes.size());
    std::vector<CutEdge> edges;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      uint32_t f = nodes[i];
      c0[i] = plane_cost(g, f, regions[A], P.plane_distance);
      c1[i] = plane_cost(g, f, regions[B], P.plane_distance);
      for (int k = 0; k < 3; ++k) {
        int32_t h = g.nb[f][k];
        if (h < 0 || bld[h] != bld[f] || seg[h] < 0) continue;
        if (local[h] >= 0) { if (uint32_t(h) > f) edges.push_back({int32_t(i), local[h], w_of(f, k)}); continue; }
        if (seg[h] != A) c0[i] += w_of(f, k);
        if (seg[h] != B) c1[i] += w_of(f, k);
      }
    }
    auto cut = binary_min_cut(c0, c1, edges);
    for (std::size_t i = 0; i < nodes.size(); ++i) { seg[nodes[i]] = cut[i] ? B : A; local[nodes[i]] = -1; }
    // keep faces_of consistent: moved faces are listed under both ids already (filtered by seg)
    for (uint32_t f : nodes) { faces_of[A].push_back(f); faces_of[B].push_back(f); }
    for (int32_t s : {A, B}) {
      auto& v = faces_of[s];
      std::sort(v.begin(), v.end());
      v.erase(std::unique(v.begin(), v.end()), v.end());
    }
  }
}

/// Principal curvatures (1/m) of a quadric w = a u² + b uv + c v² + d u + e v + f fitted (area
/// weighted least squares) to the face centroids of each region, in the frame of its plane
/// (u, v along the plane, w along its normal, origin at the area centroid). Regions of fewer than
/// `min_faces` faces get {0, 0}. Per region: {smaller |κ|, larger |κ|}.
std::vector<std::array<double, 2>> region_curvatures(const DualGraph& g, const std::vector<int32_t>& seg,
                                                     const std::vector<Region>& regions, std::size_t min_faces) {
  const std::size_t R = regions.size();
  struct Frame { Vec3 o, t1, t2, n; double scale = 1; };
  std::vector<Frame> fr(R);
  for (std::size_t r = 0; r < R; ++r) {
    const Region& rg = regions[r];
    Frame& F = fr[r];
    F.n = rg.n;
    F.o = rg.a > 0 ? rg.sc / rg.a : Vec3{};
    Vec3 a = std::fabs(F.n.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
    F.t1 = normalized(cross(a, F.n));
    F.t2 = cross(F.n, F.t1);
    F.scale = std::max(0.5 * norm(rg.box.extent()), 1e-3);  // conditions the normal equations
  }
  // normal equations A p = b over the basis (u², uv, v², u, v, 1) in scaled coordinates
  std::vector<std::array<double, 36>> A(R);
  std::vector<std::array<double, 6>> B(R);
  std::vector<std::size_t> count(R, 0);
  for (auto& a : A) a.fill(0);
  for (auto& b : B) b.fill(0);
  for (std::size_t f = 0; f < g.n; ++f) {
    const int32_t r = seg[f];
    if (r < 0) continue;
    const Frame& F = fr[r];
    const Vec3 q = g.cen[f] - F.o;
    const double u = dot(q, F.t1) / F.scale, v = dot(q, F.t2) / F.scale, w = dot(q, F.n) / F.scale, wt = g.area[f];
    const double phi[6] = {u * u, u * v, v * v, u, v, 1};
    for (int i = 0; i < 6; ++i) {
      for (int j = 0; j < 6; ++j) A[r][i * 6 + j] += wt * phi[i] * phi[j];
      B[r][i] += wt * phi[i] * w;
    }
    ++count[r];
  }
  std::vector<std::array<double, 2>> out(R, {0.0, 0.0});
  for (std::size_t r = 0; r < R; ++r) {
    if (count[r] < std::max<std::size_t>(min_faces, 6)) continue;
    auto& M = A[r];
    auto& y = B[r];
    double tr = 0;
    for (int i = 0; i < 6; ++i) tr += M[i * 6 + i];
    for (int i = 0; i < 6; ++i) M[i * 6 + i] += 1e-9 * tr;  // tiny ridge against degenerate layouts
    bool ok = true;
    for (int c = 0; c < 6 && ok; ++c) {  // Gaussian elimination, partial pivoting
      int piv = c;
      for (int i = c + 1; i < 6; ++i) if (std::fabs(M[i * 6 + c]) > std::fabs(M[piv * 6 + c])) piv = i;
      if (std::fabs(M[piv * 6 + c]) < 1e-300) { ok = false; break; }
      if (piv != c) { for (int j = 0; j < 6; ++j) std::swap(M[c * 6 + j], M[piv * 6 + j]); std::swap(y[c], y[piv]); }
      for (int i = c + 1; i < 6; ++i) {
        const double m = M[i * 6 + c] / M[c * 6 + c];
        for (int j = c; j < 6; ++j) M[i * 6 + j] -= m * M[c * 6 + j];
        y[i] -= m * y[c];
      }
    }
    if (!ok) continue;
    double x[6];
    for (int i = 5; i >= 0; --i) {
      double t = y[i];
      for (int j = i + 1; j < 6; ++j) t -= M[i * 6 + j] * x[j];
      x[i] = t / M[i * 6 + i];
    }
    // Hessian of w(u, v) in metres: [[2a, b], [b, 2c]] / scale
    const double h11 = 2 * x[0] / fr[r].scale, h12 = x[1] / fr[r].scale, h22 = 2 * x[2] / fr[r].scale;
    const double m = 0.5 * (h11 + h22), dsc = std::sqrt(0.25 * (h11 - h22) * (h11 - h22) + h12 * h12);
    const double k1 = std::fabs(m - dsc), k2 = std::fabs(m + dsc);
    out[r] = {std::min(k1, k2), std::max(k1, k2)};
  }
  return out;
}

/// Throws UsageError naming the first SegmentParams field that is out of range.
void check_params(const SegmentParams& p) {
  auto need = [](bool ok, const char* field, const char* rule, auto value) {
    param_check::require(ok, "segment", field, rule, value);
  };
  auto pos = [](double v) { return v > 0 && std::isfinite(v); };
  need(pos(p.plane_distance), "plane_distance", "finite and > 0", p.plane_distance);
  need(pos(p.plane_angle_deg) && p.plane_angle_deg < 90, "plane_angle_deg", "in (0, 90)", p.plane_angle_deg);
  need(pos(p.ground_height_sigma), "ground_height_sigma", "finite and > 0", p.ground_height_sigma);
  need(p.min_plane_area >= 0, "min_plane_area", ">= 0", p.min_plane_area);
  need(p.wall_max_nz > 0 && p.wall_max_nz < 1, "wall_max_nz", "in (0, 1)", p.wall_max_nz);
  need(p.wall_min_height >= 0, "wall_min_height", ">= 0", p.wall_min_height);
  need(p.ground_smoothness >= 0, "ground_smoothness", ">= 0", p.ground_smoothness);
  need(p.refine_smoothness >= 0, "refine_smoothness", ">= 0", p.refine_smoothness);
  need(p.convex_eta > 0 && p.convex_eta <= 1, "convex_eta", "in (0, 1]", p.convex_eta);
  need(p.absorb_area >= 0, "absorb_area", ">= 0", p.absorb_area);
  need(p.absorb_distance >= 0, "absorb_distance", ">= 0", p.absorb_distance);
  need(p.merge_angle_deg >= 0, "merge_angle_deg", ">= 0", p.merge_angle_deg);
  need(p.merge_distance >= 0, "merge_distance", ">= 0", p.merge_distance);
  need(p.clutter_max_radius >= 0, "clutter_max_radius", ">= 0", p.clutter_max_radius);
  need(p.clutter_max_area >= 0, "clutter_max_area", ">= 0", p.clutter_max_area);
  need(p.clutter_flat_roof_share >= 0 && p.clutter_flat_roof_share <= 1, "clutter_flat_roof_share", "in [0, 1]",
       p.clutter_flat_roof_share);
  need(p.building_gap >= 0, "building_gap", ">= 0", p.building_gap);
  need(p.split_min_roof_area >= 0, "split_min_roof_area", ">= 0", p.split_min_roof_area);
  need(p.refine_band >= 0, "refine_band", ">= 0", p.refine_band);
  need(p.building_min_area >= 0, "building_min_area", ">= 0", p.building_min_area);
  need(p.ground_seed_height > 0, "ground_seed_height", "> 0", p.ground_seed_height);
  need(p.threads >= 0, "threads", ">= 0", p.threads);
  need(p.building_min_roof_area >= 0, "building_min_roof_area", ">= 0", p.building_min_roof_area);
  need(p.capture_edge_margin >= 0, "capture_edge_margin", ">= 0", p.capture_edge_margin);
  need(p.vegetation_max_share >= 0 && p.vegetation_max_share <= 1, "vegetation_max_share", "in [0, 1]", p.vegetation_max_share);
  need(p.vegetation_ray_distance > 0, "vegetation_ray_distance", "> 0", p.vegetation_ray_distance);
  need(p.tank_max_radius >= 0, "tank_max_radius", ">= 0", p.tank_max_radius);
  need(p.tank_min_radius >= 0, "tank_min_radius", ">= 0", p.tank_min_radius);
  need(p.tank_min_inliers >= 0 && p.tank_min_inliers <= 1, "tank_min_inliers", "in [0, 1]", p.tank_min_inliers);
  need(p.tank_min_steep_share >= 0 && p.tank_min_steep_share <= 1, "tank_min_steep_share", "in [0, 1]", p.tank_min_steep_share);
  need(p.tank_max_residual >= 0, "tank_max_residual", ">= 0", p.tank_max_residual);
  need(p.tank_min_arc_deg >= 0 && p.tank_min_arc_deg <= 360, "tank_min_arc_deg", "in [0, 360]", p.tank_min_arc_deg);
}

}  // namespace

RefineMethod parse_refine_method(const std::string& t) {
  if (t == "alpha" || t == "alpha_expansion" || t == "alpha-expansion") return RefineMethod::alpha_expansion;
  if (t == "binary") return RefineMethod::binary;
  if (t == "none") return RefineMethod::none;
  throw UsageError("unknown refinement '" + t + "' (alpha, binary, none)");
}

const char* to_string(RefineMethod m) {
  return m == RefineMethod::alpha_expansion ? "alpha_expansion" : m == RefineMethod::binary ? "binary" : "none";
}

namespace {
/// Marks the regions that are wall planes (near-vertical, at least wall_min_height tall) and counts them.
std::vector<uint8_t> wall_regions(const std::vector<Region>& regions, const SegmentParams& P, std::size_t& count) {
  std::vector<uint8_t> wall_region(regions.size(), 0);
  for (std::size_t r = 0; r < regions.size(); ++r)
    if (std::fabs(regions[r].n.z) < P.wall_max_nz && regions[r].zmax - regions[r].zmin >= P.wall_min_height) {
      wall_region[r] = 1;
      ++count;
    }
  return wall_region;
}

/// Ground min-cut over the dual graph: per-face costs from height above bare earth `h`, normal and
/// wall regions, Katz–Tal weighted smoothness edges. Returns 1 per non-ground face; sets `maxflow`.
std::vector<uint8_t> ground_cut(const DualGraph& g, const Big<float>& h, const std::vector<int32_t>& reg,
                                const std::vector<uint8_t>& wall_region, const SegmentParams& P, double* maxflow) {
  const std::size_t n = g.n;
  std::vector<double> c0(n), c1(n);  // binary_min_cut takes std::vector
  const double wscale = P.ground_smoothness * g.mean_edge;
  // edge slots: each face lists its edges to higher-numbered faces at a prefix-sum offset
  std::vector<uint32_t> first_edge(n + 1, 0);
  for (std::size_t f = 0; f < n; ++f)
    first_edge[f + 1] = first_edge[f] + (g.nb[f][0] > int32_t(f)) + (g.nb[f][1] > int32_t(f)) + (g.nb[f][2] > int32_t(f));
  std::vector<CutEdge> edges(first_edge[n]);
  pfor(n, [&](std::size_t f) {
    double nz = g.nrm[f].z;
    bool wall = reg[f] >= 0 && wall_region[reg[f]];
    if (std::fabs(h[f]) < P.ground_seed_height && nz > P.ground_seed_min_nz) { c0[f] = 0; c1[f] = kInf; }
    else if (wall || h[f] > P.nonground_height) { c0[f] = kInf; c1[f] = 0; }
    else {
      double ph = std::exp(-(h[f] / P.ground_height_sigma) * (h[f] / P.ground_height_sigma));
      double t = std::clamp((nz - 0.2) / 0.4, 0.0, 1.0);
      double p = ph * t * t * (3 - 2 * t);
      c0[f] = g.area[f] * (1 - p);
      c1[f] = g.area[f] * p;
    }
    uint32_t e = first_edge[f];
    for (int k = 0; k < 3; ++k) {
      int32_t o = g.nb[f][k];
      if (o > int32_t(f)) edges[e++] = {int32_t(f), o, wscale * g.len[f][k] * g.kt[f][k]};
    }
  });
  first_edge = {};
  return binary_min_cut(c0, c1, edges, maxflow);
}

/// Merges adjacent segments whose planes agree within merge_angle_deg and merge_distance; rebuilds regions.
void merge_coplanar(const DualGraph& g, const SegmentParams& P, std::vector<int32_t>& seg, std::vector<Region>& regions) {
  UnionFind uf(regions.size());
  const double cos_m = std::cos(P.merge_angle_deg * M_PI / 180.0);
  std::vector<std::pair<int32_t, int32_t>> adj;
  for (std::size_t f = 0; f < g.n; ++f)
    for (int k = 0; k < 3; ++k) {
      int32_t o = g.nb[f][k];
      if (o >= 0 && seg[f] >= 0 && seg[o] >= 0 && seg[f] < seg[o]) adj.emplace_back(seg[f], seg[o]);
    }
  std::sort(adj.begin(), adj.end());
  adj.erase(std::unique(adj.begin(), adj.end()), adj.end());
  for (auto [a, b] : adj) {
    const Region &A = regions[a], &B = regions[b];
    if (dot(A.n, B.n) < cos_m) continue;
    if (A.dist(B.sc / B.a) > P.merge_distance || B.dist(A.sc / A.a) > P.merge_distance) continue;
    uf.unite(a, b);
  }
  for (auto& s : seg) if (s >= 0) s = uf.find(s);
  rebuild_regions(g, seg, regions);
}

/// Grows segments breadth-first into unsegmented non-ground faces within absorb_distance of their plane.
void grow_into_unplanar(const DualGraph& g, const SegmentParams& P, const std::vector<uint8_t>& nonground,
                        std::vector<int32_t>& seg, const std::vector<Region>& regions) {
  std::vector<uint32_t> frontier;
  for (std::size_t f = 0; f < g.n; ++f) if (seg[f] >= 0) frontier.push_back(uint32_t(f));
  for (std::size_t qi = 0; qi < frontier.size(); ++qi) {
    uint32_t f = frontier[qi];
    for (int k = 0; k < 3; ++k) {
      int32_t o = g.nb[f][k];
      if (o < 0 || !nonground[o] || seg[o] >= 0) continue;
      if (regions[seg[f]].dist(g.cen[o]) > P.absorb_distance) continue;
      seg[o] = seg[f];
      frontier.push_back(uint32_t(o));
    }
  }
}

/// Small unplanar non-ground patches (below absorb_area) enclosed by segments join the neighbouring
/// segment with the longest shared edge.
void join_small_patches(const DualGraph& g, const SegmentParams& P, const std::vector<uint8_t>& nonground,
                        std::vector<int32_t>& seg) {
  const std::size_t n = g.n;
  std::vector<uint8_t> seen(n, 0);
  std::vector<uint32_t> patch;
  for (std::size_t f0 = 0; f0 < n; ++f0) {
    if (!nonground[f0] || seg[f0] >= 0 || seen[f0]) continue;
    patch.assign(1, uint32_t(f0));
    seen[f0] = 1;
    double area = 0;
    std::vector<std::pair<int32_t, double>> contact;
    for (std::size_t qi = 0; qi < patch.size(); ++qi) {
      uint32_t f = patch[qi];
      area += g.area[f];
      for (int k = 0; k < 3; ++k) {
        int32_t o = g.nb[f][k];
        if (o < 0 || !nonground[o]) continue;
        if (seg[o] >= 0) { contact.emplace_back(seg[o], g.len[f][k]); continue; }
        if (!seen[o]) { seen[o] = 1; patch.push_back(uint32_t(o)); }
      }
    }
    if (area >= P.absorb_area || contact.empty()) continue;
    std::sort(contact.begin(), contact.end());
    int32_t best = -1; double best_len = -1;
    for (std::size_t i = 0; i < contact.size();) {
      std::size_t j = i; double l = 0;
      while (j < contact.size() && contact[j].first == contact[i].first) l += contact[j++].second;
      if (l > best_len) { best_len = l; best = contact[i].first; }
      i = j;
    }
    for (uint32_t f : patch) seg[f] = best;
  }
}

/// Absorption: dissolves tiny or narrow segments, then grows segments into unplanar non-ground
/// faces near their plane and lets small enclosed patches join a neighbour; rebuilds regions.
void absorb_segments(const DualGraph& g, const SegmentParams& P, const std::vector<uint8_t>& nonground,
                     std::vector<int32_t>& seg, std::vector<Region>& regions) {
  for (auto& s : seg) if (s >= 0 && (regions[s].a < P.absorb_area || regions[s].width() < P.absorb_width)) s = -1;
  rebuild_regions(g, seg, regions);
  grow_into_unplanar(g, P, nonground, seg, regions);
  join_small_patches(g, P, nonground, seg);
  rebuild_regions(g, seg, regions);
}

/// Clutter: curved segments (tree crowns, blobs) are not planes; their faces lose the segment and
/// end as label 2 (absorption is over, and refinement only moves faces between building segments).
/// Returns the number of segments dropped; rebuilds regions.
std::size_t drop_curved_clutter(const DualGraph& g, const SegmentParams& P, std::vector<int32_t>& seg,
                                std::vector<Region>& regions) {
  std::size_t dropped = 0;
  const auto curv = region_curvatures(g, seg, regions, 12);
  // Small flat roofs: the area of each segment's faces within 10° of its plane.
  constexpr double kFlatRoofNz = 0.9, kFaceWithinCos = 0.98481;  // ~25°, 10°
  std::vector<double> aligned(regions.size(), 0);
  if (P.clutter_flat_roof_share < 1)
    for (std::size_t f = 0; f < g.n; ++f) {
      const int32_t s = seg[f];
      if (s >= 0 && regions[std::size_t(s)].n.z >= kFlatRoofNz && dot(g.nrm[f], regions[std::size_t(s)].n) >= kFaceWithinCos)
        aligned[std::size_t(s)] += g.area[f];
    }
  std::vector<uint8_t> curved(regions.size(), 0);
  for (std::size_t r = 0; r < regions.size(); ++r) {
    const bool flat_roof = P.clutter_flat_roof_share < 1 && regions[r].n.z >= kFlatRoofNz &&
                           aligned[r] >= P.clutter_flat_roof_share * regions[r].a;
    curved[r] = curv[r][1] * P.clutter_max_radius > 1 && regions[r].a < P.clutter_max_area && !flat_roof;
    dropped += curved[r];
  }
  for (auto& sg : seg) if (sg >= 0 && curved[sg]) sg = -1;
  rebuild_regions(g, seg, regions);
  return dropped;
}

/// Pieces: connected groups of segmented faces (piece id per face, -1 unsegmented).
int32_t segmented_pieces(const DualGraph& g, const std::vector<int32_t>& seg, std::vector<int32_t>& piece) {
  piece.assign(g.n, -1);
  int32_t next = 0;
  std::vector<uint32_t> comp;
  for (std::size_t f0 = 0; f0 < g.n; ++f0) {
    if (seg[f0] < 0 || piece[f0] != -1) continue;
    comp.assign(1, uint32_t(f0));
    piece[f0] = next;
    for (std::size_t qi = 0; qi < comp.size(); ++qi)
      for (int k = 0; k < 3; ++k) {
        const int32_t o = g.nb[comp[qi]][k];
        if (o >= 0 && seg[o] >= 0 && piece[o] == -1) { piece[o] = next; comp.push_back(uint32_t(o)); }
      }
    ++next;
  }
  return next;
}

/// Unites the pieces that unsegmented non-ground faces join within `gap` metres (centroid to
/// centroid): a multi-source Dijkstra from every segmented face over the unsegmented ones; two
/// fronts of different pieces that meet with d1 + step + d2 <= gap are one building.
void bridge_pieces(const DualGraph& g, const std::vector<uint8_t>& nonground, const std::vector<int32_t>& piece,
                   double gap, UnionFind& groups) {
  if (!(gap > 0)) return;
  std::vector<float> dist(g.n, INFINITY);
  std::vector<int32_t> owner(piece.begin(), piece.end());
  using Item = std::pair<float, uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
  for (std::size_t f = 0; f < g.n; ++f)
    if (piece[f] >= 0) {
      dist[f] = 0;
      // Only the rim of a piece can reach outside it.
      for (int k = 0; k < 3; ++k) {
        const int32_t o = g.nb[f][k];
        if (o >= 0 && piece[o] < 0 && nonground[o]) { queue.push({0.0f, uint32_t(f)}); break; }
      }
    }
  while (!queue.empty()) {
    const auto [d, f] = queue.top();
    queue.pop();
    if (d > dist[f]) continue;
    for (int k = 0; k < 3; ++k) {
      const int32_t o = g.nb[f][k];
      if (o < 0 || !nonground[o]) continue;
      const float step = float(norm(g.cen[o] - g.cen[f]));
      if (owner[o] >= 0 && owner[o] != owner[f]) {
        if (double(d) + step + double(dist[o]) <= gap) groups.unite(owner[f], owner[o]);
        continue;
      }
      if (piece[o] >= 0) continue;
      const float nd = d + step;
      if (nd < dist[o] && double(nd) <= gap) {
        dist[o] = nd;
        owner[o] = owner[f];
        queue.push({nd, uint32_t(o)});
      }
    }
  }
}

/// Attached buildings (SegmentParams::split_min_roof_area, docs/segment.md): splits every
/// building group (`group[f]`: the group root of a segmented face of a building, else -1) whose
/// roof falls into two or more large roof units. Roof segments face up at most 60° steep and
/// have the instance rules' roof area; two of them that share at least 1 m of edge are one unit
/// when they meet at a convex edge (a ridge, a hip, the bend of a vault: each one's centroid
/// lies below the other's plane) or are within 10° of coplanar; a valley (concave) or a step
/// between them is where two attached buildings meet. A unit whose roof lies mostly inside the convex
/// hull of a larger unit's roof is part of it (a penthouse or stair head on a roof). Every other
/// segment of a split group goes to a large unit that reaches its top half metre first over the
/// group's segmented faces and short unsegmented gaps: of those with at least a quarter of the
/// best share, the one whose roof top is nearest to the segment's top (a step wall belongs to
/// the part whose roof it rises to); unreached, to the one with the nearest roof centroid. A
/// segment that two units reach (a facade shared by two attached buildings) is cut: a face that
/// another unit reached first goes to the unit whose roof is horizontally nearest (within 3 m;
/// ties within 0.25 m stay with the segment's unit) and gets a new segment id (`seg` is
/// relabelled; rebuild the regions after). A unit whose part fails `building_min_area` or
/// `building_min_height` is dropped and the rest assigned again (a group left with one unit is
/// not split). Returns per face the unit (a region id) of its part, -1 where the group is not
/// split; empty when nothing is split.
std::vector<int32_t> split_attached(const DualGraph& g, const SegmentParams& P, const BareEarth& bare_earth,
                                    const std::vector<Region>& regions, const std::vector<uint8_t>& nonground,
                                    std::vector<int32_t>& seg, const std::vector<int32_t>& group) {
  if (!(P.split_min_roof_area > 0) || regions.empty()) return {};
  const std::size_t nr = regions.size();
  constexpr double kMinRoofNz = 0.5;         // 60°: as LodParams::roof_max_slope_deg
  constexpr double kMinSharedEdge = 1.0;     // m
  constexpr double kCoplanarCos = 0.9848;    // 10°
  // The group of each region (a region lies in one group) and which regions are roof segments.
  std::vector<int32_t> region_group(nr, -1);
  for (std::size_t f = 0; f < g.n; ++f)
    if (group[f] >= 0 && seg[f] >= 0 && region_group[std::size_t(seg[f])] < 0) region_group[std::size_t(seg[f])] = group[f];
  std::vector<uint8_t> roof(nr, 0);
  for (std::size_t r = 0; r < nr; ++r)
    roof[r] = region_group[r] >= 0 && regions[r].n.z >= kMinRoofNz && regions[r].a >= std::max(P.building_min_roof_area, 1.0);
  // Shared edge length of each pair of adjacent roof segments.
  std::unordered_map<uint64_t, double> shared;
  for (std::size_t f = 0; f < g.n; ++f) {
    const int32_t s = seg[f];
    if (group[f] < 0 || s < 0 || !roof[std::size_t(s)]) continue;
    for (int k = 0; k < 3; ++k) {
      const int32_t o = g.nb[f][k];
      if (o < 0 || group[o] != group[f] || seg[o] <= s || !roof[std::size_t(seg[o])]) continue;
      shared[(uint64_t(uint32_t(s)) << 32) | uint32_t(seg[o])] += g.len[f][k];
    }
  }
  const auto centroid = [&](std::size_t r) { return regions[r].sc / regions[r].a; };
  UnionFind units(nr);
  for (const auto& [key, len] : shared) {
    if (len < kMinSharedEdge) continue;
    const std::size_t s = std::size_t(key >> 32), t = std::size_t(key & 0xffffffffu);
    const Region& a = regions[s];
    const Region& b = regions[t];
    const bool coplanar = dot(a.n, b.n) > kCoplanarCos;
    // Convex: each segment's centroid lies below the other's plane.
    const bool convex = dot(b.n, centroid(s)) + b.d < 0 && dot(a.n, centroid(t)) + a.d < 0;
    if (coplanar || convex) units.unite(uint32_t(s), uint32_t(t));
  }
  // Unit roof areas and hulls; a unit mostly inside a larger unit's hull joins it.
  std::vector<double> unit_area(nr, 0);
  for (std::size_t r = 0; r < nr; ++r)
    if (roof[r]) unit_area[units.find(uint32_t(r))] += regions[r].a;
  std::vector<std::vector<std::array<double, 2>>> unit_points(nr);
  for (std::size_t f = 0; f < g.n; ++f)
    if (group[f] >= 0 && seg[f] >= 0 && roof[std::size_t(seg[f])])
      unit_points[units.find(uint32_t(seg[f]))].push_back({g.cen[f].x, g.cen[f].y});
  std::unordered_map<int32_t, std::vector<uint32_t>> large;  // group -> its large units, largest first
  for (std::size_t r = 0; r < nr; ++r)
    if (roof[r] && std::size_t(units.find(uint32_t(r))) == r && unit_area[r] >= P.split_min_roof_area)
      large[region_group[r]].push_back(uint32_t(r));
  std::vector<int32_t> unit_of(nr, -1);  // the large unit of each region of a split group
  bool any = false;
  for (auto& [grp, list] : large) {
    if (list.size() < 2) continue;
    std::sort(list.begin(), list.end(), [&](uint32_t a, uint32_t b) {
      return unit_area[a] != unit_area[b] ? unit_area[a] > unit_area[b] : a < b;
    });
    // Largest first: each unit is kept or joins the first kept unit whose roof hull holds most
    // of its roof faces.
    std::vector<uint32_t> kept;
    std::vector<std::vector<std::array<double, 2>>> hulls;  // of the kept units
    std::unordered_map<uint32_t, uint32_t> host;             // every large unit -> its kept unit
    for (uint32_t u : list) {
      uint32_t h = u;
      for (std::size_t i = 0; i < kept.size() && h == u; ++i) {
        std::size_t in = 0;
        for (const auto& q : unit_points[u]) in += inside_convex(hulls[i], q);
        if (2 * in > unit_points[u].size()) h = kept[i];
      }
      host[u] = h;
      if (h == u) {
        kept.push_back(u);
        hulls.push_back(convex_hull(unit_points[u]));
      } else {
        unit_area[h] += unit_area[u];
      }
    }
    if (kept.size() < 2) continue;
    // Roof segments of large units seed their kept unit.
    for (std::size_t r = 0; r < nr; ++r) {
      if (!roof[r] || region_group[r] != grp) continue;
      const auto it = host.find(units.find(uint32_t(r)));
      if (it != host.end()) unit_of[r] = int32_t(it->second);
    }
    any = true;
  }
  if (!any) return {};
  // Assign, then drop the units whose part fails the area or height rule (their segments go to
  // the other units) until every part passes; a group left with one unit is not split.
  std::vector<int32_t> part;
  std::vector<std::pair<uint32_t, int32_t>> relabel;  // face, new segment id
  for (;;) {
    // Nearest seeded unit over the group's segmented faces and across at most `building_gap` of
    // unsegmented non-ground faces between them (a rounded eave; multi-source Dijkstra, centroid
    // steps).
    const float max_gap = float(std::max(P.building_gap, 1.0));
    std::vector<float> dist(g.n, INFINITY), gap(g.n, 0.0f);
    std::vector<int32_t> reach(g.n, -1);
    using Item = std::pair<float, uint32_t>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> queue;
    for (std::size_t f = 0; f < g.n; ++f)
      if (group[f] >= 0 && seg[f] >= 0 && unit_of[std::size_t(seg[f])] >= 0) {
        dist[f] = 0;
        reach[f] = unit_of[std::size_t(seg[f])];
        queue.push({0.0f, uint32_t(f)});
      }
    while (!queue.empty()) {
      const auto [d, f] = queue.top();
      queue.pop();
      if (d > dist[f]) continue;
      const int32_t own = region_group[std::size_t(reach[f])];
      for (int k = 0; k < 3; ++k) {
        const int32_t o = g.nb[f][k];
        if (o < 0) continue;
        const float step = float(norm(g.cen[o] - g.cen[f]));
        const bool across = seg[o] < 0 && nonground[o];
        if (!across && (seg[o] < 0 || group[o] != own)) continue;
        const float run = across ? gap[f] + step : 0.0f;
        if (run > max_gap) continue;
        const float nd = d + step;
        if (nd < dist[o]) { dist[o] = nd; gap[o] = run; reach[o] = reach[f]; queue.push({nd, uint32_t(o)}); }
      }
    }
    // Votes of every other region of a split group: the area of its top half metre that each
    // unit reached first (a wall between two parts is the facade of the part whose roof it rises to).
    constexpr double kTopBand = 0.5;  // m
    std::unordered_map<uint64_t, double> votes;
    for (std::size_t f = 0; f < g.n; ++f) {
      if (group[f] < 0 || seg[f] < 0 || reach[f] < 0) continue;
      const std::size_t r = std::size_t(seg[f]);
      if (unit_of[r] < 0 && g.zhi[f] >= regions[r].zmax - kTopBand)
        votes[(uint64_t(uint32_t(r)) << 32) | uint32_t(reach[f])] += g.area[f];
    }
    // Among the units with at least a quarter of the best vote, the one whose roof top is nearest
    // to the segment's top (a wall rising from a low roof to a high one ends at the high roof).
    std::vector<float> unit_top(nr, -INFINITY);
    for (std::size_t f = 0; f < g.n; ++f)
      if (group[f] >= 0 && seg[f] >= 0 && unit_of[std::size_t(seg[f])] >= 0) {
        float& t = unit_top[std::size_t(unit_of[std::size_t(seg[f])])];
        t = std::max(t, g.zhi[f]);
      }
    std::vector<double> best(nr, 0);
    for (const auto& [key, a] : votes) best[std::size_t(key >> 32)] = std::max(best[std::size_t(key >> 32)], a);
    std::vector<int32_t> voted(nr, -1);
    std::vector<double> voted_gap(nr, INFINITY), voted_area(nr, 0);
    constexpr double kVoteShare = 0.25;
    for (const auto& [key, a] : votes) {
      const std::size_t r = std::size_t(key >> 32);
      const int32_t u = int32_t(key & 0xffffffffu);
      if (a < kVoteShare * best[r]) continue;
      const double gap_top = std::fabs(double(unit_top[std::size_t(u)]) - double(regions[r].zmax));
      const bool better = gap_top < voted_gap[r] - 1e-6 ||
                          (gap_top <= voted_gap[r] + 1e-6 && (a > voted_area[r] || (a == voted_area[r] && u < voted[r])));
      if (better) { voted[r] = u; voted_gap[r] = gap_top; voted_area[r] = a; }
    }
    // Roof faces of the seeded units on a horizontal grid, for the faces of a segment that two
    // units reach (a facade shared by two attached buildings).
    constexpr double kCell = 0.5, kReachXY = 3.0, kTieXY = 0.25;  // m
    const auto cell_of = [&](double v) { return int32_t(std::floor(v / kCell)); };
    const auto cell_key = [](int32_t i, int32_t j) { return (uint64_t(uint32_t(i)) << 32) | uint32_t(j); };
    std::unordered_map<uint64_t, std::vector<uint32_t>> roof_cells;
    for (std::size_t f = 0; f < g.n; ++f)
      if (group[f] >= 0 && seg[f] >= 0 && unit_of[std::size_t(seg[f])] >= 0) roof_cells[cell_key(cell_of(g.cen[f].x), cell_of(g.cen[f].y))].push_back(uint32_t(f));
    std::vector<uint8_t> contested(nr, 0);
    {
      std::vector<int32_t> first(nr, -1);
      for (std::size_t f = 0; f < g.n; ++f) {
        if (group[f] < 0 || seg[f] < 0 || reach[f] < 0 || unit_of[std::size_t(seg[f])] >= 0) continue;
        int32_t& u = first[std::size_t(seg[f])];
        if (u < 0) u = reach[f];
        else if (u != reach[f]) contested[std::size_t(seg[f])] = 1;
      }
    }
    part.assign(g.n, -1);
    relabel.clear();
    std::unordered_map<uint64_t, int32_t> split_id;  // (region, unit) -> new segment id
    int32_t next_id = int32_t(nr);
    for (std::size_t f = 0; f < g.n; ++f) {
      if (group[f] < 0 || seg[f] < 0) continue;
      const std::size_t r = std::size_t(seg[f]);
      if (unit_of[r] >= 0) { part[f] = unit_of[r]; continue; }
      if (voted[r] < 0) {  // not reached: the seeded unit of this group with the nearest roof centroid
        double nearest = INFINITY;
        const Vec3 c = centroid(r);
        for (std::size_t u = 0; u < nr; ++u)
          if (unit_of[u] == int32_t(u) && region_group[u] == group[f]) {
            const Vec3 d = centroid(u) - c;
            const double h = d.x * d.x + d.y * d.y;
            if (h < nearest) { nearest = h; voted[r] = int32_t(u); }
          }
      }
      part[f] = voted[r];
      // A face of a shared segment that another unit reached first: the unit whose roof is
      // horizontally nearest (ties: the winner).
      if (!contested[r] || reach[f] < 0 || reach[f] == voted[r]) continue;
      double best_d = INFINITY, winner_d = INFINITY;  // squared
      int32_t best_u = -1;
      const int32_t cx = cell_of(g.cen[f].x), cy = cell_of(g.cen[f].y);
      const int32_t reach_cells = int32_t(std::ceil(kReachXY / kCell));
      for (int32_t i = cx - reach_cells; i <= cx + reach_cells; ++i)
        for (int32_t j = cy - reach_cells; j <= cy + reach_cells; ++j) {
          const auto it = roof_cells.find(cell_key(i, j));
          if (it == roof_cells.end()) continue;
          for (uint32_t q : it->second) {
            if (group[q] != group[f]) continue;
            const double dx = g.cen[q].x - g.cen[f].x, dy = g.cen[q].y - g.cen[f].y, d = dx * dx + dy * dy;
            const int32_t u = unit_of[std::size_t(seg[q])];
            if (d < best_d) { best_d = d; best_u = u; }
            if (u == voted[r]) winner_d = std::min(winner_d, d);
          }
        }
      if (best_u < 0 || best_u == voted[r] || std::sqrt(winner_d) <= std::sqrt(best_d) + kTieXY) continue;
      part[f] = best_u;
      const auto [it, added] = split_id.try_emplace((uint64_t(r) << 32) | uint32_t(best_u), next_id);
      if (added) ++next_id;
      relabel.push_back({uint32_t(f), it->second});
    }
    std::unordered_map<int32_t, std::pair<double, double>> evidence;  // unit -> area, top
    for (std::size_t f = 0; f < g.n; ++f) {
      if (part[f] < 0) continue;
      auto& e = evidence.try_emplace(part[f], 0.0, -INFINITY).first->second;
      e.first += g.area[f];
      e.second = std::max(e.second, double(g.zhi[f]) - bare_earth.height(g.cen[f].x, g.cen[f].y));
    }
    bool dropped = false;
    for (std::size_t r = 0; r < nr; ++r) {
      if (unit_of[r] < 0) continue;
      const auto it = evidence.find(unit_of[r]);
      if (it == evidence.end() || it->second.first < P.building_min_area || it->second.second < P.building_min_height) {
        unit_of[r] = -1;
        dropped = true;
      }
    }
    if (!dropped) break;
    std::unordered_map<int32_t, std::set<int32_t>> left;  // group -> its remaining units
    for (std::size_t r = 0; r < nr; ++r)
      if (unit_of[r] >= 0) left[region_group[r]].insert(unit_of[r]);
    bool any_left = false;
    for (std::size_t r = 0; r < nr; ++r)
      if (unit_of[r] >= 0) {
        if (left[region_group[r]].size() < 2) unit_of[r] = -1;
        else any_left = true;
      }
    if (!any_left) return {};
  }
  for (const auto& [f, id] : relabel) seg[f] = id;
  return part;
}

/// Building instances: groups of segmented faces — connected, or joined by at most
/// `building_gap` of unsegmented non-ground surface (an eave's underside or a rounded corner the
/// clutter test dropped) — with enough area, height above bare earth, a wall and a roof (or a
/// face at the capture's edge, `at_edge`). Writes the instance per face to `bld` (-1 none),
/// unsegments the faces of rejected groups and returns the number of instances.
int32_t find_instances(const DualGraph& g, const SegmentParams& P, const BareEarth& bare_earth,
                       const std::vector<Region>& regions, const std::vector<uint8_t>& at_edge,
                       const std::vector<uint8_t>& nonground, const std::vector<uint8_t>* vegetation,
                       std::vector<int32_t>& seg, std::vector<int32_t>& bld, std::size_t* tanks, std::size_t* green,
                       std::size_t* sunken, std::size_t* split_instances) {
  std::vector<int32_t> piece;
  const int32_t np = segmented_pieces(g, seg, piece);
  UnionFind groups(static_cast<std::size_t>(np));
  bridge_pieces(g, nonground, piece, P.building_gap, groups);
  struct Evidence {
    double area = 0, top = -INFINITY, green = 0;
    bool wall = false, roof = false;
  };
  std::vector<Evidence> ev(static_cast<std::size_t>(np));
  for (auto& e : ev) e.roof = P.building_min_roof_area <= 0;
  for (std::size_t f = 0; f < g.n; ++f) {
    if (piece[f] < 0) continue;
    Evidence& e = ev[std::size_t(groups.find(piece[f]))];
    e.area += g.area[f];
    if (vegetation && (*vegetation)[f]) e.green += g.area[f];
    const Region& r = regions[seg[f]];
    if (std::fabs(r.n.z) < P.wall_max_nz && r.zmax - r.zmin >= P.building_wall_height) e.wall = true;
    if ((std::fabs(r.n.z) >= P.wall_max_nz && r.a >= P.building_min_roof_area) || at_edge[f]) e.roof = true;
    e.top = std::max(e.top, double(g.zhi[f]) - bare_earth.height(g.cen[f].x, g.cen[f].y));
  }
  // The geometric rules; tanks and vegetation are only looked for among the groups that pass them.
  const auto passes = [&](const Evidence& e) {
    return e.area >= P.building_min_area && e.top >= P.building_min_height && e.wall && e.roof;
  };
  // Vegetation: a group that shows mostly plant green in the source photos.
  std::vector<uint8_t> plant(static_cast<std::size_t>(np), 0);
  if (vegetation && P.vegetation_max_share < 1)
    for (std::size_t r = 0; r < ev.size(); ++r) {
      plant[r] = passes(ev[r]) && ev[r].green > P.vegetation_max_share * ev[r].area;
      if (plant[r] && green) ++*green;
    }
  // Storage tanks: the steep faces of a group that passes the other rules lie on a cylinder.
  std::vector<uint8_t> tank(static_cast<std::size_t>(np), 0);
  if (P.tank_max_radius > 0) {
    std::vector<std::vector<std::array<double, 3>>> steep(static_cast<std::size_t>(np));
    for (std::size_t f = 0; f < g.n; ++f) {
      if (piece[f] < 0 || !(g.area[f] > 0) || std::fabs(g.nrm[f].z) >= 0.5) continue;
      const std::size_t root = std::size_t(groups.find(piece[f]));
      if (passes(ev[root]) && !plant[root]) steep[root].push_back({g.cen[f].x, g.cen[f].y, g.area[f]});
    }
    for (std::size_t r = 0; r < steep.size(); ++r) {
      if (steep[r].size() < 3) continue;
      double steep_area = 0;
      for (const auto& q : steep[r]) steep_area += q[2];
      if (steep_area < P.tank_min_steep_share * ev[r].area) continue;
      const segment_detail::CircleFit c = segment_detail::fit_circle(steep[r], 0.3, 0.03);
      tank[r] = c.ok && c.radius >= P.tank_min_radius && c.radius <= P.tank_max_radius &&
                c.inlier_share >= P.tank_min_inliers && c.rms <= P.tank_max_residual * c.radius &&
                c.arc_deg >= P.tank_min_arc_deg;
      if (tank[r] && tanks) ++*tanks;
    }
  }
  // Basins and pits: a group whose top is not building_min_height over the ground around it
  // (the lower quarter of the ground faces in a ring of kRing metres around its box). The bare
  // earth under a pit is its floor, so the height test above passes them.
  std::vector<uint8_t> low(static_cast<std::size_t>(np), 0);
  if (P.building_min_height > 0) {
    constexpr double kRing = 3.0;
    struct Extent {  // of a group's face centroids in XY, and its highest face corner
      double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY, top = -INFINITY;
    };
    std::vector<Extent> box(static_cast<std::size_t>(np));
    for (std::size_t f = 0; f < g.n; ++f) {
      if (piece[f] < 0) continue;
      const std::size_t r = std::size_t(groups.find(piece[f]));
      if (!passes(ev[r]) || tank[r] || plant[r]) continue;
      Extent& b = box[r];
      b.x0 = std::min(b.x0, double(g.cen[f].x));
      b.y0 = std::min(b.y0, double(g.cen[f].y));
      b.x1 = std::max(b.x1, double(g.cen[f].x));
      b.y1 = std::max(b.y1, double(g.cen[f].y));
      b.top = std::max(b.top, double(g.zhi[f]));
    }
    constexpr double kCell = 4.0;
    const auto key = [&](double x, double y) {
      return hash_detail::pack_pair(uint32_t(int32_t(std::floor(x / kCell))), uint32_t(int32_t(std::floor(y / kCell))));
    };
    std::unordered_map<uint64_t, std::vector<uint32_t>> ground;
    for (std::size_t f = 0; f < g.n; ++f)
      if (!nonground[f]) ground[key(g.cen[f].x, g.cen[f].y)].push_back(uint32_t(f));
    std::vector<double> zs;
    for (std::size_t r = 0; r < box.size(); ++r) {
      const Extent& b = box[r];
      if (!(b.x1 >= b.x0)) continue;
      zs.clear();
      for (double x = std::floor((b.x0 - kRing) / kCell) * kCell; x <= b.x1 + kRing; x += kCell)
        for (double y = std::floor((b.y0 - kRing) / kCell) * kCell; y <= b.y1 + kRing; y += kCell) {
          auto it = ground.find(key(x + 0.5 * kCell, y + 0.5 * kCell));
          if (it == ground.end()) continue;
          for (uint32_t f : it->second) {
            const double cx = g.cen[f].x, cy = g.cen[f].y;
            const bool in_ring = cx >= b.x0 - kRing && cx <= b.x1 + kRing && cy >= b.y0 - kRing && cy <= b.y1 + kRing;
            const bool inside = cx > b.x0 && cx < b.x1 && cy > b.y0 && cy < b.y1;
            if (in_ring && !inside) zs.push_back(g.cen[f].z);
          }
        }
      if (zs.size() < 10) continue;
      std::nth_element(zs.begin(), zs.begin() + std::ptrdiff_t(zs.size() / 4), zs.end());
      low[r] = b.top < zs[zs.size() / 4] + P.building_min_height;
      if (low[r] && sunken) ++*sunken;
    }
  }
  // Attached buildings: the parts of groups whose roof falls into several roof units.
  std::vector<int32_t> group(g.n, -1);
  for (std::size_t f = 0; f < g.n; ++f) {
    if (piece[f] < 0) continue;
    const std::size_t r = std::size_t(groups.find(piece[f]));
    if (passes(ev[r]) && !tank[r] && !plant[r] && !low[r]) group[f] = int32_t(r);
  }
  const std::vector<int32_t> part = split_attached(g, P, bare_earth, regions, nonground, seg, group);
  // Instance ids in order of each group's (or part's) first face.
  std::unordered_map<uint64_t, int32_t> id;
  int32_t next = 0;
  std::fill(bld.begin(), bld.end(), -1);
  for (std::size_t f = 0; f < g.n; ++f) {
    if (piece[f] < 0) continue;
    if (group[f] < 0) { seg[f] = -1; continue; }
    const int32_t unit = part.empty() ? -1 : part[f];
    const uint64_t key = (uint64_t(uint32_t(group[f])) << 32) | uint32_t(unit);
    const auto [it, added] = id.try_emplace(key, next);
    if (added) {
      ++next;
      if (unit >= 0 && split_instances) ++*split_instances;
    }
    bld[f] = it->second;
  }
  return next;
}

/// Fills the per-face labels, segments and buildings, the face counts and the plane table of `S`.
void fill_outputs(const std::vector<uint8_t>& nonground, const std::vector<int32_t>& seg, const std::vector<int32_t>& bld,
                  const std::vector<Region>& regions, const SegmentParams& P, Segmentation& S) {
  const std::size_t n = nonground.size();
  for (std::size_t f = 0; f < n; ++f) {
    S.label[f] = nonground[f] ? (seg[f] >= 0 ? 1 : 2) : 0;
    S.segment[f] = nonground[f] ? seg[f] : -1;
    S.building[f] = nonground[f] && seg[f] >= 0 ? bld[f] : -1;
    if (S.label[f] == 0) ++S.ground_faces; else if (S.label[f] == 1) ++S.building_faces; else ++S.other_faces;
  }
  S.planes.resize(regions.size());
  for (std::size_t f = 0; f < n; ++f) if (S.segment[f] >= 0) S.planes[S.segment[f]].building = S.building[f];
  for (std::size_t r = 0; r < regions.size(); ++r) {
    Plane& p = S.planes[r];
    p.n = regions[r].n; p.d = regions[r].d; p.area = regions[r].a;
    p.zmin = regions[r].zmin; p.zmax = regions[r].zmax;
    p.type = std::fabs(p.n.z) < P.wall_max_nz ? PlaneType::wall : PlaneType::roof;
    (p.type == PlaneType::wall ? S.walls : S.roofs)++;
  }
}

/// Logs the stage timings at verbose level.
void log_timings(const Segmentation& S, std::size_t n) {
  if (verbosity() < Verbosity::verbose) return;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "segment: %zu faces, %s bare earth %.2f s, graph %.2f s, initial planes %.2f s, ground cut %.2f s, "
                "planes %.2f s (%zu curved clutter segments dropped), instances %.2f s, refine %.2f s, total %.2f s",
                n, S.bare_earth_estimated ? "estimated" : "given", S.seconds_bare_earth, S.seconds_graph,
                S.seconds_initial, S.seconds_maxflow, S.seconds_planes, S.clutter_segments, S.seconds_instances, S.seconds_refine,
                S.seconds_total);
  log_verbose(buf);
}

Segmentation segment_in_arena(const TriangleSoup& soup, const BareEarth* bare_earth, const SegmentParams& P,
                              const FaceAdjacency* given_adjacency, const std::vector<uint8_t>* vegetation) {
  const auto t_start = Clock::now();
  Segmentation S;
  const std::size_t n = soup.num_faces();
  S.label.assign(n, 2);
  S.segment.assign(n, -1);
  S.building.assign(n, -1);
  for (const auto& t : soup.triangles)
    for (uint32_t v : t)
      if (v >= soup.positions.size()) throw InputError("mesh", "face index out of range");
  if (n == 0) {
    S.warnings.push_back("segment: empty mesh");
    return S;
  }
  // 1. bare earth
  auto t0 = Clock::now();
  if (bare_earth && !bare_earth->empty()) {
    S.bare_earth = *bare_earth;
  } else {
    S.bare_earth = estimate_bare_earth(soup, P.bare_earth);
    S.bare_earth_estimated = true;
  }
  S.seconds_bare_earth = since(t0);
  t0 = Clock::now();
  FaceAdjacency built;
  if (!given_adjacency) built = face_adjacency(soup, nullptr, P.threads);
  DualGraph g = build_graph(soup, given_adjacency ? *given_adjacency : built, P.convex_eta, S.warnings);
  Big<float> h(n);
  pfor(n, [&](std::size_t f) { h[f] = float(g.cen[f].z - S.bare_earth.height(g.cen[f].x, g.cen[f].y)); });
  S.seconds_graph = since(t0);

  // 2. initial partition over all faces; wall planes
  t0 = Clock::now();
  std::vector<Region> regions;
  std::vector<int32_t> reg = grow_regions(g, std::vector<uint8_t>(n, 1), P, regions);
  S.initial_planes = regions.size();
  const std::vector<uint8_t> wall_region = wall_regions(regions, P, S.wall_seed_planes);
  S.seconds_initial = since(t0);

  // 3. ground cut
  t0 = Clock::now();
  std::vector<uint8_t> nonground = ground_cut(g, h, reg, wall_region, P, &S.maxflow);
  S.seconds_maxflow = since(t0);

  // 4. planes of the non-ground faces
  t0 = Clock::now();
  std::vector<int32_t> seg = grow_regions(g, nonground, P, regions);
  merge_coplanar(g, P, seg, regions);
  absorb_segments(g, P, nonground, seg, regions);
  if (P.clutter_max_radius > 0 && !regions.empty()) S.clutter_segments += drop_curved_clutter(g, P, seg, regions);
  S.seconds_planes = since(t0);

  // 5. instances: connected groups of segmented faces with a roof (or at the capture's edge)
  std::vector<int32_t> bld(n, -1);
  const std::vector<uint8_t> at_edge = P.building_min_roof_area > 0
                                           ? faces_near_outer_boundary(soup, P.capture_edge_margin)
                                           : std::vector<uint8_t>(n, 0);
  t0 = Clock::now();
  find_instances(g, P, S.bare_earth, regions, at_edge, nonground, vegetation, seg, bld, &S.tanks, &S.vegetation,
                 &S.sunken, nullptr);  // split instances are counted in the final pass below
  rebuild_regions(g, seg, regions);
  S.seconds_instances = since(t0);

  // refinement of plane boundaries inside buildings
  t0 = Clock::now();
  if (P.refine != RefineMethod::none && !regions.empty()) {
    refine_planes(g, P, bld, seg, regions);
    rebuild_regions(g, seg, regions);
  }
  S.seconds_refine = since(t0);
  t0 = Clock::now();
  S.buildings = std::size_t(find_instances(g, P, S.bare_earth, regions, at_edge, nonground, vegetation, seg, bld,
                                           &S.tanks, &S.vegetation, &S.sunken, &S.split_instances));
  rebuild_regions(g, seg, regions);
  S.seconds_instances += since(t0);

  fill_outputs(nonground, seg, bld, regions, P, S);
  S.seconds_total = since(t_start);
  log_timings(S, n);
  return S;
}

}  // namespace

Segmentation segment_mesh(const TriangleSoup& soup, const BareEarth* bare_earth, const SegmentParams& P,
                          const FaceAdjacency* adjacency, const std::vector<uint8_t>* vegetation) {
  check_params(P);
  if (adjacency && adjacency->size() != soup.num_faces())
    throw UsageError("segment: the adjacency has " + std::to_string(adjacency->size()) + " faces, the mesh " +
                     std::to_string(soup.num_faces()));
  if (vegetation && vegetation->size() != soup.num_faces())
    throw UsageError("segment: the vegetation mask has " + std::to_string(vegetation->size()) + " faces, the mesh " +
                     std::to_string(soup.num_faces()));
  // Every parallel step writes disjoint data or sums in fixed chunks: the result does not
  // depend on the thread count.
  tbb::task_arena arena(P.threads > 0 ? P.threads : tbb::task_arena::automatic);
  Segmentation S;
  arena.execute([&] { S = segment_in_arena(soup, bare_earth, P, adjacency, vegetation); });
  return S;
}

std::vector<FaceIntProperty> segmentation_properties(const Segmentation& s) {
  return {{"label", s.label}, {"segment", s.segment}, {"building", s.building}};
}

void write_segmented_ply(const std::string& path, const TriangleSoup& soup, const Segmentation& s) {
  if (s.label.size() != soup.num_faces())
    throw UsageError("write_segmented_ply: segmentation does not match the mesh (" + std::to_string(s.label.size()) +
                     " labels, " + std::to_string(soup.num_faces()) + " faces)");
  write_ply(path, soup, segmentation_properties(s));
}

nlohmann::json segmentation_counts(const Segmentation& s) {
  return {{"faces", s.label.size()},
          {"ground_faces", s.ground_faces},
          {"building_faces", s.building_faces},
          {"other_faces", s.other_faces},
          {"buildings", s.buildings},
          {"planes", s.planes.size()},
          {"walls", s.walls},
          {"roofs", s.roofs},
          {"initial_planes", s.initial_planes},
          {"wall_seed_planes", s.wall_seed_planes},
          {"clutter_segments", s.clutter_segments},
          {"tanks", s.tanks},
          {"vegetation", s.vegetation},
          {"below_surrounding_ground", s.sunken},
          {"split_instances", s.split_instances},
          {"maxflow", s.maxflow},
          {"bare_earth_estimated", s.bare_earth_estimated},
          {"seconds_bare_earth", s.seconds_bare_earth},
          {"seconds_graph", s.seconds_graph},
          {"seconds_initial_planes", s.seconds_initial},
          {"seconds_maxflow", s.seconds_maxflow},
          {"seconds_planes", s.seconds_planes},
          {"seconds_refine", s.seconds_refine},
          {"seconds_instances", s.seconds_instances}};
}

}  // namespace owt
