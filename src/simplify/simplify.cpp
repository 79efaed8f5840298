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
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <queue>
#include <unordered_map>
#include <unordered_set>

namespace owt {

namespace {

using Mesh = SurfaceMesh;
using Point = Mesh::Point;
using Points = std::vector<Point>;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

/// Positions are compared at 1/kQuantaPerBound of the bound: the keys that put faces, face
/// corners and equal-cost collapses in an order fixed by the geometry (docs/simplify.md, Blocks).
constexpr double kQuantaPerBound = 32;

std::array<int64_t, 3> quantised(double x, double y, double z, double quantum) {
  return {int64_t(std::floor(x / quantum)), int64_t(std::floor(y / quantum)), int64_t(std::floor(z / quantum))};
}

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
    m_.add_property(ring_version_);
    m_.add_property(fail0_);
    m_.add_property(fail1_);
    m_.add_property(fail_nonlocal_);
    m_.add_property(face_sum2_);
  }
  ~LazyDecimater() {
    m_.remove_property(points_);
    m_.remove_property(quadric_);
    m_.remove_property(version_);
    m_.remove_property(ring_version_);
    m_.remove_property(fail0_);
    m_.remove_property(fail1_);
    m_.remove_property(fail_nonlocal_);
    m_.remove_property(face_sum2_);
  }
  Points& points(FH f) { return m_.property(points_, f); }

  void run() {
    for (auto v : m_.vertices()) {
      m_.property(quadric_, v).clear();
      m_.property(version_, v) = 0;
      m_.property(ring_version_, v) = 0;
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
    for (auto h : m_.halfedges()) {
      m_.property(fail0_, h) = m_.property(fail1_, h) = 0;
      m_.property(fail_nonlocal_, h) = false;
    }
    // Per-block RMS bound (rms_per_block): the squared distances of all the dense points the
    // block represents (carried points and the vertices that may still move) sum to at most
    // rms2_ per point, or to what they summed to when the block started (a later pass's block
    // may start above it; then no collapse may add to it).
    block_rms_ = p_.rms_per_block;
    if (block_rms_) {
      std::size_t represented = 0;
      block_sum_ = 0;
      for (auto f : m_.faces()) {
        Point a, b, c;
        face_points(m_, f, a, b, c);
        double s2 = 0;
        for (const Point& q : m_.property(points_, f)) s2 += dist2_point_triangle(q, a, b, c);
        m_.property(face_sum2_, f) = s2;
        block_sum_ += s2;
        represented += m_.property(points_, f).size();
      }
      for (auto v : m_.vertices())
        if (!m_.status(v).locked()) ++represented;
      block_cap_ = std::max(rms2_ * double(represented), block_sum_);
    }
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
      const bool topology_ok = legal(ci);
      if (!topology_ok) refuse(kTopology);
      if (topology_ok && bounds_ok(ci)) {
        collapse(ci);
        ++n_col_;
      } else {  // remember the refusal until either end changes, and offer v0's next candidate
        const bool nonlocal = nonlocal_refusal_;
        const auto& stamp = nonlocal ? version_ : ring_version_;
        m_.property(fail0_, h) = m_.property(stamp, ci.v0) + 1;
        m_.property(fail1_, h) = m_.property(stamp, ci.v1) + 1;
        m_.property(fail_nonlocal_, h) = nonlocal;
        push_vertex(ci.v0);
      }
    }
  }

 private:
  /// The cheapest candidate of one vertex: halfedge h (v0 -> v1) at v0's version.
  /// Equal costs (flat regions give many zeros) are ordered by `key`, a function of v0's
  /// position alone, so the order of collapses follows the geometry, not the vertex numbering.
  struct Entry {
    float cost;
    uint32_t h, ver0;
    uint64_t key;
    bool operator<(const Entry& o) const { return cost > o.cost || (cost == o.cost && key > o.key); }  // min-heap
  };

