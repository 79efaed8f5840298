/// Least squares conformal maps (Lévy et al. 2002) per chart with Eigen's sparse Cholesky
/// (the only Eigen translation unit of the texture module). Per triangle, in a local orthonormal
/// frame with corner coordinates z_j = x_j + i y_j, the conformality residual is
/// sum_j W_j U_j / sqrt(2A) with W_j = z_{j+2} - z_{j+1}; two pinned vertices (the extremes
/// along the chart's main axis, pinned at their positions projected on the chart plane) fix the
/// similarity; the normal equations are solved by SimplicialLDLT. Also the orthographic
/// projection of a chart onto its mean plane (project_chart), which atlas.cpp tries first.
#include "texture/texture_internal.hpp"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>

#include <algorithm>
#include <cmath>
#include <unordered_map>

namespace owt::tex {
namespace {

/// Orthonormal frame (u, v) of the plane with normal n.
void plane_frame(const Vec3& n, Vec3& u, Vec3& v) {
  Vec3 a = std::fabs(n.z) < 0.9 ? Vec3{0, 0, 1} : Vec3{1, 0, 0};
  u = normalized(cross(a, n));
  v = cross(n, u);
}

}  // namespace

namespace {

/// A chart's welded local vertices, its triangles over them, and the orthographic projection
/// of the vertices onto the plane through vertex 0 with the area-weighted mean normal.
struct LocalChart {
  std::vector<Vec3> pos;
  std::vector<std::array<int, 3>> tri;
  std::vector<std::array<double, 2>> proj;
  std::vector<std::array<double, 2>> to_corners(const std::vector<std::array<double, 2>>& uv) const {
    std::vector<std::array<double, 2>> out(3 * tri.size());
    for (std::size_t i = 0; i < tri.size(); ++i)
      for (int k = 0; k < 3; ++k) out[3 * i + k] = uv[std::size_t(tri[i][k])];
    return out;
  }
};

LocalChart local_chart(const TriangleSoup& soup, const std::vector<uint32_t>& weld, const std::vector<uint32_t>& faces) {
  LocalChart c;
  std::unordered_map<uint32_t, int> local;
  local.reserve(faces.size());
  c.tri.resize(faces.size());
  Vec3 nsum{0, 0, 0};
  for (std::size_t i = 0; i < faces.size(); ++i) {
    for (int k = 0; k < 3; ++k) {
      uint32_t vtx = soup.triangles[faces[i]][k];
      auto it = local.emplace(weld[vtx], int(c.pos.size()));
      if (it.second) c.pos.push_back(soup.positions[vtx]);
      c.tri[i][k] = it.first->second;
    }
    nsum += triangle_area_vector(c.pos[c.tri[i][0]], c.pos[c.tri[i][1]], c.pos[c.tri[i][2]]);
  }
  Vec3 n = normalized(nsum);
  if (norm(n) == 0) n = {0, 0, 1};
  Vec3 fu, fv;
  plane_frame(n, fu, fv);
  c.proj.resize(c.pos.size());
  for (std::size_t i = 0; i < c.pos.size(); ++i) c.proj[i] = {dot(c.pos[i] - c.pos[0], fu), dot(c.pos[i] - c.pos[0], fv)};
  return c;
}

}  // namespace

std::vector<std::array<double, 2>> project_chart(const TriangleSoup& soup, const std::vector<uint32_t>& weld,
                                                 const std::vector<uint32_t>& faces) {
  LocalChart c = local_chart(soup, weld, faces);
  return c.to_corners(c.proj);
}

std::vector<std::array<double, 2>> lscm_chart(const TriangleSoup& soup, const std::vector<uint32_t>& weld,
                                              const std::vector<uint32_t>& faces) {
  LocalChart lc = local_chart(soup, weld, faces);
  const std::vector<Vec3>& pos = lc.pos;
  const std::vector<std::array<int, 3>>& tri = lc.tri;
  const std::vector<std::array<double, 2>>& proj = lc.proj;
  const int nv = int(pos.size());
  auto to_corners = [&](const std::vector<std::array<double, 2>>& uv) { return lc.to_corners(uv); };
  if (nv < 3 || faces.size() < 2) return to_corners(proj);

  // Pins: extremes along the main axis of the projection.
  double cx = 0, cy = 0;
  for (auto& p : proj) cx += p[0], cy += p[1];
  cx /= nv, cy /= nv;
  double sxx = 0, sxy = 0, syy = 0;
  for (auto& p : proj) {
    double dx = p[0] - cx, dy = p[1] - cy;
    sxx += dx * dx, sxy += dx * dy, syy += dy * dy;
  }
  double ang = 0.5 * std::atan2(2 * sxy, sxx - syy);
  double ax = std::cos(ang), ay = std::sin(ang);
  int p0 = 0, p1 = 0;
  double lo = INFINITY, hi = -INFINITY;
  for (int i = 0; i < nv; ++i) {
    double s = proj[i][0] * ax + proj[i][1] * ay;
    if (s < lo) lo = s, p0 = i;
    if (s > hi) hi = s, p1 = i;
  }
  if (p0 == p1) return to_corners(proj);

  // Unknown numbering: free vertices get 0..nfree-1 (u), nfree.. (v).
  std::vector<int> idx(nv, -1);
  int nfree = 0;
  for (int i = 0; i < nv; ++i)
    if (i != p0 && i != p1) idx[i] = nfree++;
  std::vector<Eigen::Triplet<double>> trips;
  trips.reserve(faces.size() * 12);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(2 * Eigen::Index(faces.size()));
  int row = 0;
  for (std::size_t i = 0; i < faces.size(); ++i) {
    const Vec3 &a = pos[tri[i][0]], &b = pos[tri[i][1]], &c = pos[tri[i][2]];
    Vec3 e1 = b - a;
    double l1 = norm(e1);
    Vec3 nn = cross(e1, c - a);
    double a2 = norm(nn);  // 2 * area
    if (!(l1 > 0) || !(a2 > 1e-14 * (l1 * l1 + 1e-300))) continue;
    Vec3 x1 = e1 / l1, y1 = cross(nn / a2, x1);
    double z[3][2] = {{0, 0}, {l1, 0}, {dot(c - a, x1), dot(c - a, y1)}};
    double s = 1.0 / std::sqrt(a2);
    for (int j = 0; j < 3; ++j) {
      double wr = (z[(j + 2) % 3][0] - z[(j + 1) % 3][0]) * s;
      double wi = (z[(j + 2) % 3][1] - z[(j + 1) % 3][1]) * s;
      int vj = tri[i][j];
      // Real row: wr*u - wi*v ; imaginary row: wi*u + wr*v.
      if (idx[vj] >= 0) {
        trips.emplace_back(row, idx[vj], wr);
        trips.emplace_back(row, nfree + idx[vj], -wi);
        trips.emplace_back(row + 1, idx[vj], wi);
        trips.emplace_back(row + 1, nfree + idx[vj], wr);
      } else {
        double u = proj[vj][0], v = proj[vj][1];
        rhs[row] -= wr * u - wi * v;
        rhs[row + 1] -= wi * u + wr * v;
      }
    }
    row += 2;
  }
  if (row == 0) return to_corners(proj);
  Eigen::SparseMatrix<double> A(row, 2 * nfree);
  A.setFromTriplets(trips.begin(), trips.end());
  Eigen::SparseMatrix<double> AtA = A.transpose() * A;
  Eigen::VectorXd Atb = A.transpose() * rhs.head(row);
  // A weak pull towards the plane projection keeps vertices of degenerate triangles defined.
  double diag = 0;
  for (int k = 0; k < AtA.outerSize(); ++k) diag += AtA.coeff(k, k);
  const double eps = 1e-9 * (diag > 0 ? diag / AtA.rows() : 1.0);
  for (int i = 0; i < nv; ++i)
    if (idx[i] >= 0) {
      AtA.coeffRef(idx[i], idx[i]) += eps;
      AtA.coeffRef(nfree + idx[i], nfree + idx[i]) += eps;
      Atb[idx[i]] += eps * proj[i][0];
      Atb[nfree + idx[i]] += eps * proj[i][1];
    }
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  solver.compute(AtA);
  if (solver.info() != Eigen::Success) return to_corners(proj);
  Eigen::VectorXd x = solver.solve(Atb);
  if (solver.info() != Eigen::Success || !x.allFinite()) return to_corners(proj);
  std::vector<std::array<double, 2>> uv(nv);
  for (int i = 0; i < nv; ++i)
    uv[i] = idx[i] >= 0 ? std::array<double, 2>{x[idx[i]], x[nfree + idx[i]]} : proj[i];
  return to_corners(uv);
}

}  // namespace owt::tex
