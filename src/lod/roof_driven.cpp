/// Roof-driven LoD2.2 models (see roof_driven.hpp and docs/lod.md).
#include "core/hash.hpp"
#include "lod/roof_driven.hpp"
#include "lod/roof_partition.hpp"

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <cmath>
#include <map>
#include <numeric>
#include <set>
#include <sstream>

namespace owt::lod_detail {

void rasterize_faces(const TriangleSoup& soup, const std::vector<uint32_t>& faces, const Grid& g, std::vector<float>& top) {
  const double step = 0.5 * g.cell;
  for (uint32_t f : faces) {
    const Vec3 a = soup.corner(f, 0), b = soup.corner(f, 1), c = soup.corner(f, 2);
    const double lmax = std::max({norm(b - a), norm(c - b), norm(a - c)});
    const int n = std::max(1, int(std::ceil(lmax / step)));
    for (int i = 0; i <= n; ++i)
      for (int j = 0; i + j <= n; ++j) {
        const double u = double(i) / n, v = double(j) / n;
        const Vec3 p = a + u * (b - a) + v * (c - a);
        const int pi = int(std::floor((p.x - g.x0) / g.cell)), pj = int(std::floor((p.y - g.y0) / g.cell));
        if (pi < 0 || pj < 0 || pi >= g.nx || pj >= g.ny) continue;
        float& t = top[std::size_t(pj) * g.nx + pi];
        if (std::isnan(t) || p.z > t) t = float(p.z);
      }
  }
}

BuildingRaster building_raster(const TriangleSoup& soup, const std::vector<uint32_t>& faces,
                               const std::vector<uint32_t>& others, double cell) {
  BuildingRaster r;
  for (uint32_t f : faces)
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = soup.corner(f, k);
      r.xmin = std::min(r.xmin, p.x); r.xmax = std::max(r.xmax, p.x);
      r.ymin = std::min(r.ymin, p.y); r.ymax = std::max(r.ymax, p.y);
      r.zmin = std::min(r.zmin, p.z); r.zmax = std::max(r.zmax, p.z);
    }
  if (!(r.xmax >= r.xmin)) return r;
  Grid& g = r.grid;
  g.cell = cell;
  g.x0 = r.xmin - cell;
  g.y0 = r.ymin - cell;
  g.nx = int(std::ceil((r.xmax - r.xmin) / cell)) + 2;
  g.ny = int(std::ceil((r.ymax - r.ymin) / cell)) + 2;
  r.top.assign(g.size(), NAN);
  rasterize_faces(soup, faces, g, r.top);
  std::vector<float> other(g.size(), NAN);
  rasterize_faces(soup, others, g, other);
  r.own.assign(g.size(), 0);
  for (std::size_t i = 0; i < g.size(); ++i)
    r.own[i] = !std::isnan(r.top[i]) && (std::isnan(other[i]) || r.top[i] >= other[i]);
  return r;
}

Ring2 building_footprint(const BuildingRaster& r, const std::vector<double>& wall_angles,
                         const std::vector<double>& wall_weights, const LodParams& p, double* theta) {
  const int closing = std::max(1, int(std::lround(p.footprint_closing / r.grid.cell)));
  Ring2 raw = trace_outline(r.grid, r.own, closing, p.outline_tolerance);
  if (raw.size() < 3) return {};
  std::vector<double> ang = wall_angles, w = wall_weights;
  for (std::size_t i = 0; i < raw.size(); ++i) {
    const P2 e = raw[(i + 1) % raw.size()] - raw[i];
    ang.push_back(std::atan2(e.y, e.x));
    w.push_back(norm2(e));
  }
  *theta = dominant_direction(ang, w);
  RegularizeParams rp;
  rp.snap_angle_deg = p.snap_angle_deg;
  rp.parallel_angle_deg = p.parallel_angle_deg;
  rp.min_edge_length = p.min_edge_length;
  rp.inset = 0.5 * r.grid.cell;
  return regularize_outline(raw, *theta, rp);
}