  /// v's quantised position packed in 21 bits per axis (wrapping every 2^21 steps).
  uint64_t position_key(VH v) const {
    const Point& p = m_.point(v);
    const std::array<int64_t, 3> k = quantised(p[0], p[1], p[2], tol_ / kQuantaPerBound);
    auto axis = [](int64_t x) { return uint64_t(x) & ((uint64_t(1) << 21) - 1); };
    return (axis(k[0]) << 42) | (axis(k[1]) << 21) | axis(k[2]);
  }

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

  /// Whether h was refused and nothing its verdict depends on has changed since. Every test but
  /// two reads only v0's faces (their corners and carried points) and the links of v0 and v1,
  /// so those refusals hold until the ring version of either end changes. The self-intersection
  /// test reads faces outside the ring and the valence rule of legal() the valences of vl and
  /// vr: those refusals hold until either end's version (any change next to it) changes. With
  /// rms_per_block the RMS test also reads the block's sum, which grows as collapses go on
  /// (points rarely find nearer faces): its refusals are kept like the ring ones, which at worst
  /// leaves a collapse untried, never a bound broken.
  bool refused(HH h, VH v0, VH v1) const {
    const auto& stamp = m_.property(fail_nonlocal_, h) ? version_ : ring_version_;
    return m_.property(fail0_, h) == m_.property(stamp, v0) + 1 && m_.property(fail1_, h) == m_.property(stamp, v1) + 1;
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
    heap_.push_back({float(best), uint32_t(bh.idx()), m_.property(version_, v), position_key(v)});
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
  bool legal(const CollapseInfo& ci) {
    nonlocal_refusal_ = false;
    if (m_.status(ci.v0).locked()) return false;
    if (!m_.is_collapse_ok(ci.v0v1)) return false;
    if (ci.vl.is_valid() && ci.vr.is_valid() && m_.find_halfedge(ci.vl, ci.vr).is_valid() &&
        m_.valence(ci.vl) == 3 && m_.valence(ci.vr) == 3) {
      nonlocal_refusal_ = true;
      return false;
    }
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
    nonlocal_refusal_ = false;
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
      if ((m_.normal(kept_[i]) | n) < cos_normal_ * len) return refuse(kNormal);
    }
    // triangle quality
    if (cos_angle_ < 1) {
      const double limit = std::max(cos_angle_, old_cos);
      for (const auto& t : new_)
        if (max_angle_cos(t[0], t[1], t[2]) > limit + 1e-12) return refuse(kAngle);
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
    // The sum only grows: once it exceeds the RMS budget of all the ring's points (per ring) or
    // what the block has left with the ring's present sum given back (per block), the candidate
    // is refused without measuring the rest (the RMS bound refuses most candidates late in a run).
    std::size_t n_points = 1;
    double ring_sum = 0;
    for (auto f : m_.vf_range(ci.v0)) {
      n_points += m_.property(points_, f).size();
      ring_sum += m_.property(face_sum2_, f);
    }
    const double budget = block_rms_ ? block_cap_ - (block_sum_ - ring_sum) : rms2_ * double(n_points);
    if (!near_new(ci.p0, 0)) return refuse(kDistance);
    {
      std::size_t i = 0;
      for (auto f : m_.vf_range(ci.v0)) {
        const std::size_t first = (f == ci.fl || f == ci.fr) ? new_.size() : i;
        for (const Point& q : m_.property(points_, f)) {
          if (!near_new(q, first)) return refuse(kDistance);
          if (sum2 > budget) return refuse(kRms);
        }
        if (!(f == ci.fl || f == ci.fr)) ++i;
      }
    }
    if (!block_rms_ && sum2 > rms2_ * double(count)) return refuse(kRms);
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
        if (!ok) return refuse(kProbes);
      }
    }
    // no new face crosses the rest of the surface (checked last: it is the dearest test)
    if (grid_ && crosses_other_faces(ci)) {
      nonlocal_refusal_ = true;
      return refuse(kCrossing);
    }
    return true;
  }

  void collapse(const CollapseInfo& ci) {
    // carried points of the faces around v0 (and p0) go to the nearest face around v1 afterwards
    tmp_.clear();
    for (auto f : m_.vf_range(ci.v0)) {
      Points& p = m_.property(points_, f);
      tmp_.insert(tmp_.end(), p.begin(), p.end());
      Points().swap(p);
      block_sum_ -= m_.property(face_sum2_, f);
      m_.property(face_sum2_, f) = 0;
    }
    tmp_.push_back(ci.p0);
    ring0_.clear();
    for (auto v : m_.vv_range(ci.v0)) ring0_.push_back(v);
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
    received_.assign(faces_.size(), 0);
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
        m_.property(face_sum2_, faces_[bi]) += best;
        block_sum_ += best;
        received_[bi] = 1;
      }
    // Ring versions: v1 and v0's old neighbours have new faces or links; the corners of a face
    // that received points have new carried points. Nothing else around v1 changed.
    m_.property(ring_version_, ci.v1) = ++clock_;
    for (VH v : ring0_) m_.property(ring_version_, v) = ++clock_;
    for (std::size_t i = 0; i < faces_.size(); ++i)
      if (received_[i])
        for (auto v : m_.fv_range(faces_[i])) m_.property(ring_version_, v) = ++clock_;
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
  /// Counts the changes around a vertex (its candidates' costs and crossings may change). A
  /// collapse hands v0's halfedges to v1, so a stale entry can match v1's count by chance: one
  /// extra check of a candidate, never a broken bound.
  OpenMesh::VPropHandleT<uint32_t> version_;
  /// Set from clock_ when a vertex's faces, carried points or link change (see refused()). One
  /// clock for all vertices: a refusal stored on a halfedge that a collapse hands to v1 never
  /// matches v1's stamp by chance (else that candidate would not be checked again).
  OpenMesh::VPropHandleT<uint32_t> ring_version_;
  OpenMesh::HPropHandleT<uint32_t> fail0_, fail1_;  // stamps + 1 of v0, v1 when h was refused
  OpenMesh::HPropHandleT<bool> fail_nonlocal_;      // refused by a test that reads beyond the ring
  uint32_t clock_ = 0;                              // the stamps of ring_version_
  OpenMesh::FPropHandleT<double> face_sum2_;  // squared distances of a face's points to it
  double block_sum_ = 0, block_cap_ = 0;       // their sum over the block, and its bound
  bool block_rms_ = false;                     // SimplifyParams::rms_per_block
  bool nonlocal_refusal_ = false;                   // why the last legal() / bounds_ok() refused
  std::vector<Entry> heap_;
  std::size_t next_compact_ = SIZE_MAX;
 public:
  std::size_t n_pop_ = 0, n_cur_ = 0, n_col_ = 0;
  /// The tests that refuse a candidate, in the order they run (OWT_SIMPLIFY_STATS counts them).
  enum Test { kTopology, kNormal, kAngle, kDistance, kRms, kProbes, kCrossing, kTests };
  std::size_t refused_by_[kTests] = {0};
  /// Counts a refusal by `test`; false, for `return refuse(...)`.
  bool refuse(Test test) {
    ++refused_by_[test];
    return false;
  }
 private:
  std::vector<std::array<Point, 3>> old_, new_, tri_;
  std::vector<std::array<VH, 3>> new_vh_;
  std::vector<FH> kept_, faces_;
  std::vector<VH> ring0_;
  std::vector<char> received_;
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
      std::fprintf(stderr,
                   "pops %zu current %zu collapses %zu refused: topology %zu normal %zu angle %zu distance %zu "
                   "rms %zu probes %zu crossing %zu\n",
                   dec.n_pop_, dec.n_cur_, dec.n_col_, dec.refused_by_[dec.kTopology],
                   dec.refused_by_[dec.kNormal], dec.refused_by_[dec.kAngle], dec.refused_by_[dec.kDistance],
                   dec.refused_by_[dec.kRms], dec.refused_by_[dec.kProbes], dec.refused_by_[dec.kCrossing]);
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
  if (!(p.block_size >= 0) || !std::isfinite(p.block_size)) throw UsageError("simplify: block_size must be >= 0");
  if (p.block_size == 0 && !(p.voxel_size > 0)) throw UsageError("simplify: voxel_size must be > 0");
}


