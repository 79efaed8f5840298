// Polygon triangulation: ear clipping in the polygon's best-fit (Newell) plane, so planar
// non-convex polygons (L/U/T footprints, OBJ n-gons) are triangulated exactly.
#include <owt/polygon.hpp>

#include <algorithm>
#include <cmath>
#include <limits>

namespace owt {

namespace {

/// Ear clipping is quadratic (cubic at worst) in the corner count: callers bound it.
Vec3 newell_normal(const std::vector<Vec3>& p) {
  Vec3 n{0, 0, 0};
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3& a = p[i];
    const Vec3& b = p[(i + 1) % p.size()];
    n.x += (a.y - b.y) * (a.z + b.z);
    n.y += (a.z - b.z) * (a.x + b.x);
    n.z += (a.x - b.x) * (a.y + b.y);
  }
  return n;  // 2 * area * unit normal
}

struct P2 {
  double x, y;
};
double orient(const P2& a, const P2& b, const P2& c) { return (b.x - a.x) * (c.y - a.y) - (b.y - a.y) * (c.x - a.x); }

/// Closed-triangle containment (points on the edges count as inside).
bool in_triangle(const P2& p, const P2& a, const P2& b, const P2& c, double eps) {
  return orient(a, b, p) >= -eps && orient(b, c, p) >= -eps && orient(c, a, p) >= -eps;
}

}  // namespace

Vec3 polygon_normal(const std::vector<Vec3>& polygon) { return newell_normal(polygon); }

std::vector<std::array<uint32_t, 3>> triangulate_polygon_indices(const std::vector<Vec3>& polygon) {
  std::vector<std::array<uint32_t, 3>> tris;
  // Drop repeated consecutive corners (and a closing repeat of the first); keep original indices.
  std::vector<Vec3> p;
  std::vector<uint32_t> orig;
  for (std::size_t i = 0; i < polygon.size(); ++i)
    if (p.empty() || polygon[i] != p.back()) p.push_back(polygon[i]), orig.push_back(uint32_t(i));
  while (p.size() > 1 && p.front() == p.back()) p.pop_back(), orig.pop_back();
  if (p.size() < 3) return tris;
  const Vec3 nn = newell_normal(p);
  const double len = norm(nn);
  if (!(len > 0) || !std::isfinite(len)) return tris;
  const Vec3 n = nn / len;
  // Orthonormal basis (u, v) with u x v = n: the polygon is counter-clockwise in (u, v).
  const Vec3 helper = std::fabs(n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
  const Vec3 u = normalized(cross(helper, n));
  const Vec3 v = cross(n, u);
  std::vector<P2> q(p.size());
  double scale = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec3 d = p[i] - p[0];
    q[i] = {dot(d, u), dot(d, v)};
    scale = std::max({scale, std::fabs(q[i].x), std::fabs(q[i].y)});
  }
  const double eps = 1e-12 * scale * scale;

  std::vector<std::size_t> ring(p.size());
  for (std::size_t i = 0; i < ring.size(); ++i) ring[i] = i;
  tris.reserve(p.size() - 2);
  auto emit = [&](std::size_t a, std::size_t b, std::size_t c) { tris.push_back({orig[a], orig[b], orig[c]}); };
  while (ring.size() > 3) {
    const std::size_t m = ring.size();
    std::size_t ear = m;
    for (std::size_t i = 0; i < m && ear == m; ++i) {
      const std::size_t ia = ring[(i + m - 1) % m], ib = ring[i], ic = ring[(i + 1) % m];
      if (orient(q[ia], q[ib], q[ic]) <= eps) continue;  // reflex or flat corner
      bool blocked = false;
      for (std::size_t k = 0; k < m && !blocked; ++k) {
        const std::size_t ik = ring[k];
        if (ik == ia || ik == ib || ik == ic) continue;
        if (q[ik].x == q[ia].x && q[ik].y == q[ia].y) continue;
        if (q[ik].x == q[ic].x && q[ik].y == q[ic].y) continue;
        blocked = in_triangle(q[ik], q[ia], q[ib], q[ic], eps);
      }
      if (!blocked) ear = i;
    }
    if (ear == m) {
      // Numerically no clean ear (self-touching or collinear input): clip the most convex
      // corner so the loop always ends.
      double best = -std::numeric_limits<double>::infinity();
      for (std::size_t i = 0; i < m; ++i) {
        const double o = orient(q[ring[(i + m - 1) % m]], q[ring[i]], q[ring[(i + 1) % m]]);
        if (o > best) best = o, ear = i;
      }
    }
    emit(ring[(ear + m - 1) % m], ring[ear], ring[(ear + 1) % m]);
    ring.erase(ring.begin() + static_cast<std::ptrdiff_t>(ear));
  }
  emit(ring[0], ring[1], ring[2]);
  return tris;
}

std::size_t triangulate_polygon(const std::vector<Vec3>& polygon, TriangleSoup& out) {
  const std::vector<std::array<uint32_t, 3>> tris = triangulate_polygon_indices(polygon);
  if (tris.empty()) return 0;
  const uint32_t base = static_cast<uint32_t>(out.positions.size());
  out.positions.insert(out.positions.end(), polygon.begin(), polygon.end());
  for (const auto& t : tris) {
    out.triangles.push_back({base + t[0], base + t[1], base + t[2]});
    if (!out.face_material.empty()) out.face_material.push_back(-1);
    if (!out.corner_uvs.empty()) out.corner_uvs.insert(out.corner_uvs.end(), 3, Vec2f{});
  }
  return tris.size();
}


std::vector<std::array<double, 2>> convex_hull(std::vector<std::array<double, 2>> p) {
  std::sort(p.begin(), p.end());
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return {};
  const auto crs = [](const std::array<double, 2>& o, const std::array<double, 2>& a,
                      const std::array<double, 2>& b) {
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
  };
  std::vector<std::array<double, 2>> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && crs(h[k - 2], h[k - 1], p[i]) <= 1e-12) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && crs(h[k - 2], h[k - 1], p[i - 1]) <= 1e-12) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h.size() >= 3 ? h : std::vector<std::array<double, 2>>{};
}

bool inside_convex(const std::vector<std::array<double, 2>>& hull, const std::array<double, 2>& p) {
  if (hull.size() < 3) return false;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const auto& a = hull[i];
    const auto& b = hull[(i + 1) % hull.size()];
    if ((b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) < 0) return false;
  }
  return true;
}

}  // namespace owt
