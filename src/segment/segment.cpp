/// The segmentation pipeline (docs/segment.md): face dual graph with Katz–Tal capacities,
/// deterministic plane region growing, ground min-cut, plane refinement (alpha-expansion or
/// sequential binary cuts), merging/absorbing segments, building instances, segmented.ply.
#include "segment/segment_internal.hpp"

#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/segment.hpp>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <numeric>
#include <queue>

namespace owt {

namespace {
using namespace segment_detail;
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }
constexpr double kInf = 1e30;

/// Face dual graph: per face up to three neighbours across edges shared by exactly two faces.
struct DualGraph {
  std::size_t n = 0;
  std::vector<Vec3> nrm, cen;
  std::vector<double> area;
  std::vector<float> zlo, zhi;
  std::vector<std::array<int32_t, 3>> nb;
  std::vector<std::array<float, 3>> len;  ///< shared edge length
  std::vector<std::array<float, 3>> kt;   ///< Katz–Tal factor 1 / (1 + angdist / mean angdist)
  double mean_edge = 0;
};

DualGraph build_graph(const TriangleSoup& soup, double convex_eta, std::vector<std::string>& warnings) {
  DualGraph g;
  const std::size_t n = soup.num_faces();
  g.n = n;
  g.nrm.resize(n); g.cen.resize(n); g.area.resize(n); g.zlo.resize(n); g.zhi.resize(n);
  g.nb.assign(n, {-1, -1, -1});
  g.len.assign(n, {0, 0, 0});
  g.kt.assign(n, {0, 0, 0});
  double up = 0;
  for (std::size_t f = 0; f < n; ++f) {
    Vec3 a = soup.corner(f, 0), b = soup.corner(f, 1), c = soup.corner(f, 2);
    Vec3 av = triangle_area_vector(a, b, c);
    g.area[f] = 0.5 * norm(av);
    g.nrm[f] = normalized(av);
    g.cen[f] = (a + b + c) / 3.0;
    g.zlo[f] = float(std::min({a.z, b.z, c.z}));
    g.zhi[f] = float(std::max({a.z, b.z, c.z}));
    up += av.z;
  }
  if (up < 0) {
    warnings.push_back("segment: the surface is oriented downwards; normals flipped");
    for (auto& v : g.nrm) v = -v;
  }
  std::vector<std::pair<uint64_t, uint32_t>> he;
  he.reserve(3 * n);
  for (std::size_t f = 0; f < n; ++f)
    for (int k = 0; k < 3; ++k) {
      uint64_t u = soup.triangles[f][k], v = soup.triangles[f][(k + 1) % 3];
      if (u == v) continue;
      if (u > v) std::swap(u, v);
      he.emplace_back((u << 32) | v, uint32_t(f * 3 + k));
    }
  std::sort(he.begin(), he.end());
  double ad_sum = 0, len_sum = 0;
  std::size_t edges = 0;
  std::vector<std::array<float, 3>> ad(n, {0, 0, 0});
  for (std::size_t i = 0; i < he.size();) {
    std::size_t j = i;
    while (j < he.size() && he[j].first == he[i].first) ++j;
    if (j - i == 2) {
      uint32_t f = he[i].second / 3, k = he[i].second % 3, h = he[i + 1].second / 3, m = he[i + 1].second % 3;
      if (f != h) {
        Vec3 p = soup.positions[he[i].first >> 32], q = soup.positions[he[i].first & 0xffffffffu];
        float l = float(norm(p - q));
        double c = std::clamp(dot(g.nrm[f], g.nrm[h]), -1.0, 1.0);
        bool concave = dot(g.nrm[f], g.cen[h] - g.cen[f]) > 1e-9 || dot(g.nrm[h], g.cen[f] - g.cen[h]) > 1e-9;
        float d = float((concave ? 1.0 : convex_eta) * (1 - c));
        g.nb[f][k] = int32_t(h); g.nb[h][m] = int32_t(f);
        g.len[f][k] = g.len[h][m] = l;
        ad[f][k] = ad[h][m] = d;
        ad_sum += d; len_sum += l; ++edges;
      }
    }
    i = j;
  }
  double mean_ad = edges ? std::max(ad_sum / edges, 1e-6) : 1.0;
  g.mean_edge = edges ? len_sum / edges : 1.0;
  for (std::size_t f = 0; f < n; ++f)
    for (int k = 0; k < 3; ++k) g.kt[f][k] = float(1.0 / (1.0 + ad[f][k] / mean_ad));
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
  double mean_area = 0;
  std::size_t cnt = 0;
  for (std::size_t f = 0; f < n; ++f) if (eligible[f]) { mean_area += g.area[f]; ++cnt; }
  if (!cnt) return reg;
  mean_area /= double(cnt);
  std::vector<std::pair<float, uint32_t>> seeds;
  seeds.reserve(cnt);
  for (std::size_t f = 0; f < n; ++f) {
    if (!eligible[f] || g.area[f] <= 0) continue;
    double s = 0; int c = 0;
    for (int k = 0; k < 3; ++k) if (g.nb[f][k] >= 0) { s += 1 - dot(g.nrm[f], g.nrm[g.nb[f][k]]); ++c; }
    if (c < 2) continue;
    seeds.emplace_back(float(s / c), uint32_t(f));
  }
  std::sort(seeds.begin(), seeds.end());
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

struct UnionFind {
  std::vector<int32_t> p;
  explicit UnionFind(std::size_t n) : p(n) { std::iota(p.begin(), p.end(), 0); }
  int32_t find(int32_t x) { while (p[x] != x) x = p[x] = p[p[x]]; return x; }
  void unite(int32_t a, int32_t b) { a = find(a); b = find(b); if (a != b) p[std::max(a, b)] = std::min(a, b); }
};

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
  std::vector<std::array<int32_t, K>> cand(n);
  for (std::size_t f = 0; f < n; ++f) { cand[f].fill(-1); if (seg[f] >= 0 && bld[f] >= 0) cand[f][0] = seg[f]; }
  auto insert = [](std::array<int32_t, K>& c, int32_t s) {
    for (int k = 0; k < K; ++k) { if (c[k] == s) return; if (c[k] < 0) { c[k] = s; return; } }
  };
  for (int it = 0; it < std::max(1, P.refine_band); ++it) {
    auto prev = cand;
    for (std::size_t f = 0; f < n; ++f) {
      if (bld[f] < 0 || seg[f] < 0) continue;
      for (int k = 0; k < 3; ++k) {
        int32_t h = g.nb[f][k];
        if (h < 0 || bld[h] != bld[f]) continue;
        for (int32_t s : prev[h]) if (s >= 0) insert(cand[f], s);
      }
    }
  }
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

void check_params(const SegmentParams& p) {
  auto pos = [](double v) { return v > 0 && std::isfinite(v); };
  if (!pos(p.plane_distance) || !pos(p.plane_angle_deg) || p.plane_angle_deg >= 90 || !pos(p.ground_height_sigma) ||
      !(p.min_plane_area >= 0) || !(p.wall_max_nz > 0 && p.wall_max_nz < 1) || !(p.wall_min_height >= 0) ||
      !(p.ground_smoothness >= 0) || !(p.refine_smoothness >= 0) || !(p.convex_eta > 0 && p.convex_eta <= 1) ||
      !(p.absorb_area >= 0) || !(p.absorb_distance >= 0) || !(p.merge_angle_deg >= 0) || !(p.merge_distance >= 0) ||
      p.refine_band < 0 || !(p.building_min_area >= 0) || !(p.ground_seed_height > 0))
    throw UsageError("segment: invalid parameters (distances, areas and angles must be positive; angles < 90°)");
}

}  // namespace

RefineMethod parse_refine_method(const std::string& t) {
  if (t == "alpha" || t == "alpha_expansion" || t == "alpha-expansion") return RefineMethod::alpha_expansion;
  if (t == "binary") return RefineMethod::binary;
  if (t == "none") return RefineMethod::none;
  throw UsageError("unknown refinement '" + t + "' (alpha, binary, none)");
}

Segmentation segment_mesh(const TriangleSoup& soup, const BareEarth* bare_earth, const SegmentParams& P) {
  check_params(P);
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
  DualGraph g = build_graph(soup, P.convex_eta, S.warnings);
  std::vector<float> h(n);
  for (std::size_t f = 0; f < n; ++f) h[f] = float(g.cen[f].z - S.bare_earth.height(g.cen[f].x, g.cen[f].y));
  S.seconds_graph = since(t0);

  // 2. initial partition over all faces; wall planes
  t0 = Clock::now();
  std::vector<Region> regions;
  std::vector<int32_t> reg = grow_regions(g, std::vector<uint8_t>(n, 1), P, regions);
  S.initial_planes = regions.size();
  std::vector<uint8_t> wall_region(regions.size(), 0);
  for (std::size_t r = 0; r < regions.size(); ++r)
    if (std::fabs(regions[r].n.z) < P.wall_max_nz && regions[r].zmax - regions[r].zmin >= P.wall_min_height) {
      wall_region[r] = 1;
      ++S.wall_seed_planes;
    }
  S.seconds_initial = since(t0);

  // 3. ground cut
  t0 = Clock::now();
  std::vector<double> c0(n), c1(n);
  std::vector<CutEdge> edges;
  edges.reserve(3 * n / 2);
  const double wscale = P.ground_smoothness * g.mean_edge;
  for (std::size_t f = 0; f < n; ++f) {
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
    for (int k = 0; k < 3; ++k) {
      int32_t o = g.nb[f][k];
      if (o > int32_t(f)) edges.push_back({int32_t(f), o, wscale * g.len[f][k] * g.kt[f][k]});
    }
  }
  std::vector<uint8_t> nonground = binary_min_cut(c0, c1, edges, &S.maxflow);
  edges.clear(); edges.shrink_to_fit();
  S.seconds_maxflow = since(t0);

  // 4. planes of the non-ground faces
  t0 = Clock::now();
  std::vector<int32_t> seg = grow_regions(g, nonground, P, regions);
  // merge adjacent near-coplanar segments
  {
    UnionFind uf(regions.size());
    const double cos_m = std::cos(P.merge_angle_deg * M_PI / 180.0);
    std::vector<std::pair<int32_t, int32_t>> adj;
    for (std::size_t f = 0; f < n; ++f)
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
  // absorb: dissolve tiny segments, then grow segments into unplanar non-ground faces near their plane
  for (auto& s : seg) if (s >= 0 && (regions[s].a < P.absorb_area || regions[s].width() < P.absorb_width)) s = -1;
  rebuild_regions(g, seg, regions);
  {
    std::vector<uint32_t> frontier;
    for (std::size_t f = 0; f < n; ++f) if (seg[f] >= 0) frontier.push_back(uint32_t(f));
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
    // small unplanar patches enclosed by segments join the neighbour with the longest shared edge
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
    rebuild_regions(g, seg, regions);
  }
  S.seconds_planes = since(t0);

  // 5. instances: connected groups of segmented faces
  std::vector<int32_t> bld(n, -1);
  auto find_instances = [&]() {
    std::fill(bld.begin(), bld.end(), -1);
    int32_t next = 0;
    std::vector<uint32_t> comp;
    for (std::size_t f0 = 0; f0 < n; ++f0) {
      if (seg[f0] < 0 || bld[f0] != -1) continue;
      comp.assign(1, uint32_t(f0));
      bld[f0] = -2;
      double area = 0, top = -INFINITY;
      bool has_wall = false;
      for (std::size_t qi = 0; qi < comp.size(); ++qi) {
        uint32_t f = comp[qi];
        area += g.area[f];
        const Region& r = regions[seg[f]];
        if (std::fabs(r.n.z) < P.wall_max_nz && r.zmax - r.zmin >= P.building_wall_height) has_wall = true;
        top = std::max(top, double(g.zhi[f]) - S.bare_earth.height(g.cen[f].x, g.cen[f].y));
        for (int k = 0; k < 3; ++k) {
          int32_t o = g.nb[f][k];
          if (o >= 0 && seg[o] >= 0 && bld[o] == -1) { bld[o] = -2; comp.push_back(uint32_t(o)); }
        }
      }
      bool ok = area >= P.building_min_area && top >= P.building_min_height && has_wall;
      for (uint32_t f : comp) { bld[f] = ok ? next : -1; if (!ok) seg[f] = -1; }
      if (ok) ++next;
    }
    return next;
  };
  find_instances();
  rebuild_regions(g, seg, regions);

  // refinement of plane boundaries inside buildings
  t0 = Clock::now();
  if (P.refine != RefineMethod::none && !regions.empty()) {
    refine_planes(g, P, bld, seg, regions);
    rebuild_regions(g, seg, regions);
  }
  S.seconds_refine = since(t0);
  S.buildings = std::size_t(find_instances());
  rebuild_regions(g, seg, regions);

  // outputs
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
  S.seconds_total = since(t_start);
  return S;
}

Segmentation segment_mesh(const SurfaceMesh& mesh, const BareEarth* bare_earth, const SegmentParams& params) {
  return segment_mesh(soup_from_mesh(mesh), bare_earth, params);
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
          {"maxflow", s.maxflow},
          {"bare_earth_estimated", s.bare_earth_estimated},
          {"seconds_bare_earth", s.seconds_bare_earth},
          {"seconds_graph", s.seconds_graph},
          {"seconds_initial_planes", s.seconds_initial},
          {"seconds_maxflow", s.seconds_maxflow},
          {"seconds_planes", s.seconds_planes},
          {"seconds_refine", s.seconds_refine}};
}

}  // namespace owt