namespace {

/// z = a x + b y + c of a non-vertical plane.
struct HPlane {
  double a = 0, b = 0, c = 0;
  double z(P2 p) const { return a * p.x + b * p.y + c; }
  Vec3 normal() const { return normalized(Vec3{-a, -b, 1}); }
};

HPlane from_plane(const Vec3& n, double d) { return {-n.x / n.z, -n.y / n.z, -d / n.z}; }

struct Candidate {
  HPlane h;
  double area = 0;
  std::vector<uint32_t> faces;
  std::vector<uint8_t> occ;  // support pixels
};

using hash_detail::edge_key;

/// Merges ring r2 into r1 when they share exactly one contiguous chain of edges and touch
/// nowhere else (the union of two disks glued along one arc is a disk). Returns false otherwise.
bool merge_rings(std::vector<int>& r1, const std::vector<int>& r2) {
  const std::size_t n1 = r1.size(), n2 = r2.size();
  std::set<uint64_t> e2;
  for (std::size_t i = 0; i < n2; ++i) e2.insert(edge_key(r2[i], r2[(i + 1) % n2]));
  std::vector<char> mark(n1, 0);
  std::size_t marked = 0;
  for (std::size_t i = 0; i < n1; ++i)
    if (e2.count(edge_key(r1[(i + 1) % n1], r1[i]))) { mark[i] = 1; ++marked; }
  if (marked == 0 || marked == n1) return false;
  std::size_t runs = 0, s = 0;
  for (std::size_t i = 0; i < n1; ++i)
    if (mark[i] && !mark[(i + n1 - 1) % n1]) { ++runs; s = i; }
  if (runs != 1) return false;
  const std::size_t e = (s + marked - 1) % n1;  // last marked edge
  std::set<int> run_vertices;
  for (std::size_t k = 0; k <= marked; ++k) run_vertices.insert(r1[(s + k) % n1]);
  std::set<int> v1(r1.begin(), r1.end());
  for (int v : r2)
    if (v1.count(v) && !run_vertices.count(v)) return false;  // a pinch elsewhere
  std::vector<int> out;
  // r1 from the run's end vertex around to its start vertex.
  for (std::size_t k = (e + 1) % n1;; k = (k + 1) % n1) {
    out.push_back(r1[k]);
    if (k == s) break;
  }
  const int start = r1[s], stop = r1[(e + 1) % n1];
  std::size_t p = 0;
  while (r2[p] != start) ++p;
  for (std::size_t k = (p + 1) % n2; r2[k] != stop; k = (k + 1) % n2) out.push_back(r2[k]);
  r1.swap(out);
  return true;
}

/// The roof planes of building `faces` (roof segments at least roof_min_plane_area, largest
/// first); near-parallel planes at (nearly) the same height are one plane, refitted.
std::vector<Candidate> roof_planes(const TriangleSoup& soup, const std::vector<uint32_t>& faces,
                                   const std::vector<int32_t>& fseg, const std::vector<Plane>& planes,
                                   const LodParams& prm) {
  std::map<int, Candidate> by_seg;
  const double min_nz = std::cos(prm.roof_max_slope_deg * M_PI / 180);
  for (uint32_t f : faces) {
    const int s = fseg[f];
    if (s < 0 || std::size_t(s) >= planes.size() || planes[s].type != PlaneType::roof) continue;
    const Vec3 n = normalized(planes[s].n);
    if (!(std::abs(n.z) > min_nz)) continue;  // steeper than any roof: a wall or a slope
    Candidate& c = by_seg[s];
    c.faces.push_back(f);
    c.area += triangle_area(soup.corner(f, 0), soup.corner(f, 1), soup.corner(f, 2));
  }
  std::vector<Candidate> cand;
  for (auto& [s, c] : by_seg) {
    if (c.area < prm.roof_min_plane_area) continue;
    const Vec3 n = normalized(planes[s].n);
    c.h = from_plane(n, planes[s].d);
    cand.push_back(std::move(c));
  }
  std::sort(cand.begin(), cand.end(), [](const Candidate& a, const Candidate& b) { return a.area > b.area; });
  // Near-parallel planes at (nearly) the same height are one plane, refitted (area-weighted
  // normal and centroid of their faces): they are never intersected with each other.
  const double cmax = std::cos(prm.roof_merge_angle_deg * M_PI / 180);
  std::vector<int> grp(cand.size());
  std::iota(grp.begin(), grp.end(), 0);
  const auto centroid = [&](const Candidate& c) {
    Vec3 s{0, 0, 0};
    double a = 0;
    for (uint32_t f : c.faces) {
      const Vec3 p0 = soup.corner(f, 0), p1 = soup.corner(f, 1), p2 = soup.corner(f, 2);
      const double ar = triangle_area(p0, p1, p2);
      s += ar * (p0 + p1 + p2) / 3.0;
      a += ar;
    }
    return a > 0 ? s / a : s;
  };
  for (std::size_t j = 1; j < cand.size(); ++j)
    for (std::size_t i = 0; i < j; ++i) {
      if (grp[i] != int(i)) continue;
      if (dot(cand[i].h.normal(), cand[j].h.normal()) < cmax) continue;
      const Vec3 cj = centroid(cand[j]);
      if (std::abs(cand[i].h.z({cj.x, cj.y}) - cj.z) < prm.roof_merge_distance) { grp[j] = int(i); break; }
    }
  std::vector<Candidate> merged;
  for (std::size_t i = 0; i < cand.size(); ++i) {
    if (grp[i] != int(i)) continue;
    Candidate c = std::move(cand[i]);
    bool grew = false;
    for (std::size_t j = i + 1; j < cand.size(); ++j)
      if (grp[j] == int(i)) {
        c.faces.insert(c.faces.end(), cand[j].faces.begin(), cand[j].faces.end());
        c.area += cand[j].area;
        grew = true;
      }
    if (grew) {
      Vec3 ns{0, 0, 0}, cs{0, 0, 0};
      double a = 0;
      for (uint32_t f : c.faces) {
        const Vec3 p0 = soup.corner(f, 0), p1 = soup.corner(f, 1), p2 = soup.corner(f, 2);
        Vec3 av = triangle_area_vector(p0, p1, p2);
        if (av.z < 0) av = -av;
        ns += av;
        const double ar = 0.5 * norm(av);
        cs += ar * (p0 + p1 + p2) / 3.0;
        a += ar;
      }
      const Vec3 n = normalized(ns);
      if (a > 0 && n.z > 0.2) c.h = from_plane(n, -dot(n, cs / a));
    }
    merged.push_back(std::move(c));
  }
  cand.swap(merged);
  return cand;
}

/// The pixels of `footprint` and the support (pixels under its faces) of every plane, at most
/// max_roof_planes of them; one flat roof at the median top height when there is no plane.
/// Returns an error text when no surface lies over the footprint.
std::string roof_supports(const TriangleSoup& soup, const BuildingRaster& R, const Ring2& footprint,
                          const LodParams& prm, std::vector<Candidate>& cand) {
  const Grid& g = R.grid;
  // Pixels of the footprint and their heights.
  std::vector<uint8_t> infp(g.size(), 0);
  std::vector<double> heights;
  for (int j = 0; j < g.ny; ++j)
    for (int i = 0; i < g.nx; ++i)
      if (point_in_ring(footprint, g.centre(i, j))) {
        infp[std::size_t(j) * g.nx + i] = 1;
        const float t = R.top[std::size_t(j) * g.nx + i];
        if (!std::isnan(t)) heights.push_back(t);
      }
  if (heights.empty()) return "no surface over the footprint";
  if (cand.empty()) {
    // No roof plane: one flat roof at the median top height.
    std::nth_element(heights.begin(), heights.begin() + heights.size() / 2, heights.end());
    Candidate c;
    c.h = {0, 0, heights[heights.size() / 2]};
    c.area = 1;
    cand.push_back(std::move(c));
  }
  if (cand.size() > std::size_t(prm.max_roof_planes)) cand.resize(std::size_t(prm.max_roof_planes));
  for (Candidate& c : cand) {
    std::vector<float> t(g.size(), NAN);
    rasterize_faces(soup, c.faces, g, t);
    c.occ.assign(g.size(), 0);
    for (std::size_t i = 0; i < g.size(); ++i) c.occ[i] = !std::isnan(t[i]) && infp[i];
  }
  return {};
}

/// Length of the part of the line through p along unit d that lies inside ring r.
double chord_length(const Ring2& r, P2 p, P2 d) {
  std::vector<double> ts;
  for (std::size_t i = 0; i < r.size(); ++i) {
    const P2 a = r[i], b = r[(i + 1) % r.size()];
    const double sa = cross2(d, a - p), sb = cross2(d, b - p);
    if ((sa > 0) == (sb > 0) || sa == sb) continue;  // half-open: a vertex on the line counts once
    const P2 x = a + (sa / (sa - sb)) * (b - a);
    ts.push_back(dot2(x - p, d));
  }
  std::sort(ts.begin(), ts.end());
  double len = 0;
  for (std::size_t k = 0; k + 1 < ts.size(); k += 2) len += ts[k + 1] - ts[k];
  return len;
}

/// The partition lines of the footprint (at most max_lines): wall traces, intersections of
/// roof planes whose supports come near them, and the regularised outlines of the supports;
/// lines close to an earlier one or to a footprint edge are dropped.
std::vector<Line2> partition_lines(const TriangleSoup& soup, const std::vector<uint32_t>& faces,
                                   const std::vector<int32_t>& fseg, const std::vector<Plane>& planes,
                                   const std::vector<Candidate>& cand, const Grid& g, const Ring2& footprint,
                                   double theta, const LodParams& prm) {
  std::vector<Line2> lines;
  std::vector<P2> line_mid;  // a point of the line inside the footprint (for deduplication)
  P2 fc{0, 0};
  for (const P2& q : footprint) fc = fc + q;
  fc = (1.0 / double(footprint.size())) * fc;
  const double cos_dup = std::cos(prm.line_merge_angle_deg * M_PI / 180);
  const auto add_line = [&](P2 p, P2 d) {
    const double l = norm2(d);
    if (!(l > 0)) return;
    d = (1.0 / l) * d;
    Line2 L{-d.y, d.x, 0};
    L.c = -(L.a * p.x + L.b * p.y);
    for (std::size_t i = 0; i < lines.size(); ++i) {
      const Line2& o = lines[i];
      if (std::abs(o.a * L.a + o.b * L.b) < cos_dup) continue;
      if (std::abs(o.a * p.x + o.b * p.y + o.c) < prm.line_merge_distance) return;
    }
    // A footprint edge along the line makes it redundant only when it spans at least half of
    // the line's chord through the footprint: a short jog of the outline at a ridge's height
    // must not drop the ridge.
    double chord = -1;
    for (std::size_t i = 0; i < footprint.size(); ++i) {
      const P2 a = footprint[i], b = footprint[(i + 1) % footprint.size()];
      const P2 e = b - a;
      const double el = norm2(e);
      if (!(el > 0)) continue;
      if (std::abs(cross2(e, d)) / el > std::sin(prm.line_merge_angle_deg * M_PI / 180)) continue;
      if (std::abs(cross2(e, p - a)) / el >= prm.line_merge_distance) continue;
      if (chord < 0) chord = chord_length(footprint, p, d);
      if (el >= 0.5 * chord) return;
    }
    lines.push_back(L);
    line_mid.push_back(p);
  };
  const auto snap_dir = [&](P2 d) {
    const double ang = std::atan2(d.y, d.x);
    const double dev = std::remainder(ang - theta, M_PI / 2);
    if (std::abs(dev) > prm.snap_angle_deg * M_PI / 180) return d;
    return P2{std::cos(ang - dev), std::sin(ang - dev)};
  };
  // Roof-part boundaries: the regularised outline of each plane's support.
  RegularizeParams rp;
  rp.snap_angle_deg = prm.snap_angle_deg;
  rp.parallel_angle_deg = prm.parallel_angle_deg;
  rp.min_edge_length = prm.min_edge_length;
  rp.inset = 0.5 * g.cell;
  const int closing = std::max(1, int(std::lround(prm.footprint_closing / g.cell)));
  // Wall traces (vertical planes of the building).
  {
    std::map<int, double> wall_area;
    for (uint32_t f : faces) {
      const int s = fseg[f];
      if (s < 0 || std::size_t(s) >= planes.size() || planes[s].type != PlaneType::wall) continue;
      wall_area[s] += triangle_area(soup.corner(f, 0), soup.corner(f, 1), soup.corner(f, 2));
    }
    std::vector<std::pair<double, int>> walls;
    for (auto [s, a] : wall_area)
      if (a >= prm.roof_min_plane_area) walls.push_back({a, s});
    std::sort(walls.rbegin(), walls.rend());
    for (auto [a, s] : walls) {
      const Vec3 n = planes[s].n;
      const double h = std::hypot(n.x, n.y);
      if (!(h > 0.9)) continue;
      P2 d = snap_dir({-n.y / h, n.x / h});
      // Through the foot point of the plane nearest to the footprint centre.
      const double off = (n.x * fc.x + n.y * fc.y + planes[s].d) / (h * h);
      const P2 p{fc.x - off * n.x, fc.y - off * n.y};
      add_line(p, d);
    }
  }
  // Intersections of non-parallel roof planes whose supports both come near the line.
  const double sin_min = std::sin(prm.intersection_min_angle_deg * M_PI / 180);
  const auto support_near = [&](const Candidate& c, const Line2& L, double dist) {
    for (int j = 0; j < g.ny; ++j)
      for (int i = 0; i < g.nx; ++i)
        if (c.occ[std::size_t(j) * g.nx + i]) {
          const P2 q = g.centre(i, j);
          if (std::abs(L.a * q.x + L.b * q.y + L.c) < dist) return true;
        }
    return false;
  };
  for (std::size_t i = 0; i < cand.size(); ++i)
    for (std::size_t j = i + 1; j < cand.size(); ++j) {
      if (norm(cross(cand[i].h.normal(), cand[j].h.normal())) < sin_min) continue;
      const double a = cand[i].h.a - cand[j].h.a, b = cand[i].h.b - cand[j].h.b, c = cand[i].h.c - cand[j].h.c;
      const double l = std::hypot(a, b);
      if (!(l > 1e-9)) continue;
      const Line2 L{a / l, b / l, c / l};
      const double near = 2 * g.cell + prm.min_edge_length;
      if (!support_near(cand[i], L, near) || !support_near(cand[j], L, near)) continue;
      // The line's point nearest the footprint centre; its height must be in the building's range.
      const double off = L.a * fc.x + L.b * fc.y + L.c;
      const P2 p{fc.x - off * L.a, fc.y - off * L.b};
      add_line(p, P2{-L.b, L.a});
    }
  for (const Candidate& c : cand) {
    Ring2 raw = trace_outline(g, c.occ, closing, prm.outline_tolerance);
    if (raw.size() < 3) continue;
    Ring2 r = regularize_outline(raw, theta, rp);
    for (std::size_t i = 0; i < r.size(); ++i) {
      const P2 a = r[i], b = r[(i + 1) % r.size()];
      if (norm2(b - a) < prm.min_edge_length) continue;
      // Edges on the footprint boundary are already there (add_line drops them).
      add_line(0.5 * (a + b), b - a);
    }
  }
  if (lines.size() > std::size_t(prm.max_lines)) lines.resize(std::size_t(prm.max_lines));
  return lines;
}

/// One plane per cell of `part` (graph cut): data term the truncated height difference to the
/// surface over the cell, a plane leaving the building's height range at a corner of the cell
/// excluded. `carea` receives the cell areas.
std::vector<int> label_cells_with_planes(const Partition& part, const std::vector<Candidate>& cand,
                                        const BuildingRaster& R, double ground_z, const LodParams& prm,
                                        std::vector<double>& carea) {
  const Grid& g = R.grid;
  const double px_area = g.cell * g.cell;
  const std::size_t nc = part.cells.size(), nl = cand.size();
  const double zlo = ground_z + prm.min_roof_height, zhi = R.zmax + prm.bbox_tolerance;
  std::vector<std::vector<double>> cost(nl, std::vector<double>(nc, 0.0));
  carea.assign(nc, 0.0);
  for (std::size_t c = 0; c < nc; ++c) {
    Ring2 r;
    for (int v : part.cells[c]) r.push_back(part.vertices[v]);
    carea[c] = ring_area(r);
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (const P2& q : r) { x0 = std::min(x0, q.x); y0 = std::min(y0, q.y); x1 = std::max(x1, q.x); y1 = std::max(y1, q.y); }
    const int i0 = std::max(0, int(std::floor((x0 - g.x0) / g.cell))), i1 = std::min(g.nx - 1, int(std::floor((x1 - g.x0) / g.cell)));
    const int j0 = std::max(0, int(std::floor((y0 - g.y0) / g.cell))), j1 = std::min(g.ny - 1, int(std::floor((y1 - g.y0) / g.cell)));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const float t = R.top[std::size_t(j) * g.nx + i];
        if (std::isnan(t)) continue;
        const P2 q = g.centre(i, j);
        if (!point_in_ring(r, q)) continue;
        for (std::size_t l = 0; l < nl; ++l)
          cost[l][c] += std::min(std::abs(cand[l].h.z(q) - double(t)), prm.label_truncation) * px_area;
      }
    // A plane that leaves the building's height range at a corner of the cell is not a label.
    for (std::size_t l = 0; l < nl; ++l)
      for (const P2& q : r) {
        const double z = cand[l].h.z(q);
        if (!(z >= zlo && z <= zhi)) { cost[l][c] += 1e6 * std::max(carea[c], px_area); break; }
      }
  }
  return label_cells(part, cost, prm.label_smoothness);
}