// --- the steps of simplify() (docs/simplify.md, "Algorithm") --------------------------------

/// Faces of each block of a square XY grid of cell `size` whose lines lie at `offset` + multiples
/// of `size` in the mesh's own frame (by face centroid). Blocks are numbered in (y, x) order of
/// their cells; each block's faces are sorted by their centroids (quantised to `quantum`), so a
/// block's decimation depends only on the geometry inside it, not on the face order of the
/// input or on the extent of the mesh around it.
struct BlockGrid {
  std::vector<uint32_t> face_block;                // per face: its block
  std::vector<std::vector<uint32_t>> block_faces;  // per block: its faces, in canonical order
};

BlockGrid cut_into_blocks(const TriangleSoup& dense, double size, double offset, double quantum) {
  const std::size_t nf = dense.num_faces();
  auto centroid = [&](std::size_t f) { return (dense.corner(f, 0) + dense.corner(f, 1) + dense.corner(f, 2)) / 3.0; };
  auto cell_of = [&](const Vec3& c) {
    const int64_t bx = int64_t(std::floor((c.x - offset) / size)), by = int64_t(std::floor((c.y - offset) / size));
    return (uint64_t(by + (int64_t(1) << 31)) << 32) | uint64_t(bx + (int64_t(1) << 31));
  };
  // Blocks numbered in (y, x) order of their cells; consecutive faces mostly share a cell.
  std::vector<uint64_t> cells;
  {
    std::unordered_set<uint64_t> seen;
    uint64_t last = 0;
    for (std::size_t f = 0; f < nf; ++f) {
      const uint64_t k = cell_of(centroid(f));
      if (f == 0 || k != last) seen.insert(k);
      last = k;
    }
    cells.assign(seen.begin(), seen.end());
    std::sort(cells.begin(), cells.end());
  }
  std::unordered_map<uint64_t, uint32_t> index;
  for (std::size_t b = 0; b < cells.size(); ++b) index.emplace(cells[b], uint32_t(b));
  BlockGrid g;
  g.face_block.resize(nf);
  std::vector<std::size_t> count(cells.size(), 0);
  {
    uint64_t last = 0;
    uint32_t last_block = 0;
    for (std::size_t f = 0; f < nf; ++f) {
      const uint64_t k = cell_of(centroid(f));
      if (f == 0 || k != last) last_block = index.at(k);
      last = k;
      g.face_block[f] = last_block;
      ++count[last_block];
    }
  }
  g.block_faces.resize(cells.size());
  for (std::size_t b = 0; b < cells.size(); ++b) g.block_faces[b].reserve(count[b]);
  for (std::size_t f = 0; f < nf; ++f) g.block_faces[g.face_block[f]].push_back(uint32_t(f));
  // Within a block: faces by quantised centroid, then index (unique, so the order is fixed).
  tbb::parallel_for(std::size_t(0), cells.size(), std::size_t(1), [&](std::size_t b) {
    std::vector<std::pair<std::array<int64_t, 3>, uint32_t>> keyed(g.block_faces[b].size());
    for (std::size_t i = 0; i < keyed.size(); ++i) {
      const uint32_t f = g.block_faces[b][i];
      const Vec3 c = centroid(f);
      keyed[i] = {quantised(c.x, c.y, c.z, quantum), f};
    }
    std::sort(keyed.begin(), keyed.end());
    for (std::size_t i = 0; i < keyed.size(); ++i) g.block_faces[b][i] = keyed[i].second;
  });
  return g;
}

