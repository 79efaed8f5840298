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
  // Inside faces, exactly: a halfedge on a footprint segment running in the segment's
  // direction has the inside on its left (the footprint is counter-clockwise); the other faces
  // inherit their neighbour's side across edges that are not on the footprint.
  std::vector<K::Segment_2> fsegs;
  for (std::size_t i = 0; i < fp.size(); ++i) {
    const P2 a = fp[i], b = fp[(i + 1) % fp.size()];
    if (a.x == b.x && a.y == b.y) continue;
    fsegs.emplace_back(Point(a.x, a.y), Point(b.x, b.y));
  }
  const bool ccw = ring_area(fp) > 0;
  std::unordered_map<const void*, int> side;  // face -> 1 inside, 0 outside
  std::unordered_map<const void*, char> on_fp;  // halfedge on the footprint
  std::vector<Arr::Face_const_handle> queue;
  for (auto h = arr.halfedges_begin(); h != arr.halfedges_end(); ++h) {
    for (const auto& sg : fsegs) {
      if (!sg.has_on(h->source()->point()) || !sg.has_on(h->target()->point())) continue;
      on_fp[&*h] = 1;
      const bool same = CGAL::compare_xy(h->source()->point(), h->target()->point()) ==
                        CGAL::compare_xy(sg.source(), sg.target());
      const int in = (same == ccw) ? 1 : 0;
      if (side.emplace(&*h->face(), in).second) queue.push_back(h->face());
      break;
    }
  }
  for (std::size_t q = 0; q < queue.size(); ++q) {
    const auto f = queue[q];
    const int in = side[&*f];
    const auto visit = [&](Arr::Ccb_halfedge_const_circulator c) {
      const auto first = c;
      do {
        if (!on_fp.count(&*c) && side.emplace(&*c->twin()->face(), in).second) queue.push_back(c->twin()->face());
      } while (++c != first);
    };
    if (!f->is_unbounded()) visit(f->outer_ccb());
    for (auto hole = f->inner_ccbs_begin(); hole != f->inner_ccbs_end(); ++hole) visit(*hole);
  }
  for (auto f = arr.faces_begin(); f != arr.faces_end(); ++f) {
    if (f->is_unbounded() || f->is_fictitious()) continue;
    auto it = side.find(&*f);
    if (it == side.end() || it->second != 1) continue;
    if (f->number_of_inner_ccbs() > 0) throw std::runtime_error("a footprint cell has a hole");
    std::vector<int> ring;
    auto c = f->outer_ccb();
    const auto first = c;
    do { ring.push_back(vertex(c->source())); } while (++c != first);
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
