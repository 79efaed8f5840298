// Robust algebraic circle fit (see circle_fit.hpp).
#include "segment/circle_fit.hpp"

#include <Eigen/Dense>

#include <cmath>

namespace owt::segment_detail {

namespace {

/// Kåsa fit over the points with use[i]: minimises sum w (x² + y² + D x + E y + F)², in
/// coordinates relative to the weighted mean (for conditioning).
bool kasa(const std::vector<std::array<double, 3>>& p, const std::vector<char>& use, CircleFit& c) {
  double sw = 0, mx = 0, my = 0;
  for (std::size_t i = 0; i < p.size(); ++i)
    if (use[i]) sw += p[i][2], mx += p[i][2] * p[i][0], my += p[i][2] * p[i][1];
  if (!(sw > 0)) return false;
  mx /= sw;
  my /= sw;
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    if (!use[i]) continue;
    const double x = p[i][0] - mx, y = p[i][1] - my, w = p[i][2];
    const Eigen::Vector3d v(x, y, 1);
    A += w * v * v.transpose();
    b += w * v * -(x * x + y * y);
    ++n;
  }
  if (n < 3) return false;
  Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
  if (ldlt.info() != Eigen::Success) return false;
  const Eigen::Vector3d s = ldlt.solve(b);
  if (!s.allFinite()) return false;
  const double cx = -s[0] / 2, cy = -s[1] / 2, r2 = cx * cx + cy * cy - s[2];
  if (!(r2 > 0) || !std::isfinite(r2)) return false;
  c.cx = cx + mx;
  c.cy = cy + my;
  c.radius = std::sqrt(r2);
  return true;
}

}  // namespace

CircleFit fit_circle(const std::vector<std::array<double, 3>>& xyw, double inlier_abs, double inlier_rel, int iterations) {
  CircleFit c;
  std::vector<char> use(xyw.size(), 0);
  double total = 0;
  for (std::size_t i = 0; i < xyw.size(); ++i)
    if (xyw[i][2] > 0 && std::isfinite(xyw[i][0]) && std::isfinite(xyw[i][1])) use[i] = 1, total += xyw[i][2];
  if (!kasa(xyw, use, c)) return c;
  const std::vector<char> valid = use;
  for (int it = 0; it <= iterations; ++it) {
    const double band = std::max(inlier_abs, inlier_rel * c.radius);
    for (std::size_t i = 0; i < xyw.size(); ++i)
      use[i] = valid[i] && std::abs(std::hypot(xyw[i][0] - c.cx, xyw[i][1] - c.cy) - c.radius) <= band;
    if (it == iterations) break;
    CircleFit next = c;
    if (!kasa(xyw, use, next)) break;
    c = next;
  }
  double w_in = 0, sq = 0;
  std::array<double, 36> sector{};
  for (std::size_t i = 0; i < xyw.size(); ++i) {
    if (!use[i]) continue;
    const double dx = xyw[i][0] - c.cx, dy = xyw[i][1] - c.cy, d = std::hypot(dx, dy) - c.radius;
    w_in += xyw[i][2];
    sq += xyw[i][2] * d * d;
    const int k = std::min(35, int((std::atan2(dy, dx) + M_PI) / (2 * M_PI) * 36));
    sector[std::size_t(std::max(0, k))] += xyw[i][2];
  }
  if (!(w_in > 0)) return c;
  c.rms = std::sqrt(sq / w_in);
  c.inlier_share = w_in / total;
  int covered = 0;
  for (double s : sector) covered += s >= 0.005 * w_in;
  c.arc_deg = 10.0 * covered;
  c.ok = true;
  return c;
}

}  // namespace owt::segment_detail