/// Per vertex: the block of its faces, or kBorder when its faces are in more than one.
constexpr uint32_t kBorder = UINT32_MAX;

std::vector<uint32_t> vertex_blocks(const TriangleSoup& dense, const std::vector<uint32_t>& face_block) {
  constexpr uint32_t kUnset = kBorder - 1;
  std::vector<uint32_t> vblock(dense.positions.size(), kUnset);
  for (std::size_t f = 0; f < dense.num_faces(); ++f)
    for (uint32_t v : dense.triangles[f]) {
      uint32_t& b = vblock[v];
      if (b == kUnset)
        b = face_block[f];
      else if (b != face_block[f])
        b = kBorder;
    }
  return vblock;
}

/// One simplified block, indexed for stitching.
struct BlockOut {
  std::vector<Point> new_points;              // vertices not on a block border
  std::vector<std::array<int64_t, 3>> faces;  // >= 0: input vertex index; < 0: -1 - new index
  std::vector<Points> carried;
  std::size_t creases = 0;
};

/// The block's faces as they are (input vertex indices), with their carried points.
BlockOut pass_through(const TriangleSoup& in, const std::vector<uint32_t>& fl, std::vector<Points>* seed) {
  BlockOut o;
  for (uint32_t fi : fl) {
    const Tri& t = in.triangles[fi];
    o.faces.push_back({t[0], t[1], t[2]});
    o.carried.push_back(seed ? std::move((*seed)[fi]) : Points());
  }
  return o;
}

