/// Bounded-error simplification of the remeshed surface: OpenMesh Decimater with a quadric
/// priority and hard distance, quality, orientation, crease and boundary bounds; optionally a
/// parallel first pass over XY blocks with locked borders (see owt/simplify.hpp).
#include <owt/error.hpp>
#include <owt/simplify.hpp>

#include "face_grid.hpp"

#include <OpenMesh/Core/Geometry/QuadricT.hh>
#include <OpenMesh/Tools/Decimater/CollapseInfoT.hh>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <queue>
#include <unordered_map>

namespace owt {

namespace {

using Mesh = SurfaceMesh;
using Point = Mesh::Point;
using Points = std::vector<Point>;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Squared distance from p to triangle (a, b, c) (closest point by region, Ericson 5.1.5).
double dist2_point_triangle(const Point& p, const Point& a, const Point& b, const Point& c) {
  const Point ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab | ap, d2 = ac | ap;
  if (d1 <= 0 && d2 <= 0) return ap.sqrnorm();
  const Point bp = p - b;
  const double d3 = ab | bp, d4 = ac | bp;
  if (d3 >= 0 && d4 <= d3) return bp.sqrnorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return (ap - ab * v).sqrnorm();
  }
  const Point cp = p - c;
  const double d5 = ab | cp, d6 = ac | cp;
  if (d6 >= 0 && d5 <= d6) return cp.sqrnorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return (ap - ac * w).sqrnorm();
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return (bp - (c - b) * w).sqrnorm();
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return (ap - ab * v - ac * w).sqrnorm();
}

double min_angle_deg(const Point& a, const Point& b, const Point& c) {
  const Point e[3] = {b - a, c - b, a - c};
  const double l[3] = {e[0].norm(), e[1].norm(), e[2].norm()};
  if (l[0] <= 0 || l[1] <= 0 || l[2] <= 0) return 0;
  double best = 180;
  for (int k = 0; k < 3; ++k) {
    const double cosang = std::clamp(-(e[k] | e[(k + 2) % 3]) / (l[k] * l[(k + 2) % 3]), -1.0, 1.0);
    best = std::min(best, std::acos(cosang) * 180.0 / M_PI);
  }
  return best;
}

/// Largest cosine of the three angles (a smaller smallest angle = a larger cosine); 1 when
/// degenerate. Cheaper than min_angle_deg for comparisons against a bound.
double max_angle_cos(const Point& a, const Point& b, const Point& c) {
  const Point e[3] = {b - a, c - b, a - c};
  const double l2[3] = {e[0].sqrnorm(), e[1].sqrnorm(), e[2].sqrnorm()};
  if (l2[0] <= 0 || l2[1] <= 0 || l2[2] <= 0) return 1;
  double best = -1;
  for (int k = 0; k < 3; ++k) {
    const double d = -(e[k] | e[(k + 2) % 3]);
    // cos = d / sqrt(l2k * l2k-1); compare without the root where d > 0
    const double c2 = d * std::fabs(d) / (l2[k] * l2[(k + 2) % 3]);
    best = std::max(best, c2);
  }
  return best >= 0 ? std::sqrt(best) : -std::sqrt(-best);
}

void face_points(const Mesh& m, Mesh::FaceHandle f, Point& a, Point& b, Point& c) {
  auto it = m.cfv_iter(f);
  a = m.point(*it);
  b = m.point(*++it);
  c = m.point(*++it);
}

using FH = Mesh::FaceHandle;
using VH = Mesh::VertexHandle;
using HH = Mesh::HalfedgeHandle;
using CollapseInfo = OpenMesh::Decimater::CollapseInfoT<Mesh>;
using Quadric = OpenMesh::Geometry::QuadricT<double>;

/// Bounded-error decimation by halfedge collapse over an OpenMesh mesh, with a lazy priority
/// queue: costs (quadric error of moving v0 to v1, plus a tiny length term so that ties in
/// planes take short edges first) are kept for every halfedge and refreshed around each
/// collapse; the hard bounds are checked only when a candidate reaches the top. OpenMesh's
/// Decimater re-checks every module for every halfedge around each collapse, which costs
/// about 50 full checks per collapse (see docs/simplify.md).
class LazyDecimater {
 public:
  LazyDecimater(Mesh& m, const SimplifyParams& p, double tol) : m_(m), p_(p), tol_(tol), tol2_(tol * tol) {
    // RMS bound of the dense vertices: a fifth of the distance bound (the 5 mm RMS at the
    // default 25 mm).
    rms2_ = 0.04 * tol * tol;
    cos_normal_ = std::cos(p.max_normal_change_deg * M_PI / 180.0);
    cos_angle_ = p.min_angle_deg > 0 ? std::cos(p.min_angle_deg * M_PI / 180.0) : 1.0;
    m_.add_property(points_);
    m_.add_property(quadric_);
    m_.add_property(version_);
    m_.add_property(fail0_);
    m_.add_property(fail1_);
  }
  ~LazyDecimater() {
    m_.remove_property(points_);
    m_.remove_property(quadric_);
    m_.remove_property(version_);
    m_.remove_property(fail0_);
    m_.remove_property(fail1_);
  }
  Points& points(FH f) { return m_.property(points_, f); }

