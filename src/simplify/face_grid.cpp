/// Hash grid of face boxes and the triangle-triangle crossing test of the simplifier's
/// self-intersection bound (see face_grid.hpp).
#include "face_grid.hpp"

#include <algorithm>
#include <cmath>

namespace owt::simplify_detail {

namespace {

Vec sub(const Vec& a, const Vec& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }

/// Six times the signed volume of (a, b, c, d): > 0 when d is above the plane of a, b, c.
double orient(const Vec& a, const Vec& b, const Vec& c, const Vec& d) {
  const Vec u = sub(b, a), v = sub(c, a), w = sub(d, a);
  return u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0]);
}

Vec cross(const Vec& u, const Vec& v) {
  return {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
}
double dot(const Vec& u, const Vec& v) { return u[0] * v[0] + u[1] * v[1] + u[2] * v[2]; }

/// The plane of a triangle: its (unnormalised) normal n, |n| and a corner.
struct Plane {
  Vec n{}, o{};
  double len = 0;
};

Plane plane_of(const std::array<Vec, 3>& t) {
  Plane p;
  p.n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
  p.len = std::sqrt(dot(p.n, p.n));
  p.o = t[0];
  return p;
}

/// Signed distance of x to the plane, 0 within `on_plane` of it.
double side(const Plane& pl, const Vec& x, double on_plane) {
  const double d = dot(pl.n, sub(x, pl.o)) / pl.len;
  return std::abs(d) <= on_plane ? 0.0 : d;
}

/// Whether segment pq passes through triangle t (touching included), given the snapped signed
/// distances dp, dq of p and q to t's plane (see side()): an end within `on_plane` of the plane
/// counts as on it, and a segment with both ends on the plane (coplanar, as every pair of faces
/// in a planar region is) is not a crossing.
bool segment_crosses(const Vec& p, const Vec& q, double dp, double dq, const std::array<Vec, 3>& t) {
  if ((dp > 0 && dq > 0) || (dp < 0 && dq < 0) || (dp == 0 && dq == 0)) return false;
  // The line through p, q meets the triangle when it passes on the same side of all three edges.
  const double e0 = orient(p, q, t[0], t[1]), e1 = orient(p, q, t[1], t[2]), e2 = orient(p, q, t[2], t[0]);
  return (e0 >= 0 && e1 >= 0 && e2 >= 0) || (e0 <= 0 && e1 <= 0 && e2 <= 0);
}

}  // namespace

FaceGrid::FaceGrid(double cell, std::size_t n_faces)
    : inv_cell_(1.0 / cell), range_(n_faces), box_(n_faces), stamp_(n_faces, 0u) {
  cells_.reserve(n_faces / 4 + 16);
}

std::int32_t FaceGrid::cell_of(double x) const {
  const double c = std::floor(x * inv_cell_);
  return std::int32_t(std::clamp(c, -1048575.0, 1048575.0));
}

std::uint64_t FaceGrid::key(std::int32_t x, std::int32_t y, std::int32_t z) {
  const auto u = [](std::int32_t v) { return std::uint64_t(std::uint32_t(v + 1048576) & 0x1FFFFFu); };
  return (u(x) << 42) | (u(y) << 21) | u(z);
}

void FaceGrid::insert(std::uint32_t f, const Vec& a, const Vec& b, const Vec& c) {
  Range& r = range_[f];
  auto& bx = box_[f];
  for (int k = 0; k < 3; ++k) {
    const double lo = std::min({a[k], b[k], c[k]}), hi = std::max({a[k], b[k], c[k]});
    bx[k] = std::nextafter(float(lo), -INFINITY);
    bx[k + 3] = std::nextafter(float(hi), INFINITY);
    r.lo[k] = cell_of(lo);
    r.hi[k] = cell_of(hi);
  }
  r.present = true;
  for (std::int32_t x = r.lo[0]; x <= r.hi[0]; ++x)
    for (std::int32_t y = r.lo[1]; y <= r.hi[1]; ++y)
      for (std::int32_t z = r.lo[2]; z <= r.hi[2]; ++z) cells_[key(x, y, z)].push_back(f);
}

void FaceGrid::remove(std::uint32_t f) {
  Range& r = range_[f];
  if (!r.present) return;
  r.present = false;
  for (std::int32_t x = r.lo[0]; x <= r.hi[0]; ++x)
    for (std::int32_t y = r.lo[1]; y <= r.hi[1]; ++y)
      for (std::int32_t z = r.lo[2]; z <= r.hi[2]; ++z) {
        auto it = cells_.find(key(x, y, z));
        if (it == cells_.end()) continue;
        auto& v = it->second;
        auto pos = std::find(v.begin(), v.end(), f);
        if (pos != v.end()) {
          *pos = v.back();
          v.pop_back();
        }
        if (v.empty()) cells_.erase(it);
      }
}

bool triangles_cross(const std::array<Vec, 3>& a, const std::array<Vec, 3>& b,
                     const std::vector<std::array<int, 2>>& shared, double on_plane) {
  if (shared.size() >= 2) return false;
  // Each triangle's plane once, and every corner's snapped distance to the other's plane. A
  // degenerate triangle has no plane: nothing passes through it (its edges are still tested).
  const Plane pa = plane_of(a), pb = plane_of(b);
  const bool has_a = pa.len > 0, has_b = pb.len > 0;
  double da[3] = {0, 0, 0}, db[3] = {0, 0, 0};  // a's corners to b's plane, b's corners to a's plane
  for (int k = 0; k < 3; ++k) {
    if (has_b) da[k] = side(pb, a[k], on_plane);
    if (has_a) db[k] = side(pa, b[k], on_plane);
  }
  if (shared.size() == 1) {
    const int i = shared[0][0], j = shared[0][1];
    const int i1 = (i + 1) % 3, i2 = (i + 2) % 3, j1 = (j + 1) % 3, j2 = (j + 2) % 3;
    return (has_b && segment_crosses(a[i1], a[i2], da[i1], da[i2], b)) ||
           (has_a && segment_crosses(b[j1], b[j2], db[j1], db[j2], a));
  }
  // One triangle strictly on one side of the other's plane: they do not meet.
  const auto one_side = [](const double* d) {
    return (d[0] > 0 && d[1] > 0 && d[2] > 0) || (d[0] < 0 && d[1] < 0 && d[2] < 0);
  };
  if (has_a && has_b && (one_side(da) || one_side(db))) return false;
  for (int k = 0; k < 3; ++k) {
    const int k1 = (k + 1) % 3;
    if ((has_b && segment_crosses(a[k], a[k1], da[k], da[k1], b)) ||
        (has_a && segment_crosses(b[k], b[k1], db[k], db[k1], a)))
      return true;
  }
  return false;
}

}  // namespace owt::simplify_detail
