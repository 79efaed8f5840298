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

/// Whether segment pq passes through triangle t (touching included). An end closer to t's plane
/// than `on_plane` counts as on it; a segment with both ends on the plane (coplanar, as every
/// pair of faces in a planar region is) is not a crossing.
bool segment_crosses(const Vec& p, const Vec& q, const std::array<Vec, 3>& t, double on_plane) {
  const Vec n = cross(sub(t[1], t[0]), sub(t[2], t[0]));
  const double len = std::sqrt(dot(n, n));
  if (!(len > 0)) return false;
  double dp = dot(n, sub(p, t[0])) / len, dq = dot(n, sub(q, t[0])) / len;
  if (std::abs(dp) <= on_plane) dp = 0;
  if (std::abs(dq) <= on_plane) dq = 0;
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
  if (shared.size() == 1) {
    const int i = shared[0][0], j = shared[0][1];
    return segment_crosses(a[(i + 1) % 3], a[(i + 2) % 3], b, on_plane) ||
           segment_crosses(b[(j + 1) % 3], b[(j + 2) % 3], a, on_plane);
  }
  for (int k = 0; k < 3; ++k)
    if (segment_crosses(a[k], a[(k + 1) % 3], b, on_plane) || segment_crosses(b[k], b[(k + 1) % 3], a, on_plane))
      return true;
  return false;
}

}  // namespace owt::simplify_detail