/// The size rule: roof parts (connected cells of one plane) below roof_part_min_area join the
/// neighbouring part with the longest shared boundary.
void absorb_small_roof_parts(const Partition& part, const std::vector<double>& carea, const LodParams& prm,
                             std::vector<int>& label) {
  const std::size_t nc = part.cells.size();
  for (int iter = 0; iter < 50; ++iter) {
    std::vector<int> comp(nc, -1);
    std::vector<double> comp_area;
    std::vector<std::vector<std::size_t>> adj(nc);
    for (const auto& e : part.edges)
      if (e.left >= 0 && e.right >= 0) { adj[e.left].push_back(std::size_t(e.right)); adj[e.right].push_back(std::size_t(e.left)); }
    for (std::size_t c = 0; c < nc; ++c) {
      if (comp[c] >= 0) continue;
      const int id = int(comp_area.size());
      comp_area.push_back(0);
      std::vector<std::size_t> st{c};
      comp[c] = id;
      while (!st.empty()) {
        const std::size_t q = st.back();
        st.pop_back();
        comp_area[id] += carea[q];
        for (std::size_t r : adj[q])
          if (comp[r] < 0 && label[r] == label[q]) { comp[r] = id; st.push_back(r); }
      }
    }
    // The smallest part below the limit.
    int small = -1;
    for (std::size_t k = 0; k < comp_area.size(); ++k)
      if (comp_area[k] < prm.roof_part_min_area && (small < 0 || comp_area[k] < comp_area[small])) small = int(k);
    if (small < 0 || comp_area.size() < 2) break;
    std::map<int, double> shared;
    for (const auto& e : part.edges) {
      if (e.left < 0 || e.right < 0) continue;
      const double len = norm2(part.vertices[e.v] - part.vertices[e.u]);
      if (comp[e.left] == small && comp[e.right] != small) shared[label[e.right]] += len;
      if (comp[e.right] == small && comp[e.left] != small) shared[label[e.left]] += len;
    }
    if (shared.empty()) break;
    int to = -1;
    double best = -1;
    for (auto [l, len] : shared)
      if (len > best) { best = len; to = l; }
    for (std::size_t c = 0; c < nc; ++c)
      if (comp[c] == small) label[c] = to;
  }
}

