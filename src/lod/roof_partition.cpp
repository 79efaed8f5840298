/// Footprint partition by an exact CGAL arrangement, polygon difference for attached
/// neighbours, and the cell labelling graph cut (see roof_partition.hpp).
#include "lod/roof_partition.hpp"
#include "segment/segment_internal.hpp"

#include <CGAL/Arr_segment_traits_2.h>
#include <CGAL/Arrangement_2.h>
#include <CGAL/Boolean_set_operations_2.h>
#include <CGAL/Exact_predicates_exact_constructions_kernel.h>
#include <CGAL/Polygon_2.h>
#include <CGAL/Polygon_with_holes_2.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <unordered_map>

namespace owt::lod_detail {

namespace {
using K = CGAL::Exact_predicates_exact_constructions_kernel;
using Traits = CGAL::Arr_segment_traits_2<K>;
using Arr = CGAL::Arrangement_2<Traits>;
using Segment = Traits::Curve_2;
using Point = K::Point_2;

/// Clips the line to the box; false when it misses.
bool clip_line(const Line2& l, double x0, double y0, double x1, double y1, P2* a, P2* b) {
  // Parametrise p = o + t*d with o the foot point, d the direction.
  const P2 d{-l.b, l.a};
  const P2 o{-l.c * l.a, -l.c * l.b};
  double t0 = -INFINITY, t1 = INFINITY;
  const double lo[2] = {x0, y0}, hi[2] = {x1, y1};
  const double od[2] = {o.x, o.y}, dd[2] = {d.x, d.y};
  for (int k = 0; k < 2; ++k) {
    if (std::abs(dd[k]) < 1e-12) {
      if (od[k] < lo[k] || od[k] > hi[k]) return false;
      continue;
    }
    double ta = (lo[k] - od[k]) / dd[k], tb = (hi[k] - od[k]) / dd[k];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  if (!(t1 - t0 > 1e-6)) return false;
  *a = o + t0 * d;
  *b = o + t1 * d;
  return true;
}

CGAL::Polygon_2<K> to_cgal(const Ring2& r) {
  CGAL::Polygon_2<K> p;
  for (const P2& q : r) p.push_back(Point(q.x, q.y));
  if (p.size() >= 3 && p.orientation() == CGAL::CLOCKWISE) p.reverse_orientation();
  return p;
}
}  // namespace

Partition partition_footprint(const Ring2& fp, const std::vector<Line2>& lines) {
  if (fp.size() < 3 || !(std::abs(ring_area(fp)) > 0)) throw std::runtime_error("degenerate footprint");
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (const P2& p : fp) {
    x0 = std::min(x0, p.x); y0 = std::min(y0, p.y);
    x1 = std::max(x1, p.x); y1 = std::max(y1, p.y);
  }
  x0 -= 1; y0 -= 1; x1 += 1; y1 += 1;
  std::vector<Segment> segs;
  for (std::size_t i = 0; i < fp.size(); ++i) {
    const P2 a = fp[i], b = fp[(i + 1) % fp.size()];
    if (a.x == b.x && a.y == b.y) continue;
    segs.emplace_back(Point(a.x, a.y), Point(b.x, b.y));
  }
  for (const Line2& l : lines) {
    P2 a, b;
    if (clip_line(l, x0, y0, x1, y1, &a, &b)) segs.emplace_back(Point(a.x, a.y), Point(b.x, b.y));
  }
  Arr arr;
  CGAL::insert(arr, segs.begin(), segs.end());

  Partition part;
  std::unordered_map<const void*, int> vid, fid;
  const auto vertex = [&](Arr::Vertex_const_handle v) {
    auto [it, inserted] = vid.emplace(&*v, int(part.vertices.size()));
    if (inserted) part.vertices.push_back({CGAL::to_double(v->point().x()), CGAL::to_double(v->point().y())});
    return it->second;
  };
  for (auto f = arr.faces_begin(); f != arr.faces_end(); ++f) {
    if (f->is_unbounded() || f->is_fictitious()) continue;
    std::vector<int> ring;
    auto c = f->outer_ccb();
    const auto first = c;
    do { ring.push_back(vertex(c->source())); } while (++c != first);
    // An interior point: the centroid of the largest ear-free triangle fan piece is not needed;
    // faces inside the footprint are convex pieces of line cells cut by footprint edges, so test
    // the centroid of the triangle at the most convex corner, shrunk towards the ring's centroid.
    Ring2 r;
    for (int v : ring) r.push_back(part.vertices[v]);
    const double area = ring_area(r);
    if (!(area > 1e-10)) continue;
    P2 inside{NAN, NAN};
    for (std::size_t i = 0; i < r.size() && std::isnan(inside.x); ++i) {
      const P2 a = r[(i + r.size() - 1) % r.size()], b = r[i], d = r[(i + 1) % r.size()];
      if (cross2(b - a, d - b) <= 0) continue;
      const P2 cand = (1.0 / 3.0) * (a + b + d);
      if (point_in_ring(r, cand)) inside = cand;
    }
    if (std::isnan(inside.x) || !point_in_ring(fp, inside)) continue;
    fid.emplace(&*f, int(part.cells.size()));
    part.cells.push_back(std::move(ring));
  }
  for (auto e = arr.edges_begin(); e != arr.edges_end(); ++e) {
    auto fl = fid.find(&*e->face()), fr = fid.find(&*e->twin()->face());
    const int l = fl == fid.end() ? -1 : fl->second, r = fr == fid.end() ? -1 : fr->second;
    if (l < 0 && r < 0) continue;
    part.edges.push_back({vertex(e->source()), vertex(e->target()), l, r});
  }
  return part;
}

Ring2 subtract_rings(const Ring2& a, const std::vector<Ring2>& others) {
  using PWH = CGAL::Polygon_with_holes_2<K>;
  std::vector<PWH> cur{PWH(to_cgal(a))};
  for (const Ring2& o : others) {
    if (o.size() < 3) continue;
    const CGAL::Polygon_2<K> q = to_cgal(o);
    if (!q.is_simple()) continue;
    std::vector<PWH> next;
    for (const PWH& p : cur) CGAL::difference(p, q, std::back_inserter(next));
    cur.swap(next);
  }
  Ring2 best;
  double best_area = 0;
  for (const PWH& p : cur) {
    Ring2 r;
    for (auto v = p.outer_boundary().vertices_begin(); v != p.outer_boundary().vertices_end(); ++v)
      r.push_back({CGAL::to_double(v->x()), CGAL::to_double(v->y())});
    const double ar = ring_area(r);
    if (ar > best_area) { best_area = ar; best = std::move(r); }
  }
  return best;
}

std::vector<int> label_cells(const Partition& part, const std::vector<std::vector<double>>& cost, double smoothness) {
  const std::size_t n = part.cells.size();
  std::vector<int> out(n, 0);
  if (cost.empty() || n == 0) return out;
  std::vector<std::size_t> labels(n, 0);
  for (std::size_t c = 0; c < n; ++c) {
    std::size_t best = 0;
    for (std::size_t l = 1; l < cost.size(); ++l)
      if (cost[l][c] < cost[best][c]) best = l;
    labels[c] = best;
  }
  if (cost.size() >= 2) {
    std::vector<segment_detail::CutEdge> edges;
    for (const auto& e : part.edges) {
      if (e.left < 0 || e.right < 0 || e.left == e.right) continue;
      const P2 d = part.vertices[e.v] - part.vertices[e.u];
      edges.push_back({e.left, e.right, smoothness * norm2(d)});
    }
    segment_detail::alpha_expansion(edges, cost, labels);
  }
  for (std::size_t c = 0; c < n; ++c) out[c] = int(labels[c]);
  return out;
}

}  // namespace owt::lod_detail