  void run() {
    for (auto v : m_.vertices()) {
      m_.property(quadric_, v).clear();
      m_.property(version_, v) = 0;
    }
    for (auto f : m_.faces()) {
      Point a, b, c;
      face_points(m_, f, a, b, c);
      Point n = (b - a) % (c - a);
      const double len = n.norm();
      if (len <= 0) continue;
      n /= len;
      const Quadric q(n[0], n[1], n[2], -(n | a));
      for (auto v : m_.fv_range(f)) m_.property(quadric_, v) += q;
    }
    for (auto h : m_.halfedges()) m_.property(fail0_, h) = m_.property(fail1_, h) = 0;
    if (p_.prevent_self_intersections) {
      // Cells of four times the bound: a dense face sits in one or two, a query box of a
      // collapse's new faces spans a few.
      grid_ = std::make_unique<simplify_detail::FaceGrid>(4.0 * tol_, m_.n_faces());
      for (auto f : m_.faces()) grid_insert(f);
    }
    next_compact_ = 2 * m_.n_vertices() + 1024;
    heap_.reserve(next_compact_ + 1);
    for (auto v : m_.vertices()) push_vertex(v);
    while (!heap_.empty()) {
      std::pop_heap(heap_.begin(), heap_.end());
      const Entry e = heap_.back();
      heap_.pop_back();
      ++n_pop_;
      if (!current(e)) continue;
      ++n_cur_;
      const HH h(int(e.h));
      CollapseInfo ci(m_, h);
      if (legal(ci) && bounds_ok(ci)) {
        collapse(ci);
        ++n_col_;
      } else {  // remember the refusal until either end changes, and offer v0's next candidate
        m_.property(fail0_, h) = m_.property(version_, ci.v0) + 1;
        m_.property(fail1_, h) = m_.property(version_, ci.v1) + 1;
        push_vertex(ci.v0);
      }
    }
  }

 private:
  /// The cheapest candidate of one vertex: halfedge h (v0 -> v1) at v0's version.
  struct Entry {
    float cost;
    uint32_t h, ver0;
    bool operator<(const Entry& o) const { return cost > o.cost; }  // min-heap
  };

  static simplify_detail::Vec vec(const Point& p) { return {p[0], p[1], p[2]}; }

  void grid_insert(FH f) {
    Point a, b, c;
    face_points(m_, f, a, b, c);
    grid_->insert(uint32_t(f.idx()), vec(a), vec(b), vec(c));
  }

  /// Whether a new face (new_[i] over the vertices new_vh_[i]) crosses a face outside v0's ring.
  bool crosses_other_faces(const CollapseInfo& ci) {
    for (std::size_t i = 0; i < new_.size(); ++i) {
      const auto& t = new_[i];
      simplify_detail::Vec lo, hi;
      for (int k = 0; k < 3; ++k) {
        lo[k] = std::min({t[0][k], t[1][k], t[2][k]});
        hi[k] = std::max({t[0][k], t[1][k], t[2][k]});
      }
      const std::array<simplify_detail::Vec, 3> a{vec(t[0]), vec(t[1]), vec(t[2])};
      bool hit = false;
      grid_->for_each_near(lo, hi, [&](uint32_t gi) {
        if (hit) return;
        const FH g{int(gi)};
        // v0's ring: the two faces the collapse deletes and the ones it moves (kept_, from bounds_ok)
        if (g == ci.fl || g == ci.fr || std::find(kept_.begin(), kept_.end(), g) != kept_.end()) return;
        std::array<simplify_detail::Vec, 3> b;
        std::array<VH, 3> gv;
        int k = 0;
        for (auto v : m_.fv_range(g)) {
          gv[k] = v;
          b[k++] = vec(m_.point(v));
        }
        shared_.clear();
        for (int x = 0; x < 3; ++x)
          for (int y = 0; y < 3; ++y)
            if (new_vh_[i][x] == gv[y]) shared_.push_back({x, y});
        // Corners within a thousandth of the bound of the other plane count as on it.
        if (simplify_detail::triangles_cross(a, b, shared_, 1e-3 * tol_)) hit = true;
      });
      if (hit) return true;
    }
    return false;
  }