/// Cells of one label merged into simple polygons (longest shared edges first).
struct RoofRings {
  std::vector<std::vector<int>> rings;  // per cell: its ring of partition vertices (a group's in its first cell)
  std::vector<int> label;               // per ring: its plane
  std::vector<int> alive;               // the rings still there after merging
};

RoofRings merge_cells_of_one_label(const Partition& part, const std::vector<int>& label) {
  const std::size_t nc = part.cells.size();
  RoofRings rr;
  auto& rings = rr.rings;
  for (std::size_t c = 0; c < nc; ++c) {
    rings.push_back(part.cells[c]);
    rr.label.push_back(label[c]);
  }
  std::vector<int> gparent(nc);
  std::iota(gparent.begin(), gparent.end(), 0);
  const auto gfind = [&](int x) { while (gparent[x] != x) x = gparent[x] = gparent[gparent[x]]; return x; };
  std::vector<std::size_t> order(part.edges.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const auto& ea = part.edges[a];
    const auto& eb = part.edges[b];
    return norm2(part.vertices[ea.v] - part.vertices[ea.u]) > norm2(part.vertices[eb.v] - part.vertices[eb.u]);
  });
  for (int pass = 0; pass < 8; ++pass) {
    bool any = false;
    for (std::size_t k : order) {
      const auto& e = part.edges[k];
      if (e.left < 0 || e.right < 0 || label[e.left] != label[e.right]) continue;
      const int a = gfind(e.left), b = gfind(e.right);
      if (a == b) continue;
      if (merge_rings(rings[a], rings[b])) {
        gparent[b] = a;
        rings[b].clear();
        any = true;
      }
    }
    if (!any) break;
  }
  for (std::size_t c = 0; c < nc; ++c)
    if (gfind(int(c)) == int(c)) rr.alive.push_back(int(c));
  return rr;
}