/// The faces `fl` of `in` simplified on their own, border vertices (vblock kBorder) and, when
/// `movable` is given, the vertices it marks 0 locked; `seed` (per face of `in`, may be null)
/// gives the points the faces already carry (moved out). A block without a vertex that may
/// move, or one OpenMesh cannot hold on its own, comes back as it is.
BlockOut simplify_block(const TriangleSoup& in, const std::vector<uint32_t>& fl, const std::vector<uint32_t>& vblock,
                        const std::vector<char>* movable, std::vector<Points>* seed, const SimplifyParams& params,
                        double tol, double quantum) {
  auto may_move = [&](uint32_t v) { return vblock[v] != kBorder && (!movable || (*movable)[v]); };
  if (movable && std::none_of(fl.begin(), fl.end(), [&](uint32_t fi) {
        const Tri& t = in.triangles[fi];
        return may_move(t[0]) || may_move(t[1]) || may_move(t[2]);
      }))
    return pass_through(in, fl, seed);
  BlockOut o;
  // One mesh per thread, emptied for each block with its memory kept: building and freeing a
  // fresh mesh per block made the kernel zero new pages for every block.
  struct Scratch {
    Mesh m;
    OpenMesh::VPropHandleT<int64_t> gid;
    std::unordered_map<uint32_t, Mesh::VertexHandle> vmap;
    Scratch() { m.add_property(gid); }
  };
  thread_local Scratch scratch;
  Mesh& m = scratch.m;
  m.clean_keep_reservation();
  const OpenMesh::VPropHandleT<int64_t> gid = scratch.gid;
  auto& vmap = scratch.vmap;
  vmap.clear();
  vmap.reserve(fl.size());
  // Each face starts at its corner of smallest quantised position: with the canonical face
  // order, the halfedge mesh (and so every tie of the greedy order) follows the geometry.
  auto corner_key = [&](uint32_t v) {
    const Vec3& q = in.positions[v];
    return quantised(q.x, q.y, q.z, quantum);
  };
  bool ok = true;
  for (uint32_t fi : fl) {
    Tri t = in.triangles[fi];
    int first = 0;
    for (int k = 1; k < 3; ++k)
      if (corner_key(t[k]) < corner_key(t[first])) first = k;
    Mesh::VertexHandle fvh[3];
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = t[(first + k) % 3];
      auto it = vmap.find(v);
      if (it == vmap.end()) {
        const Vec3& q = in.positions[v];
        it = vmap.emplace(v, m.add_vertex(Point(q.x, q.y, q.z))).first;
        m.property(gid, it->second) = v;
      }
      fvh[k] = it->second;
    }
    if (!m.add_face(fvh[0], fvh[1], fvh[2]).is_valid()) {
      ok = false;
      break;
    }
  }
  if (!ok) return pass_through(in, fl, seed);
  request_status(m);
  for (auto v : m.vertices()) m.status(v).set_bits(0);
  for (auto e : m.edges()) m.status(e).set_bits(0);
  for (auto f : m.faces()) m.status(f).set_bits(0);
  for (auto v : m.vertices())
    if (!may_move(uint32_t(m.property(gid, v)))) m.status(v).set_locked(true);
  o.creases = mark_creases(m, params.crease_angle_deg);
  if (seed) {
    std::vector<Points> own(fl.size());  // faces were added in the order of fl
    for (std::size_t i = 0; i < fl.size(); ++i) own[i] = std::move((*seed)[fl[i]]);
    decimate(m, params, tol, &own, o.carried);
  } else {
    decimate(m, params, tol, nullptr, o.carried);
  }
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