  bool current(const Entry& e) const {
    const HH h(int(e.h));
    if (m_.status(m_.edge_handle(h)).deleted()) return false;
    const VH v0 = m_.from_vertex_handle(h);
    return !m_.status(v0).deleted() && m_.property(version_, v0) == e.ver0;
  }

  bool refused(HH h, VH v0, VH v1) const {
    return m_.property(fail0_, h) == m_.property(version_, v0) + 1 &&
           m_.property(fail1_, h) == m_.property(version_, v1) + 1;
  }

  /// Pushes v's cheapest outgoing halfedge that was not refused at the current versions. A
  /// halfedge's cost only changes when v's ring changes (then v's version changes too).
  void push_vertex(VH v) {
    if (m_.status(v).locked()) return;
    const Quadric& q0 = m_.property(quadric_, v);
    const Point& p0 = m_.point(v);
    double best = INFINITY;
    HH bh;
    for (auto h : m_.voh_range(v)) {
      const VH v1 = m_.to_vertex_handle(h);
      if (refused(h, v, v1)) continue;
      Quadric q = q0;
      q += m_.property(quadric_, v1);
      const Point& p1 = m_.point(v1);
      const double cost = std::max(0.0, q(p1)) + 1e-6 * (p1 - p0).sqrnorm();
      if (cost < best) {
        best = cost;
        bh = h;
      }
    }
    if (!bh.is_valid()) return;
    heap_.push_back({float(best), uint32_t(bh.idx()), m_.property(version_, v)});
    std::push_heap(heap_.begin(), heap_.end());
    // Stale entries pile up: drop them when they dominate.
    if (heap_.size() > next_compact_) {
      heap_.erase(std::remove_if(heap_.begin(), heap_.end(), [&](const Entry& x) { return !current(x); }),
                  heap_.end());
      std::make_heap(heap_.begin(), heap_.end());
      next_compact_ = std::max(2 * m_.n_vertices() + 1024, 2 * heap_.size());
    }
  }

  /// Topology and feature rules of OpenMesh's BaseDecimaterT::is_collapse_legal.
  bool legal(const CollapseInfo& ci) const {
    if (m_.status(ci.v0).locked()) return false;
    if (!m_.is_collapse_ok(ci.v0v1)) return false;
    if (ci.vl.is_valid() && ci.vr.is_valid() && m_.find_halfedge(ci.vl, ci.vr).is_valid() &&
        m_.valence(ci.vl) == 3 && m_.valence(ci.vr) == 3)
      return false;
    if (m_.status(ci.v0).feature() && !m_.status(m_.edge_handle(ci.v0v1)).feature()) return false;
    if (m_.is_boundary(ci.v0)) {
      if (!m_.is_boundary(ci.v1)) return false;
      if (ci.vl.is_valid() && ci.vr.is_valid()) return false;
    }
    if (m_.cw_rotated_halfedge_handle(m_.cw_rotated_halfedge_handle(ci.v0v1)) == ci.v0v1) return false;
    return true;
  }