/// The outer ring of the partition (the footprint with every arrangement vertex on it), or an
/// error text when its outside edges are not one closed ring.
std::string outer_ring(const Partition& part, std::vector<int>& outer) {
  std::map<int, int> next;
  for (const auto& e : part.edges) {
    if (e.left >= 0 && e.right < 0) next[e.u] = e.v;
    else if (e.right >= 0 && e.left < 0) next[e.v] = e.u;
  }
  if (next.empty()) return "the partition has no outer boundary";
  const int s = next.begin()->first;
  int v = s;
  for (std::size_t guard = 0; guard <= next.size(); ++guard) {
    outer.push_back(v);
    auto it = next.find(v);
    if (it == next.end()) return "the partition's outer boundary is open";
    v = it->second;
    if (v == s) break;
  }
  if (v != s || outer.size() != next.size()) return "the partition's outer boundary is not one ring";
  return {};
}

/// Collinear vertices used by exactly two faces (counting the outside) are dropped.
void drop_collinear_vertices(const Partition& part, const std::vector<int>& alive, std::vector<std::vector<int>>& rings,
                             std::vector<int>& outer) {
  std::map<int, int> users;
  std::set<int> on_outer(outer.begin(), outer.end());
  for (int gi : alive)
    for (int v : rings[gi]) ++users[v];
  for (int v : outer) ++users[v];
  std::set<int> drop;
  const auto collinear_in = [&](const std::vector<int>& r, int v, std::pair<int, int>* nb) {
    for (std::size_t i = 0; i < r.size(); ++i)
      if (r[i] == v) {
        const int a = r[(i + r.size() - 1) % r.size()], b = r[(i + 1) % r.size()];
        *nb = {std::min(a, b), std::max(a, b)};
        const P2 pa = part.vertices[a] - part.vertices[v], pb = part.vertices[b] - part.vertices[v];
        return std::abs(cross2(pa, pb)) <= 1e-9 * norm2(pa) * norm2(pb) && dot2(pa, pb) < 0;
      }
    return false;
  };
  for (auto [v, n] : users) {
    if (n != 2) continue;
    std::vector<const std::vector<int>*> rs;
    for (int gi : alive)
      if (std::find(rings[gi].begin(), rings[gi].end(), v) != rings[gi].end()) rs.push_back(&rings[gi]);
    if (on_outer.count(v)) rs.push_back(&outer);
    if (rs.size() != 2) continue;
    std::pair<int, int> n0, n1;
    if (collinear_in(*rs[0], v, &n0) && collinear_in(*rs[1], v, &n1) && n0 == n1) drop.insert(v);
  }
  // Drop non-adjacent ones only per pass would be safer; neighbours of a dropped vertex keep
  // their own test valid because collinearity is transitive along one line.
  const auto strip = [&](std::vector<int>& r) {
    std::vector<int> o;
    for (int v : r)
      if (!drop.count(v)) o.push_back(v);
    r.swap(o);
  };
  for (int gi : alive) strip(rings[gi]);
  strip(outer);
}