/// The blocks joined into one soup: border vertices shared by their input index, block
/// vertices appended. `seed` gets the carried points per joined face, `from_border` whether
/// each joined vertex is an input border vertex (its input index in `border_of`); `outs` is
/// emptied. Adds the blocks' crease counts to `creases`.
TriangleSoup stitch_blocks(const TriangleSoup& in, std::vector<BlockOut>& outs, std::vector<Points>& seed,
                           std::vector<int64_t>& border_of, std::size_t& creases) {
  TriangleSoup joined;
  std::vector<int64_t> border_id(in.positions.size(), -1);
  std::size_t total_faces = 0;
  for (const BlockOut& o : outs) total_faces += o.faces.size();
  joined.triangles.reserve(total_faces);
  seed.clear();
  seed.reserve(total_faces);
  border_of.clear();
  for (BlockOut& o : outs) {
    creases += o.creases;
    const std::size_t base = joined.positions.size();
    for (const Point& q : o.new_points) joined.positions.push_back({q[0], q[1], q[2]});
    border_of.resize(joined.positions.size(), -1);
    for (std::size_t i = 0; i < o.faces.size(); ++i) {
      Tri t{};
      for (int k = 0; k < 3; ++k) {
        const int64_t g = o.faces[i][k];
        if (g < 0) {
          t[k] = uint32_t(base + std::size_t(-1 - g));
        } else {
          if (border_id[g] < 0) {
            border_id[g] = int64_t(joined.positions.size());
            joined.positions.push_back(in.positions[std::size_t(g)]);
            border_of.push_back(g);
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

/// One pass of the block scheme: `in` cut into blocks on the grid (size, offset), every block
/// decimated on its own (in parallel) with its border vertices (and those `movable` marks 0,
/// when given) locked, the blocks stitched. `seed` (per face of `in`, may be empty) in, the
/// carried points per face of the result out; per vertex of the result out: `kept_of`, its
/// index in `in` when it was kept by index (-1 for a vertex a block created), and `on_border`,
/// whether it is a vertex of `in` on a block border of this pass.
TriangleSoup block_pass(const TriangleSoup& in, std::vector<Points>& seed, double size, double offset,
                        const std::vector<char>* movable, const SimplifyParams& params, double tol, int threads,
                        std::vector<int64_t>& kept_of, std::vector<char>& on_border, std::size_t& blocks,
                        std::size_t& creases) {
  const double quantum = tol / kQuantaPerBound;
  tbb::task_arena arena(threads);
  BlockGrid grid;
  arena.execute([&] { grid = cut_into_blocks(in, size, offset, quantum); });
  const std::vector<uint32_t> vblock = vertex_blocks(in, grid.face_block);
  const std::size_t nb = grid.block_faces.size();
  blocks = nb;
  std::vector<BlockOut> outs(nb);
  std::vector<Points>* seeds = seed.empty() ? nullptr : &seed;
  arena.execute([&] {
    tbb::parallel_for(std::size_t(0), nb, std::size_t(1), [&](std::size_t b) {
      outs[b] = simplify_block(in, grid.block_faces[b], vblock, movable, seeds, params, tol, quantum);
    });
  });
  std::vector<Points> carried;
  TriangleSoup joined = stitch_blocks(in, outs, carried, kept_of, creases);
  seed = std::move(carried);
  on_border.assign(joined.positions.size(), 0);
  for (std::size_t j = 0; j < kept_of.size(); ++j)
    on_border[j] = kept_of[j] >= 0 && vblock[std::size_t(kept_of[j])] == kBorder;
  return joined;
}

/// The block scheme over an indexed, manifold soup (docs/simplify.md, "Blocks"): four block
/// passes on grids fixed in the mesh's frame, each parallel over its blocks with the block
/// borders locked. (1) offset 0 over the dense surface; (2) offset half a block, so that pass
/// 1's borders are inside its blocks; (3) offset 0 again over everything, now a few large
/// faces per block; (4) offset half a block, where only pass 3's border vertices may move.
/// Every vertex's fate depends only on the surface within a few blocks of it: neither the
/// thread count nor the extent of the input changes the result away from its edge.
void simplify_by_blocks(const TriangleSoup& dense, const SimplifyParams& params, int threads, SimplifyResult& r) {
  const double size = params.block_size > 0 ? params.block_size : 100.0 * params.voxel_size;
  const double tol = r.max_error;
  auto t0 = Clock::now();
  std::vector<Points> seed;
  std::vector<char> on_border;
  std::vector<int64_t> kept_of;
  std::size_t creases_later = 0, blocks_later = 0;
  TriangleSoup first =
      block_pass(dense, seed, size, 0.0, nullptr, params, tol, threads, kept_of, on_border, r.blocks, r.crease_edges);
  TriangleSoup second = block_pass(first, seed, size, 0.5 * size, nullptr, params, tol, threads, kept_of, on_border,
                                   blocks_later, creases_later);
  first = TriangleSoup();
  r.seconds_blocks = seconds_since(t0);
  t0 = Clock::now();
  TriangleSoup third = block_pass(second, seed, size, 0.0, nullptr, params, tol, threads, kept_of, on_border,
                                  blocks_later, creases_later);
  second = TriangleSoup();
  const std::vector<char> movable4 = on_border;  // pass 3's border vertices, per vertex of `third`
  TriangleSoup fourth = block_pass(third, seed, size, 0.5 * size, &movable4, params, tol, threads, kept_of, on_border,
                                   blocks_later, creases_later);
  third = TriangleSoup();
  seed = std::vector<Points>();
  r.mesh = mesh_from_soup(fourth);
  r.seconds_final = seconds_since(t0);
}

SimplifyResult start_result(std::size_t faces, std::size_t vertices, const SimplifyParams& params) {
  SimplifyResult r;
  r.max_error = params.max_error > 0 ? params.max_error : 0.5 * params.voxel_size;
  r.faces_before = faces;
  r.vertices_before = vertices;
  return r;
}

int thread_count(const SimplifyParams& params) {
  return params.threads > 0 ? params.threads : tbb::this_task_arena::max_concurrency();
}

void finish_result(SimplifyResult& r) {
  r.faces_after = r.mesh.n_faces();
  r.vertices_after = r.mesh.n_vertices();
}

}  // namespace

double min_triangle_angle_deg(const Vec3& a, const Vec3& b, const Vec3& c) {
  return min_angle_deg(Point(a.x, a.y, a.z), Point(b.x, b.y, b.z), Point(c.x, c.y, c.z));
}

SimplifyResult simplify(const TriangleSoup& dense, const SimplifyParams& params) {
  check_params(params);
  for (const Tri& t : dense.triangles)
    for (uint32_t v : t)
      if (v >= dense.positions.size()) throw InputError("mesh", "a face refers to a vertex that does not exist");
  SimplifyResult r = start_result(dense.num_faces(), dense.positions.size(), params);
  if (dense.num_faces() == 0) return r;
  simplify_by_blocks(dense, params, thread_count(params), r);
  finish_result(r);
  return r;
}

SimplifyResult simplify(const SurfaceMesh& dense, const SimplifyParams& params) {
  check_params(params);
  if (dense.n_faces() == 0) return start_result(0, dense.n_vertices(), params);
  return simplify(soup_from_mesh(dense), params);
}

}  // namespace owt