  /// The hard bounds, on the faces around v0 as they would be with v0 moved to p1.
  bool bounds_ok(const CollapseInfo& ci) {
    old_.clear();
    new_.clear();
    kept_.clear();
    double old_cos = -1;
    for (auto f : m_.vf_range(ci.v0)) {
      Point a, b, c;
      face_points(m_, f, a, b, c);
      old_.push_back({a, b, c});
      old_cos = std::max(old_cos, max_angle_cos(a, b, c));
      if (f == ci.fl || f == ci.fr) continue;
      kept_.push_back(f);
    }
    // faces after the collapse: v0's position replaced by p1
    new_vh_.clear();
    for (FH f : kept_) {
      std::array<Point, 3> t;
      std::array<VH, 3> tv;
      int k = 0;
      for (auto v : m_.fv_range(f)) {
        tv[k] = v == ci.v0 ? ci.v1 : v;
        t[k++] = v == ci.v0 ? ci.p1 : m_.point(v);
      }
      new_.push_back(t);
      new_vh_.push_back(tv);
    }
    // orientation: no face normal turns by more than max_normal_change
    for (std::size_t i = 0; i < kept_.size(); ++i) {
      Point n = (new_[i][1] - new_[i][0]) % (new_[i][2] - new_[i][0]);
      const double len = n.norm();
      if (len <= 0) return false;
      if ((m_.normal(kept_[i]) | n) < cos_normal_ * len) return false;
    }
    // triangle quality
    if (cos_angle_ < 1) {
      const double limit = std::max(cos_angle_, old_cos);
      for (const auto& t : new_)
        if (max_angle_cos(t[0], t[1], t[2]) > limit + 1e-12) return false;
    }
    // dense -> simplified: every carried point and p0 within tol of a new face (the point's own
    // face first: it usually still holds it)
    // Each point's squared distance (to the first new face within the bound, an upper bound of
    // its distance to the new surface) is summed: the RMS over the points of the ring is bounded
    // too, so the RMS over all dense vertices is.
    double sum2 = 0;
    std::size_t count = 0;
    auto near_new = [&](const Point& q, std::size_t first) {
      ++count;
      if (first < new_.size()) {
        const double d = dist2_point_triangle(q, new_[first][0], new_[first][1], new_[first][2]);
        if (d <= tol2_) {
          sum2 += d;
          return true;
        }
      }
      for (std::size_t i = 0; i < new_.size(); ++i) {
        if (i == first) continue;
        const double d = dist2_point_triangle(q, new_[i][0], new_[i][1], new_[i][2]);
        if (d <= tol2_) {
          sum2 += d;
          return true;
        }
      }
      return false;
    };
    // The sum only grows: once it exceeds the RMS budget of all the ring's points, the candidate
    // is refused without measuring the rest (the RMS bound refuses most candidates late in a run).
    std::size_t n_points = 1;
    for (auto f : m_.vf_range(ci.v0)) n_points += m_.property(points_, f).size();
    const double budget = rms2_ * double(n_points);
    if (!near_new(ci.p0, 0)) return false;
    {
      std::size_t i = 0;
      for (auto f : m_.vf_range(ci.v0)) {
        const std::size_t first = (f == ci.fl || f == ci.fr) ? new_.size() : i;
        for (const Point& q : m_.property(points_, f))
          if (!near_new(q, first) || sum2 > budget) return false;
        if (!(f == ci.fl || f == ci.fr)) ++i;
      }
    }
    if (sum2 > rms2_ * double(count)) return false;
    // simplified -> current surface: the centroid and edge midpoints of every new face within
    // half the bound of the faces they replace (no face spans a gap, a notch or a fold). Half,
    // because the current surface itself is only near the dense one: the steps add up.
    for (const auto& t : new_) {
      const Point probes[4] = {(t[0] + t[1] + t[2]) / 3.0, (t[0] + t[1]) * 0.5, (t[1] + t[2]) * 0.5,
                               (t[2] + t[0]) * 0.5};
      for (const Point& q : probes) {
        bool ok = false;
        for (const auto& o : old_)
          if (dist2_point_triangle(q, o[0], o[1], o[2]) <= 0.25 * tol2_) {
            ok = true;
            break;
          }
        if (!ok) return false;
      }
    }
    // no new face crosses the rest of the surface (checked last: it is the dearest test)
    if (grid_ && crosses_other_faces(ci)) return false;
    return true;
  }