using RingHeight = std::function<double(int, int)>;  // (ring, vertex) -> height of the ring's plane there

/// Where the planes of two neighbouring roof polygons cross inside their shared edge (their
/// intersection line was not a partition line: supports far from it, or the line budget), the
/// edge is split at the crossing, in both polygons: the step wall changes side there.
void split_edges_at_plane_crossings(Partition& part, RoofRings& rr, const RingHeight& zof) {
  std::map<uint64_t, int> eg;
  for (int gi : rr.alive)
    for (std::size_t i = 0; i < rr.rings[gi].size(); ++i) eg[edge_key(rr.rings[gi][i], rr.rings[gi][(i + 1) % rr.rings[gi].size()])] = gi;
  for (int gi : rr.alive) {
    for (std::size_t i = 0; i < rr.rings[gi].size(); ++i) {
      const int u = rr.rings[gi][i], v = rr.rings[gi][(i + 1) % rr.rings[gi].size()];
      auto it = eg.find(edge_key(v, u));
      if (it == eg.end() || it->second == gi) continue;
      const int hi = it->second;
      const double du = zof(gi, u) - zof(hi, u), dv = zof(gi, v) - zof(hi, v);
      if (!((du > 1e-4 && dv < -1e-4) || (du < -1e-4 && dv > 1e-4))) continue;
      const double t = du / (du - dv);
      const int x = int(part.vertices.size());
      part.vertices.push_back(part.vertices[u] + t * (part.vertices[v] - part.vertices[u]));
      rr.rings[gi].insert(rr.rings[gi].begin() + std::ptrdiff_t(i + 1), x);
      auto& hr = rr.rings[hi];
      for (std::size_t k = 0; k < hr.size(); ++k)
        if (hr[k] == v && hr[(k + 1) % hr.size()] == u) { hr.insert(hr.begin() + std::ptrdiff_t(k + 1), x); break; }
      eg.erase(edge_key(u, v));
      eg.erase(edge_key(v, u));
      eg[edge_key(u, x)] = gi; eg[edge_key(x, v)] = gi; eg[edge_key(v, x)] = hi; eg[edge_key(x, u)] = hi;
    }
  }
}

/// Per partition vertex: the distinct heights (ascending, 0.1 mm apart) of the roofs and the
/// floor at it.
std::map<int, std::vector<double>> vertex_columns(const RoofRings& rr, const std::vector<int>& outer, double ground_z,
                                                  const RingHeight& zof) {
  std::map<int, std::vector<double>> column;
  for (int gi : rr.alive)
    for (int v : rr.rings[gi]) column[v].push_back(zof(gi, v));
  for (int v : outer) column[v].push_back(ground_z);
  constexpr double kLevelTol = 1e-4;
  for (auto& [v, zs] : column) {
    std::sort(zs.begin(), zs.end());
    std::vector<double> u;
    for (double z : zs)
      if (u.empty() || z - u.back() > kLevelTol) u.push_back(z);
    zs.swap(u);
  }
  return column;
}

/// The model's polygons before merging: corners at the column levels, one roof polygon per
/// ring, the ground polygon, and a wall wherever a ring's edge is higher than its neighbour
/// (or the floor) on the other side. A polygon that welding leaves with fewer than three
/// corners is empty (merge_coplanar_walls removes it).
struct ModelPolygons {
  std::vector<Vec3> corners;
  std::vector<std::vector<int>> polys;  // corner indices
  std::vector<SurfaceType> types;
  std::vector<Line2> wall_line;  // per polygon: the wall's vertical plane (outward normal), c = NaN else
};