  void collapse(const CollapseInfo& ci) {
    // carried points of the faces around v0 (and p0) go to the nearest face around v1 afterwards
    tmp_.clear();
    for (auto f : m_.vf_range(ci.v0)) {
      Points& p = m_.property(points_, f);
      tmp_.insert(tmp_.end(), p.begin(), p.end());
      Points().swap(p);
    }
    tmp_.push_back(ci.p0);
    m_.property(quadric_, ci.v1) += m_.property(quadric_, ci.v0);
    if (grid_) {  // the two faces of the edge go; the kept ones move (kept_ is from bounds_ok(ci))
      if (ci.fl.is_valid()) grid_->remove(uint32_t(ci.fl.idx()));
      if (ci.fr.is_valid()) grid_->remove(uint32_t(ci.fr.idx()));
      for (FH f : kept_) grid_->remove(uint32_t(f.idx()));
    }
    m_.collapse(ci.v0v1);
    if (grid_)
      for (FH f : kept_) grid_insert(f);
    faces_.clear();
    tri_.clear();
    for (auto f : m_.vf_range(ci.v1)) {
      m_.set_normal(f, m_.calc_face_normal(f));
      faces_.push_back(f);
      Point a, b, c;
      face_points(m_, f, a, b, c);
      tri_.push_back({a, b, c});
    }
    if (!faces_.empty())
      for (const Point& q : tmp_) {
        double best = INFINITY;
        std::size_t bi = 0;
        for (std::size_t i = 0; i < tri_.size(); ++i) {
          const double d = dist2_point_triangle(q, tri_[i][0], tri_[i][1], tri_[i][2]);
          if (d < best) {
            best = d;
            bi = i;
          }
        }
        m_.property(points_, faces_[bi]).push_back(q);
      }
    // every vertex whose faces changed gets a new version and a fresh candidate
    ++m_.property(version_, ci.v1);
    for (auto v : m_.vv_range(ci.v1)) ++m_.property(version_, v);
    push_vertex(ci.v1);
    for (auto v : m_.vv_range(ci.v1)) push_vertex(v);
  }