/// Returns an error text when a roof part lies below the floor or two roof planes cross inside
/// a cell edge.
std::string model_polygons(const Partition& part, const RoofRings& rr, const std::vector<int>& outer,
                           std::map<int, std::vector<double>>& column, double ground_z, const RingHeight& zof,
                           ModelPolygons& mp) {
  auto& corners = mp.corners;
  std::map<std::pair<int, int>, int> corner_id;
  const auto level = [&](int v, double z) {
    const auto& zs = column[v];
    int best = 0;
    for (std::size_t i = 1; i < zs.size(); ++i)
      if (std::abs(zs[i] - z) < std::abs(zs[best] - z)) best = int(i);
    return best;
  };
  // Partition vertices at the same place (a plane crossing split at an existing vertex, two
  // arrangement vertices that round together) give one corner: keyed by position to 10 µm.
  std::map<std::array<long long, 3>, int> corner_at;
  const auto corner = [&](int v, int lv) {
    auto [it, ins] = corner_id.emplace(std::make_pair(v, lv), int(corners.size()));
    if (ins) {
      const Vec3 p{part.vertices[v].x, part.vertices[v].y, column[v][std::size_t(lv)]};
      const std::array<long long, 3> key{std::llround(p.x * 1e5), std::llround(p.y * 1e5), std::llround(p.z * 1e5)};
      auto [at, fresh] = corner_at.emplace(key, int(corners.size()));
      if (fresh) corners.push_back(p);
      it->second = at->second;
    }
    return it->second;
  };
  auto& polys = mp.polys;
  auto& types = mp.types;
  auto& wall_line = mp.wall_line;
  std::map<uint64_t, int> edge_group;
  for (int gi : rr.alive)
    for (std::size_t i = 0; i < rr.rings[gi].size(); ++i)
      edge_group[edge_key(rr.rings[gi][i], rr.rings[gi][(i + 1) % rr.rings[gi].size()])] = gi;
  for (int gi : rr.alive) {
    std::vector<int> poly;
    for (int v : rr.rings[gi]) poly.push_back(corner(v, level(v, zof(gi, v))));
    polys.push_back(std::move(poly));
    types.push_back(SurfaceType::roof);
  }
  {
    std::vector<int> poly;
    for (auto it = outer.rbegin(); it != outer.rend(); ++it) poly.push_back(corner(*it, level(*it, ground_z)));
    polys.push_back(std::move(poly));
    types.push_back(SurfaceType::ground);
  }
  for (int gi : rr.alive) {
    const auto& r = rr.rings[gi];
    for (std::size_t i = 0; i < r.size(); ++i) {
      const int u = r[i], v = r[(i + 1) % r.size()];
      auto it = edge_group.find(edge_key(v, u));
      const double hu = zof(gi, u), hv = zof(gi, v);
      double lu = ground_z, lv = ground_z;
      if (it != edge_group.end()) {
        lu = zof(it->second, u);
        lv = zof(it->second, v);
      }
      const int Lhu = level(u, hu), Lhv = level(v, hv), Llu = level(u, lu), Llv = level(v, lv);
      if (Lhu == Llu && Lhv == Llv) continue;  // same heights: no wall
      if (Lhu >= Llu && Lhv >= Llv) {
        std::vector<int> poly{corner(v, Lhv), corner(u, Lhu)};
        for (int k = Lhu - 1; k > Llu; --k) poly.push_back(corner(u, k));
        if (Llu != Lhu) poly.push_back(corner(u, Llu));
        if (Llv != Lhv) poly.push_back(corner(v, Llv));
        for (int k = Llv + 1; k < Lhv; ++k) poly.push_back(corner(v, k));
        polys.push_back(std::move(poly));
        types.push_back(SurfaceType::wall);
        const P2 d = part.vertices[v] - part.vertices[u];
        const double l = norm2(d);
        Line2 wl{d.y / l, -d.x / l, 0};
        wl.c = -(wl.a * part.vertices[u].x + wl.b * part.vertices[u].y);
        wall_line.resize(polys.size());
        wall_line.back() = wl;
      } else if (Lhu <= Llu && Lhv <= Llv) {
        if (it == edge_group.end()) return "a roof part lies below the floor";
        // the other side is higher: it emits this wall
      } else {
        return "two roof planes cross inside a cell edge";
      }
    }
  }
  // Welded corners can repeat next to each other in a polygon: drop the repeats; a polygon left
  // with fewer than three corners (a wall of zero width) is emptied, and merge_coplanar_walls
  // removes the empty ones.
  for (auto& poly : polys) {
    poly.erase(std::unique(poly.begin(), poly.end()), poly.end());
    while (poly.size() > 1 && poly.front() == poly.back()) poly.pop_back();
    if (poly.size() < 3) poly.clear();
  }
  return {};
}

/// Walls in one vertical plane that share an edge become one polygon (a gable end under two
/// roof parts, a wall under roof parts split by a line); merged-away and empty polygons are
/// removed.
void merge_coplanar_walls(ModelPolygons& mp) {
  auto& polys = mp.polys;
  auto& types = mp.types;
  auto& wall_line = mp.wall_line;
  wall_line.resize(polys.size(), Line2{0, 0, NAN});
  for (std::size_t i = 0; i < polys.size(); ++i)
    if (types[i] != SurfaceType::wall) wall_line[i].c = NAN;
  // Walls in one vertical plane that share an edge are one polygon (a gable end under two
  // roof parts, a wall under roof parts split by a line).
  std::map<std::array<long long, 3>, std::vector<std::size_t>> same_line;
  for (std::size_t i = 0; i < polys.size(); ++i)
    if (!std::isnan(wall_line[i].c))
      same_line[{std::llround(wall_line[i].a * 1e6), std::llround(wall_line[i].b * 1e6), std::llround(wall_line[i].c * 1e3)}]
          .push_back(i);
  for (const auto& [key, idx] : same_line) {
    for (bool changed = true; changed;) {
      changed = false;
      for (std::size_t ii = 0; ii < idx.size() && !changed; ++ii) {
        const std::size_t i = idx[ii];
        if (polys[i].empty()) continue;
        for (std::size_t jj = ii + 1; jj < idx.size() && !changed; ++jj) {
          const std::size_t j = idx[jj];
          if (polys[j].empty()) continue;
          const Line2 &a = wall_line[i], &b = wall_line[j];
          if (std::abs(a.a - b.a) > 1e-9 || std::abs(a.b - b.b) > 1e-9 || std::abs(a.c - b.c) > 1e-6) continue;
          if (merge_rings(polys[i], polys[j])) {
            polys[j].clear();
            changed = true;
          }
        }
      }
    }
  }
  {
    std::vector<std::vector<int>> kp;
    std::vector<SurfaceType> kt;
    for (std::size_t i = 0; i < polys.size(); ++i)
      if (!polys[i].empty()) { kp.push_back(std::move(polys[i])); kt.push_back(types[i]); }
    polys.swap(kp);
    types.swap(kt);
  }
}

/// Corners used by exactly two polygons, between the same two neighbours in both and on their
/// straight line, are dropped from both (the closed surface stays closed).
void drop_straight_corners(ModelPolygons& mp) {
  const auto& corners = mp.corners;
  auto& polys = mp.polys;
  std::vector<std::vector<std::size_t>> used_by(corners.size());
  for (std::size_t i = 0; i < polys.size(); ++i)
    for (int c : polys[i]) used_by[std::size_t(c)].push_back(i);
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t c = 0; c < corners.size(); ++c) {
      const auto& at = used_by[c];
      if (at.size() != 2 || at[0] == at[1]) continue;
      bool ok = true;
      std::pair<int, int> nb[2];
      std::size_t pos[2] = {0, 0};
      for (int q = 0; q < 2 && ok; ++q) {
        const auto& p = polys[at[q]];
        if (p.size() <= 3) { ok = false; break; }
        pos[q] = std::size_t(std::find(p.begin(), p.end(), int(c)) - p.begin());
        if (pos[q] == p.size()) { ok = false; break; }
        const int a = p[(pos[q] + p.size() - 1) % p.size()], b = p[(pos[q] + 1) % p.size()];
        nb[q] = {std::min(a, b), std::max(a, b)};
        const Vec3 da = corners[std::size_t(a)] - corners[c], db = corners[std::size_t(b)] - corners[c];
        ok = norm(cross(da, db)) <= 1e-9 * norm(da) * norm(db) && dot(da, db) < 0;
      }
      if (!ok || nb[0] != nb[1]) continue;
      for (int q = 0; q < 2; ++q) polys[at[q]].erase(polys[at[q]].begin() + std::ptrdiff_t(pos[q]));
      used_by[c].clear();
      changed = true;
    }
  }
}

/// An error text naming the first corner outside the building's box grown by `tol`, or empty.
std::string corner_outside_box(const std::vector<Vec3>& corners, const BuildingRaster& R, double ground_z, double tol) {
  for (const Vec3& c : corners)
    if (c.x < R.xmin - tol || c.x > R.xmax + tol || c.y < R.ymin - tol || c.y > R.ymax + tol ||
        c.z < std::min(ground_z, R.zmin) - tol || c.z > R.zmax + tol) {
      std::ostringstream os;
      os << "roof-driven corner (" << c.x << ", " << c.y << ", " << c.z << ") outside the building's box";
      return os.str();
    }
  return {};
}

}  // namespace

std::string roof_driven_model(const TriangleSoup& soup, const std::vector<uint32_t>& faces,
                              const std::vector<int32_t>& fseg, const std::vector<Plane>& planes,
                              const BuildingRaster& R, const Ring2& footprint, double theta,
                              double ground_z, const LodParams& prm, BuildingModel& m) {
  if (footprint.size() < 3) return "no footprint";
  std::vector<Candidate> cand = roof_planes(soup, faces, fseg, planes, prm);
  if (std::string err = roof_supports(soup, R, footprint, prm, cand); !err.empty()) return err;
  const std::vector<Line2> lines = partition_lines(soup, faces, fseg, planes, cand, R.grid, footprint, theta, prm);
  Partition part = partition_footprint(footprint, lines);
  const std::size_t nc = part.cells.size();
  if (nc == 0) return "the footprint partition has no cells";
  std::vector<double> carea;
  std::vector<int> label = label_cells_with_planes(part, cand, R, ground_z, prm, carea);
  if (std::getenv("OWT_LOD_DEBUG")) {
    std::fprintf(stderr, "[rd] ground %.2f zmax %.2f footprint", ground_z, R.zmax);
    for (const P2& q : footprint) std::fprintf(stderr, " (%.2f,%.2f)", q.x, q.y);
    std::fprintf(stderr, "\n[rd] %zu planes:", cand.size());
    for (const auto& c : cand) std::fprintf(stderr, " [%.3f %.3f %.2f a=%.1f]", c.h.a, c.h.b, c.h.c, c.area);
    std::fprintf(stderr, "\n[rd] %zu lines, %zu cells; labels", lines.size(), nc);
    for (std::size_t c = 0; c < nc; ++c) std::fprintf(stderr, " %d(%.1f)", label[c], carea[c]);
    std::fprintf(stderr, "\n");
  }
  absorb_small_roof_parts(part, carea, prm, label);
  RoofRings rr = merge_cells_of_one_label(part, label);
  std::vector<int> outer;
  if (std::string err = outer_ring(part, outer); !err.empty()) return err;
  drop_collinear_vertices(part, rr.alive, rr.rings, outer);
  const RingHeight zof = [&](int gi, int v) { return cand[std::size_t(rr.label[gi])].h.z(part.vertices[v]); };
  split_edges_at_plane_crossings(part, rr, zof);
  std::map<int, std::vector<double>> column = vertex_columns(rr, outer, ground_z, zof);
  ModelPolygons mp;
  if (std::string err = model_polygons(part, rr, outer, column, ground_z, zof, mp); !err.empty()) return err;
  merge_coplanar_walls(mp);
  drop_straight_corners(mp);
  if (std::string err = corner_outside_box(mp.corners, R, ground_z, prm.bbox_tolerance); !err.empty()) return err;
  return assemble(m, mp.corners, mp.polys, mp.types);
}

}  // namespace owt::lod_detail