  Mesh& m_;
  const SimplifyParams& p_;
  double tol_, tol2_, rms2_ = 0, cos_normal_, cos_angle_;
  OpenMesh::FPropHandleT<Points> points_;
  OpenMesh::VPropHandleT<Quadric> quadric_;
  OpenMesh::VPropHandleT<uint32_t> version_;
  OpenMesh::HPropHandleT<uint32_t> fail0_, fail1_;  // versions + 1 of v0, v1 when h was refused
  std::vector<Entry> heap_;
  std::size_t next_compact_ = SIZE_MAX;
 public:
  std::size_t n_pop_ = 0, n_cur_ = 0, n_col_ = 0;
 private:
  std::vector<std::array<Point, 3>> old_, new_, tri_;
  std::vector<std::array<VH, 3>> new_vh_;
  std::vector<FH> kept_, faces_;
  std::vector<std::array<int, 2>> shared_;
  std::unique_ptr<simplify_detail::FaceGrid> grid_;
  Points tmp_;
};

/// Marks edges whose dihedral angle exceeds `angle_deg` (and their vertices) as features, so
/// a crease vertex moves only along the crease. Returns the number of edges.
std::size_t mark_creases(Mesh& m, double angle_deg) {
  if (angle_deg >= 180) return 0;
  const double cos_max = std::cos(angle_deg * M_PI / 180.0);
  std::size_t n = 0;
  for (auto e : m.edges()) {
    if (m.is_boundary(e)) continue;
    const Point n0 = m.calc_face_normal(m.face_handle(m.halfedge_handle(e, 0)));
    const Point n1 = m.calc_face_normal(m.face_handle(m.halfedge_handle(e, 1)));
    if ((n0 | n1) < cos_max) {
      m.status(e).set_feature(true);
      m.status(m.to_vertex_handle(m.halfedge_handle(e, 0))).set_feature(true);
      m.status(m.to_vertex_handle(m.halfedge_handle(e, 1))).set_feature(true);
      ++n;
    }
  }
  return n;
}

/// One decimation pass over `m` (status properties requested; locked vertices never move).
/// `seed` (per face, may be empty) gives the dense points already carried by each face.
/// Afterwards `carried` holds the carried points of each remaining face (after garbage
/// collection, in face order).
void decimate(Mesh& m, const SimplifyParams& p, double tol, std::vector<Points>* seed, std::vector<Points>& carried) {
  OpenMesh::FPropHandleT<uint32_t> order;
  std::vector<Points> kept;
  {
    LazyDecimater dec(m, p, tol);
    if (seed) {
      std::size_t i = 0;
      for (auto f : m.faces()) dec.points(f) = std::move((*seed)[i++]);
      std::vector<Points>().swap(*seed);
    }
    dec.run();
    if (std::getenv("OWT_SIMPLIFY_STATS"))
      std::fprintf(stderr, "pops %zu current %zu collapses %zu\n", dec.n_pop_, dec.n_cur_, dec.n_col_);
    // Garbage collection renumbers faces: take the carried points out in the new order
    // through a face property that moves with the faces.
    m.add_property(order);
    kept.reserve(m.n_faces());
    for (auto f : m.faces()) {
      m.property(order, f) = uint32_t(kept.size());
      kept.push_back(std::move(dec.points(f)));
    }
  }
  m.garbage_collection();
  carried.assign(m.n_faces(), Points());
  for (auto f : m.faces()) carried[f.idx()] = std::move(kept[m.property(order, f)]);
  m.remove_property(order);
}

void request_status(Mesh& m) {
  m.request_vertex_status();
  m.request_edge_status();
  m.request_face_status();
  m.request_face_normals();
  m.update_face_normals();
}

void check_params(const SimplifyParams& p) {
  if (!(p.max_error >= 0) || !std::isfinite(p.max_error)) throw UsageError("simplify: max_error must be >= 0");
  if (p.max_error == 0 && !(p.voxel_size > 0)) throw UsageError("simplify: voxel_size must be > 0");
  if (!(p.min_angle_deg >= 0 && p.min_angle_deg < 60)) throw UsageError("simplify: min_angle_deg must be in [0, 60)");
  if (!(p.max_normal_change_deg > 0 && p.max_normal_change_deg <= 180))
    throw UsageError("simplify: max_normal_change_deg must be in (0, 180]");
  if (!(p.crease_angle_deg > 0 && p.crease_angle_deg <= 180))
    throw UsageError("simplify: crease_angle_deg must be in (0, 180]");
  if (p.threads < 0) throw UsageError("simplify: threads must be >= 0");
  if (p.block_faces < 1000) throw UsageError("simplify: block_faces must be >= 1000");
}


// --- the steps of simplify() (docs/simplify.md, "Algorithm") --------------------------------

/// Requests the status and face normals of `m` and marks its creases; returns the number of
/// crease edges.
std::size_t prepare(Mesh& m, double crease_angle_deg) {
  request_status(m);
  return mark_creases(m, crease_angle_deg);
}

/// Side of the square XY block grid: 1 (no blocks) on one thread or up to `block_faces` faces;
/// else about `block_faces` faces per block and at least one block per thread.
int block_grid_side(std::size_t faces, int threads, std::size_t block_faces) {
  std::size_t want = threads > 1 ? (faces + block_faces - 1) / block_faces : 1;
  if (want > 1) want = std::max<std::size_t>(want, std::size_t(threads));
  return want > 1 ? int(std::ceil(std::sqrt(double(want)))) : 1;
}

/// The whole mesh in one block: a pass, then a second one with fresh quadrics (from the
/// simplified faces) and no remembered refusals, as the block scheme's final pass has (the
/// greedy order of the first pass leaves collapses that are legal now).
void simplify_in_one_block(Mesh& work, const SimplifyParams& params, double tol, std::vector<Points>& carried) {
  decimate(work, params, tol, nullptr, carried);
  std::vector<Points> seed = std::move(carried);
  decimate(work, params, tol, &seed, carried);
}

/// Faces of each cell of a side × side XY grid over the mesh's box, by face centroid.
struct BlockGrid {
  std::vector<uint32_t> face_block;                // per face: its block
  std::vector<std::vector<uint32_t>> block_faces;  // per block: its faces
};

BlockGrid cut_into_blocks(const Mesh& dense, int side) {
  double xmin = INFINITY, ymin = INFINITY, xmax = -INFINITY, ymax = -INFINITY;
  for (auto v : dense.vertices()) {
    const Point& q = dense.point(v);
    xmin = std::min(xmin, q[0]);
    xmax = std::max(xmax, q[0]);
    ymin = std::min(ymin, q[1]);
    ymax = std::max(ymax, q[1]);
  }
  const double cw = std::max((xmax - xmin) / side, 1e-9), ch = std::max((ymax - ymin) / side, 1e-9);
  BlockGrid g;
  g.face_block.resize(dense.n_faces());
  g.block_faces.resize(std::size_t(side) * side);
  for (auto f : dense.faces()) {
    Point a, b, c;
    face_points(dense, f, a, b, c);
    const Point centroid = (a + b + c) / 3.0;
    const int bx = std::clamp(int((centroid[0] - xmin) / cw), 0, side - 1);
    const int by = std::clamp(int((centroid[1] - ymin) / ch), 0, side - 1);
    g.face_block[f.idx()] = uint32_t(by * side + bx);
    g.block_faces[g.face_block[f.idx()]].push_back(uint32_t(f.idx()));
  }
  return g;
}

/// Per dense vertex: the block of its faces, or kBorder when its faces are in more than one.
constexpr uint32_t kBorder = UINT32_MAX;

std::vector<uint32_t> vertex_blocks(const Mesh& dense, const std::vector<uint32_t>& face_block) {
  constexpr uint32_t kUnset = kBorder - 1;
  std::vector<uint32_t> vblock(dense.n_vertices(), kUnset);
  for (auto f : dense.faces())
    for (auto v : dense.fv_range(f)) {
      uint32_t& b = vblock[v.idx()];
      if (b == kUnset)
        b = face_block[f.idx()];
      else if (b != face_block[f.idx()])
        b = kBorder;
    }
  return vblock;
}

/// One simplified block, indexed for stitching.
struct BlockOut {
  std::vector<Point> new_points;              // vertices not on a block border
  std::vector<std::array<int64_t, 3>> faces;  // >= 0: dense vertex index; < 0: -1 - new index
  std::vector<Points> carried;
  std::size_t creases = 0;
};

/// The faces `fl` of `dense` simplified on their own, border vertices (vblock kBorder) locked.
/// A block OpenMesh cannot hold on its own comes back as it is (for the final pass).
BlockOut simplify_block(const Mesh& dense, const std::vector<uint32_t>& fl, const std::vector<uint32_t>& vblock,
                        const SimplifyParams& params, double tol) {
  BlockOut o;
  Mesh m;
  OpenMesh::VPropHandleT<int64_t> gid;
  m.add_property(gid);
  std::unordered_map<uint32_t, Mesh::VertexHandle> vmap;
  vmap.reserve(fl.size());
  bool ok = true;
  for (uint32_t fi : fl) {
    Mesh::VertexHandle fvh[3];
    int k = 0;
    for (auto v : dense.fv_range(Mesh::FaceHandle(int(fi)))) {
      auto it = vmap.find(uint32_t(v.idx()));
      if (it == vmap.end()) {
        it = vmap.emplace(uint32_t(v.idx()), m.add_vertex(dense.point(v))).first;
        m.property(gid, it->second) = v.idx();
      }
      fvh[k++] = it->second;
    }
    if (!m.add_face(fvh[0], fvh[1], fvh[2]).is_valid()) {
      ok = false;
      break;
    }
  }
  if (!ok) {
    for (uint32_t fi : fl) {
      std::array<int64_t, 3> t{};
      int k = 0;
      for (auto v : dense.fv_range(Mesh::FaceHandle(int(fi)))) t[k++] = v.idx();
      o.faces.push_back(t);
    }
    o.carried.assign(fl.size(), Points());
    return o;
  }
  request_status(m);
  for (auto v : m.vertices())
    if (vblock[m.property(gid, v)] == kBorder) m.status(v).set_locked(true);
  o.creases = mark_creases(m, params.crease_angle_deg);
  decimate(m, params, tol, nullptr, o.carried);
  std::vector<int64_t> idx(m.n_vertices());
  for (auto v : m.vertices()) {
    if (m.status(v).locked()) {
      idx[v.idx()] = m.property(gid, v);
    } else {
      idx[v.idx()] = -1 - int64_t(o.new_points.size());
      o.new_points.push_back(m.point(v));
    }
  }
  for (auto f : m.faces()) {
    std::array<int64_t, 3> t{};
    int k = 0;
    for (auto v : m.fv_range(f)) t[k++] = idx[v.idx()];
    o.faces.push_back(t);
  }
  return o;
}

/// The blocks joined into one soup: border vertices shared by their dense index, block
/// vertices appended. `seed` gets the carried points per joined face; `outs` is emptied.
/// Adds the blocks' crease counts to `creases`.
TriangleSoup stitch_blocks(const Mesh& dense, std::vector<BlockOut>& outs, std::vector<Points>& seed,
                           std::size_t& creases) {
  TriangleSoup joined;
  std::vector<int64_t> border_id(dense.n_vertices(), -1);
  std::size_t total_faces = 0;
  for (const BlockOut& o : outs) total_faces += o.faces.size();
  joined.triangles.reserve(total_faces);
  seed.reserve(total_faces);
  for (BlockOut& o : outs) {
    creases += o.creases;
    const std::size_t base = joined.positions.size();
    for (const Point& q : o.new_points) joined.positions.push_back({q[0], q[1], q[2]});
    for (std::size_t i = 0; i < o.faces.size(); ++i) {
      Tri t{};
      for (int k = 0; k < 3; ++k) {
        const int64_t g = o.faces[i][k];
        if (g < 0) {
          t[k] = uint32_t(base + std::size_t(-1 - g));
        } else {
          if (border_id[g] < 0) {
            border_id[g] = int64_t(joined.positions.size());
            const Point& q = dense.point(Mesh::VertexHandle(int(g)));
            joined.positions.push_back({q[0], q[1], q[2]});
          }
          t[k] = uint32_t(border_id[g]);
        }
      }
      joined.triangles.push_back(t);
      seed.push_back(std::move(o.carried[i]));
    }
    o = BlockOut();
  }
  return joined;
}

}  // namespace

double min_triangle_angle_deg(const Vec3& a, const Vec3& b, const Vec3& c) {
  return min_angle_deg(Point(a.x, a.y, a.z), Point(b.x, b.y, b.z), Point(c.x, c.y, c.z));
}

SimplifyResult simplify(const TriangleSoup& dense, const SimplifyParams& params) {
  check_params(params);
  return simplify(mesh_from_soup(dense), params);
}

SimplifyResult simplify(const SurfaceMesh& dense, const SimplifyParams& params) {
  check_params(params);
  SimplifyResult r;
  r.max_error = params.max_error > 0 ? params.max_error : 0.5 * params.voxel_size;
  r.faces_before = dense.n_faces();
  r.vertices_before = dense.n_vertices();
  if (dense.n_faces() == 0) return r;
  const int threads = params.threads > 0 ? params.threads : tbb::this_task_arena::max_concurrency();
  const int side = block_grid_side(dense.n_faces(), threads, params.block_faces);
  std::vector<Points> carried;
  Mesh work;
  if (side == 1) {
    work = dense;
    r.crease_edges = prepare(work, params.crease_angle_deg);
    r.seconds_blocks = 0;
    const auto t0 = Clock::now();
    simplify_in_one_block(work, params, r.max_error, carried);
    r.seconds_final = seconds_since(t0);
  } else {
    // First pass: each block on its own, its border vertices (shared with another block) locked.
    auto t0 = Clock::now();
    const BlockGrid grid = cut_into_blocks(dense, side);
    const std::vector<uint32_t> vblock = vertex_blocks(dense, grid.face_block);
    const std::size_t nb = grid.block_faces.size();
    std::vector<BlockOut> outs(nb);
    tbb::task_arena arena(threads);
    arena.execute([&] {
      tbb::parallel_for(std::size_t(0), nb, std::size_t(1), [&](std::size_t b) {
        if (!grid.block_faces[b].empty()) outs[b] = simplify_block(dense, grid.block_faces[b], vblock, params, r.max_error);
      });
    });
    r.seconds_blocks = seconds_since(t0);
    r.blocks = nb;
    // Stitch, then a second pass over the whole (already small) mesh: nothing locked, the first
    // pass's removed vertices still carried, so the bound holds for both passes together.
    t0 = Clock::now();
    std::vector<Points> seed;
    work = mesh_from_soup(stitch_blocks(dense, outs, seed, r.crease_edges));
    prepare(work, params.crease_angle_deg);
    decimate(work, params, r.max_error, &seed, carried);
    r.seconds_final = seconds_since(t0);
  }
  r.mesh = std::move(work);
  r.faces_after = r.mesh.n_faces();
  r.vertices_after = r.mesh.n_vertices();
  return r;
}

}  // namespace owt
