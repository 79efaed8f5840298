// Tests of the simplify stage: every bound of owt/simplify.hpp on generated scenes with known
// answers (a flat plane, a remeshed house with a gable roof on open ground, a remeshed sphere),
// and on the bundled sample remeshed at a coarse voxel.
#include <owt/diagnose.hpp>
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/mesh.hpp>
#include <owt/remesh.hpp>
#include <owt/simplify.hpp>

#include "simplify/face_grid.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <random>

namespace {

using owt::TriangleSoup;
using owt::Vec3;

/// A flat n x n grid over [0,size]^2 (2 n^2 faces, z = 0, normals up).
TriangleSoup flat_grid(int n, double size) {
  TriangleSoup s;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) s.positions.push_back({size * i / n, size * j / n, 0.0});
  auto id = [&](int i, int j) { return uint32_t(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  return s;
}

/// A rectangle p0 + u*a + v*b, (u,v) in [0,1]^2, as a grid of about `step` (normal a x b).
void add_rect(TriangleSoup& s, Vec3 p0, Vec3 a, Vec3 b, double step) {
  const int nu = std::max(1, int(std::ceil(owt::norm(a) / step))), nv = std::max(1, int(std::ceil(owt::norm(b) / step)));
  const uint32_t o = uint32_t(s.positions.size());
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) s.positions.push_back(p0 + a * (double(i) / nu) + b * (double(j) / nv));
  auto id = [&](int i, int j) { return o + uint32_t(j * (nu + 1) + i); };
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
}

void add_tri_grid(TriangleSoup& s, Vec3 a, Vec3 b, Vec3 c, int n) {  // triangle a,b,c subdivided n times
  const uint32_t o = uint32_t(s.positions.size());
  auto id = [&](int i, int j) { return o + uint32_t(j * (n + 1) - j * (j - 1) / 2 + i); };  // i + j <= n
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i + j <= n; ++i) s.positions.push_back(a + (b - a) * (double(i) / n) + (c - a) * (double(j) / n));
  for (int j = 0; j < n; ++j)
    for (int i = 0; i + j < n; ++i) {
      s.triangles.push_back({id(i, j), id(i + 1, j), id(i, j + 1)});
      if (i + j + 1 < n) s.triangles.push_back({id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
    }
}

// House: walls on [3,6]x[3,5] up to 3 m, gable roof along x with its ridge at 4.5 m, on a 10 x 10 m
// ground with the footprint cut out (a raw, unwelded soup the remesh cleans).
constexpr double kX0 = 3, kX1 = 6, kY0 = 3, kY1 = 5, kWall = 3, kRidge = 4.5;

TriangleSoup house_scene() {
  TriangleSoup s;
  const double st = 0.1;
  // ground minus footprint, as four rectangles
  add_rect(s, {0, 0, 0}, {10, 0, 0}, {0, kY0, 0}, st);
  add_rect(s, {0, kY1, 0}, {10, 0, 0}, {0, 10 - kY1, 0}, st);
  add_rect(s, {0, kY0, 0}, {kX0, 0, 0}, {0, kY1 - kY0, 0}, st);
  add_rect(s, {kX1, kY0, 0}, {10 - kX1, 0, 0}, {0, kY1 - kY0, 0}, st);
  const Vec3 H{0, 0, kWall};
  const Vec3 A{kX0, kY0, 0}, B{kX1, kY0, 0}, C{kX1, kY1, 0}, D{kX0, kY1, 0};
  add_rect(s, A, B - A, H, st);
  add_rect(s, B, C - B, H, st);
  add_rect(s, C, D - C, H, st);
  add_rect(s, D, A - D, H, st);
  const double ym = 0.5 * (kY0 + kY1);
  const Vec3 R0{kX0, ym, kRidge}, R1{kX1, ym, kRidge};
  add_rect(s, A + H, B - A, R0 - (A + H), st);  // south slope, normal up/south
  add_rect(s, R0, R1 - R0, (D + H) - R0, st);   // north slope
  add_tri_grid(s, B + H, C + H, R1, 20);        // gables (east, west)
  add_tri_grid(s, D + H, A + H, R0, 20);
  return s;
}

/// Distance from p to the true house scene surface (ground outside the footprint, walls, roof).
double dist_house(const Vec3& p) {
  auto seg_dist = [](double t, double lo, double hi) { return std::max({lo - t, 0.0, t - hi}); };
  double best = INFINITY;
  // ground (outside the footprint)
  {
    const double dx = seg_dist(p.x, kX0, kX1), dy = seg_dist(p.y, kY0, kY1);
    const double out = (dx > 0 || dy > 0) ? 0.0 : std::min({p.x - kX0, kX1 - p.x, p.y - kY0, kY1 - p.y});
    best = std::min(best, std::hypot(std::fabs(p.z), out));
  }
  // walls (vertical rectangles; gable walls extend up to the roof line)
  const double ym = 0.5 * (kY0 + kY1), half = 0.5 * (kY1 - kY0);
  auto roof_z = [&](double y) { return kWall + (kRidge - kWall) * (1 - std::fabs(y - ym) / half); };
  for (double yw : {kY0, kY1}) {
    const double dx = seg_dist(p.x, kX0, kX1), dz = seg_dist(p.z, 0, kWall);
    best = std::min(best, std::sqrt((p.y - yw) * (p.y - yw) + dx * dx + dz * dz));
  }
  for (double xw : {kX0, kX1}) {
    const double yc = std::clamp(p.y, kY0, kY1), zc = std::clamp(p.z, 0.0, roof_z(yc));
    best = std::min(best, std::sqrt((p.x - xw) * (p.x - xw) + (p.y - yc) * (p.y - yc) + (p.z - zc) * (p.z - zc)));
  }
  // roof slopes: planes through the eave and the ridge
  for (int side = 0; side < 2; ++side) {
    const double ye = side == 0 ? kY0 : kY1;
    const Vec3 e{0, ym - ye, kRidge - kWall};  // eave -> ridge across the slope
    const double len = owt::norm(e);
    const Vec3 u = e / len;
    const Vec3 q{p.x, p.y - ye, p.z - kWall};
    const double t = std::clamp(owt::dot(q, u), 0.0, len);
    const double xc = std::clamp(p.x, kX0, kX1);
    const Vec3 c{xc, ye + u.y * t, kWall + u.z * t};
    best = std::min(best, owt::norm(p - c));
  }
  return best;
}

TriangleSoup sphere_soup(double r, int n) {  // UV sphere, raw
  TriangleSoup s;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i < 2 * n; ++i) {
      const double th = M_PI * j / n, ph = M_PI * i / n;
      s.positions.push_back({r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th)});
    }
  auto id = [&](int i, int j) { return uint32_t(j * 2 * n + (i % (2 * n))); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < 2 * n; ++i) {
      s.triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
      s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
    }
  return s;
}

struct Checked {
  TriangleSoup dense, simple;
  owt::SymmetricDistance d;
};

/// Runs simplify and asserts the bounds that hold for every input: both-way sampled distance
/// within the bound, manifold, as many components as before, no self-intersections, no flipped
/// faces (every simplified face's normal agrees with the dense surface nearest to its centroid).
Checked simplify_and_check(const TriangleSoup& dense, const owt::SimplifyParams& p, const char* what,
                           std::size_t max_self_intersections = 0) {
  Checked c;
  c.dense = dense;
  owt::SimplifyResult r = owt::simplify(dense, p);
  c.simple = owt::soup_from_mesh(r.mesh);
  EXPECT_EQ(r.faces_after, c.simple.triangles.size()) << what;
  EXPECT_LT(r.faces_after, r.faces_before) << what;
  const owt::ManifoldCheck before = owt::check_manifold(dense), mc = owt::check_manifold(c.simple);
  EXPECT_TRUE(mc.manifold()) << what;
  EXPECT_EQ(mc.components, before.components) << what;
  EXPECT_LE(owt::count_self_intersecting_pairs(c.simple, 2), max_self_intersections) << what;
  owt::DistanceParams dp;
  dp.samples_per_m2 = 2000;
  dp.max_samples = 400000;
  c.d = owt::symmetric_distance(c.dense, c.simple, dp);
  const double bound = p.max_error > 0 ? p.max_error : 0.5 * p.voxel_size;
  // The bound is enforced on every dense vertex; sampled points between vertices may exceed it
  // by the dense mesh's own curvature within a triangle (tiny at voxel-sized triangles).
  EXPECT_LE(c.d.a_to_b.max, 1.05 * bound) << what << ": dense -> simplified";
  EXPECT_LE(c.d.b_to_a.max, 1.05 * bound) << what << ": simplified -> dense";
  // Orientation: area-weighted agreement of normals with the dense mesh.
  {
    std::vector<Vec3> dn(c.dense.triangles.size());
    double flipped = 0, total = 0;
    // nearest dense face by brute force over a sample of simplified faces
    const std::size_t step = std::max<std::size_t>(1, c.simple.triangles.size() / 300);
    for (std::size_t f = 0; f < c.simple.triangles.size(); f += step) {
      const auto& t = c.simple.triangles[f];
      const Vec3 a = c.simple.positions[t[0]], b = c.simple.positions[t[1]], cc = c.simple.positions[t[2]];
      const Vec3 n = owt::cross(b - a, cc - a), g = (a + b + cc) / 3.0;
      double best = INFINITY;
      Vec3 bn;
      for (const auto& u : c.dense.triangles) {
        const Vec3 ga = (c.dense.positions[u[0]] + c.dense.positions[u[1]] + c.dense.positions[u[2]]) / 3.0;
        const double d2 = owt::dot(ga - g, ga - g);
        if (d2 < best) {
          best = d2;
          bn = owt::cross(c.dense.positions[u[1]] - c.dense.positions[u[0]],
                          c.dense.positions[u[2]] - c.dense.positions[u[0]]);
        }
      }
      total += owt::norm(n);
      if (owt::dot(n, bn) < 0) flipped += owt::norm(n);
    }
    EXPECT_LE(flipped, 0.01 * total) << what << ": faces whose normal opposes the dense surface";
  }
  std::printf("%s: %zu -> %zu faces, max %.4f / %.4f m, rms %.4f m (bound %.4f)\n", what, r.faces_before,
              r.faces_after, c.d.a_to_b.max, c.d.b_to_a.max, c.d.both.rms, bound);
  return c;
}

double min_angle_of(const TriangleSoup& s, std::size_t* below = nullptr, double bound = 0) {
  double m = 180;
  for (const auto& t : s.triangles) {
    const double a = owt::min_triangle_angle_deg(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]]);
    m = std::min(m, a);
    if (below && a < bound) ++*below;
  }
  return m;
}

TEST(Simplify, FlatPlaneCollapsesToFewLargeTriangles) {
  const TriangleSoup plane = flat_grid(200, 10.0);  // 80,000 faces
  ASSERT_EQ(plane.triangles.size(), 80000u);
  owt::SimplifyParams p;
  p.threads = 2;
  p.block_size = 5;  // 4 blocks in the first pass, 9 in the second
  Checked c = simplify_and_check(plane, p, "plane");
  EXPECT_LT(c.simple.triangles.size(), 100u);
  // Boundary stays in place: the area and the bounding square are unchanged.
  EXPECT_NEAR(c.simple.area(), 100.0, 1e-6);
  const owt::Box3 b = c.simple.bbox();
  EXPECT_NEAR(b.min.x, 0, 1e-12);
  EXPECT_NEAR(b.max.x, 10, 1e-12);
  EXPECT_NEAR(b.min.y, 0, 1e-12);
  EXPECT_NEAR(b.max.y, 10, 1e-12);
  // The four corners are still vertices.
  for (Vec3 corner : {Vec3{0, 0, 0}, Vec3{10, 0, 0}, Vec3{0, 10, 0}, Vec3{10, 10, 0}}) {
    double best = INFINITY;
    for (const Vec3& q : c.simple.positions) best = std::min(best, owt::norm(q - corner));
    EXPECT_LT(best, 1e-12);
  }
  // Triangle quality: no angle below the bound (the input is all 45-45-90).
  EXPECT_GE(min_angle_of(c.simple), p.min_angle_deg);
}

TEST(Simplify, ThreadCountDoesNotChangeTheResult) {
  // A wavy 12 x 12 m sheet (curved: many vertices survive) in 3 m blocks: one thread and two
  // threads give the same mesh, vertex for vertex and face for face.
  TriangleSoup sheet = flat_grid(120, 12.0);
  for (Vec3& q : sheet.positions) q.z = 0.3 * std::sin(0.9 * q.x) * std::cos(0.7 * q.y);
  owt::SimplifyParams p;
  p.block_size = 3;
  p.threads = 1;
  Checked one = simplify_and_check(sheet, p, "sheet 1 thread");
  p.threads = 2;
  Checked two = simplify_and_check(sheet, p, "sheet 2 threads");
  ASSERT_GT(one.simple.triangles.size(), 200u);
  ASSERT_EQ(one.simple.triangles.size(), two.simple.triangles.size());
  ASSERT_EQ(one.simple.positions.size(), two.simple.positions.size());
  EXPECT_TRUE(one.simple.triangles == two.simple.triangles);
  EXPECT_TRUE(one.simple.positions == two.simple.positions);
}

TEST(Simplify, ACropIsSimplifiedLikeTheWholeAwayFromItsEdge) {
  // The same wavy sheet, 24 x 12 m, simplified whole and cropped to x < 14 (a site tile and
  // the whole site). Faces more than 1.5 blocks (+ one block of slack) inside the crop are the
  // same triangles in both results.
  TriangleSoup sheet = flat_grid(240, 24.0);
  for (Vec3& q : sheet.positions) q.z = 0.3 * std::sin(0.9 * q.x) * std::cos(0.7 * q.y);
  TriangleSoup crop;
  std::vector<uint32_t> id(sheet.positions.size(), UINT32_MAX);
  for (const auto& t : sheet.triangles) {
    if (!(sheet.positions[t[0]].x < 14 && sheet.positions[t[1]].x < 14 && sheet.positions[t[2]].x < 14)) continue;
    owt::Tri c{};
    for (int k = 0; k < 3; ++k) {
      if (id[t[k]] == UINT32_MAX) {
        id[t[k]] = uint32_t(crop.positions.size());
        crop.positions.push_back(sheet.positions[t[k]]);
      }
      c[k] = id[t[k]];
    }
    crop.triangles.push_back(c);
  }
  owt::SimplifyParams p;
  p.block_size = 2;
  p.threads = 2;
  const Checked whole = simplify_and_check(sheet, p, "whole");
  const Checked part = simplify_and_check(crop, p, "crop");
  const double inside = 14 - 2.5 * p.block_size;
  auto faces_inside = [&](const TriangleSoup& s) {
    std::vector<std::array<std::array<double, 3>, 3>> out;
    for (const auto& t : s.triangles) {
      std::array<std::array<double, 3>, 3> f{};
      bool in = true;
      for (int k = 0; k < 3; ++k) {
        const Vec3& q = s.positions[t[k]];
        in = in && q.x < inside;
        f[k] = {q.x, q.y, q.z};
      }
      if (!in) continue;
      std::rotate(f.begin(), std::min_element(f.begin(), f.end()), f.end());
      out.push_back(f);
    }
    std::sort(out.begin(), out.end());
    return out;
  };
  const auto a = faces_inside(whole.simple), b = faces_inside(part.simple);
  ASSERT_GT(a.size(), 100u);
  EXPECT_EQ(a.size(), b.size());
  EXPECT_TRUE(a == b);
}

class HouseTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    owt::RemeshParams rp;
    rp.voxel_size = 0.05;
    rp.threads = 2;
    dense_ = new TriangleSoup(owt::soup_from_mesh(owt::remesh(house_scene(), rp).mesh));
  }
  static void TearDownTestSuite() {
    delete dense_;
    dense_ = nullptr;
  }
  static TriangleSoup* dense_;
};
TriangleSoup* HouseTest::dense_ = nullptr;

TEST_F(HouseTest, BoundsHoldAndCreasesStaySharp) {
  owt::SimplifyParams p;
  p.threads = 2;
  p.block_size = 0;  // the default, 5 m at this voxel: 4 blocks in the first pass, 9 in the second
  Checked c = simplify_and_check(*dense_, p, "house");
  // Planar walls, roof and ground: a big reduction.
  EXPECT_LT(c.simple.triangles.size(), dense_->triangles.size() / 20);
  // The simplified surface is as close to the true house as the dense one, up to the bound.
  double dense_max = 0, simple_max = 0;
  for (const Vec3& q : dense_->positions)
    if (q.x > 0.2 && q.x < 9.8 && q.y > 0.2 && q.y < 9.8) dense_max = std::max(dense_max, dist_house(q));
  for (const Vec3& q : c.simple.positions)
    if (q.x > 0.2 && q.x < 9.8 && q.y > 0.2 && q.y < 9.8) simple_max = std::max(simple_max, dist_house(q));
  EXPECT_LE(simple_max, dense_max + 1e-9);  // simplified vertices are dense vertices
  // Creases: points along every eave, ridge and wall corner lie within the dense surface's own
  // rounding + the bound of the simplified surface (no rounding of the eaves beyond it).
  auto dist_to_simple = [&](const std::vector<Vec3>& pts) {
    TriangleSoup probe;
    for (const Vec3& q : pts) {
      probe.positions.push_back(q);
      probe.positions.push_back(q + Vec3{1e-4, 0, 0});
      probe.positions.push_back(q + Vec3{0, 1e-4, 0});
      const uint32_t o = uint32_t(probe.positions.size() - 3);
      probe.triangles.push_back({o, o + 1, o + 2});
    }
    return probe;
  };
  const double ym = 0.5 * (kY0 + kY1);
  std::vector<std::pair<Vec3, Vec3>> creases = {
      {{kX0, kY0, kWall}, {kX1, kY0, kWall}},  // eaves
      {{kX0, kY1, kWall}, {kX1, kY1, kWall}},
      {{kX0, ym, kRidge}, {kX1, ym, kRidge}},  // ridge
      {{kX0, kY0, 0.5}, {kX0, kY0, kWall}},    // wall corners
      {{kX1, kY1, 0.5}, {kX1, kY1, kWall}},
  };
  for (const auto& [a, b] : creases) {
    std::vector<Vec3> pts;
    for (int i = 2; i <= 18; ++i) pts.push_back(a + (b - a) * (i / 20.0));
    const TriangleSoup probe = dist_to_simple(pts);
    owt::DistanceParams dp;
    dp.samples_per_m2 = 1e9;
    dp.max_samples = 2000;
    const double d_dense = owt::symmetric_distance(probe, *dense_, dp).a_to_b.max;
    const double d_simple = owt::symmetric_distance(probe, c.simple, dp).a_to_b.max;
    EXPECT_LE(d_simple, d_dense + 0.5 * p.voxel_size) << "crease " << a.x << "," << a.y << "," << a.z;
    std::printf("crease (%.1f,%.1f,%.1f)-(%.1f,%.1f,%.1f): dense %.4f m, simplified %.4f m\n", a.x, a.y, a.z, b.x,
                b.y, b.z, d_dense, d_simple);
  }
  // Boundary loop (the 10 x 10 m ground's rim) in place: every dense boundary vertex within the
  // bound of the simplified boundary.
  owt::InspectParams ip;
  ip.self_intersections = false;
  const owt::MeshDiagnostics dd = owt::inspect(*dense_, ip), ds = owt::inspect(c.simple, ip);
  EXPECT_EQ(ds.boundary_loops, dd.boundary_loops);
  const owt::Box3 bd = dense_->bbox(), bs = c.simple.bbox();
  EXPECT_NEAR(bs.min.x, bd.min.x, 0.5 * p.voxel_size);
  EXPECT_NEAR(bs.max.x, bd.max.x, 0.5 * p.voxel_size);
  EXPECT_NEAR(bs.min.y, bd.min.y, 0.5 * p.voxel_size);
  EXPECT_NEAR(bs.max.y, bd.max.y, 0.5 * p.voxel_size);
  // Area (single-sided surface) within 1 % of the dense one.
  EXPECT_NEAR(c.simple.area() / dense_->area(), 1.0, 0.01);
  // Triangle quality: every face a collapse made satisfies the bound; only untouched dense
  // faces (marching-cubes slivers) may be below it.
  std::size_t below_s = 0, below_d = 0;
  min_angle_of(c.simple, &below_s, p.min_angle_deg);
  min_angle_of(*dense_, &below_d, p.min_angle_deg);
  EXPECT_LE(below_s, below_d);
  std::printf("house: faces below %.0f deg: dense %zu, simplified %zu of %zu\n", p.min_angle_deg, below_d, below_s,
              c.simple.triangles.size());
}

TEST_F(HouseTest, BoundsHoldAtTightAndLooseBounds) {
  // Both runs assert their own bound in simplify_and_check. The face counts are printed, not
  // compared: the greedy order is not monotone in the bound on this scene (docs/simplify.md).
  owt::SimplifyParams p;
  p.threads = 2;
  p.block_size = 0;  // the default, 5 m at this voxel: 4 blocks in the first pass, 9 in the second
  p.max_error = 0.005;
  simplify_and_check(*dense_, p, "house 5 mm");
  p.max_error = 0.05;
  simplify_and_check(*dense_, p, "house 50 mm");
}

TEST(Simplify, CurvedSphereKeepsWhatTheBoundNeeds) {
  owt::RemeshParams rp;
  rp.voxel_size = 0.05;
  rp.threads = 2;
  const TriangleSoup dense = owt::soup_from_mesh(owt::remesh(sphere_soup(1.5, 120), rp).mesh);
  owt::SimplifyParams p;
  p.threads = 2;
  Checked c = simplify_and_check(dense, p, "sphere");
  // A chord of length L on a sphere of radius R deviates by L^2 / (8R): at 25 mm the edges are
  // at most ~0.55 m, so a closed sphere of radius 1.5 m needs at least ~4 pi R^2 / (0.43 * 0.55^2)
  // ~ 220 faces; a planar-style collapse to a handful would break the bound.
  EXPECT_GT(c.simple.triangles.size(), 200u);
  EXPECT_LT(c.simple.triangles.size(), dense.triangles.size() / 10);
  // Every simplified vertex is on the dense sphere surface, so within the remesh error of R.
  for (const Vec3& q : c.simple.positions) EXPECT_NEAR(owt::norm(q), 1.5, 0.05);
}

/// A cylinder patch (radius r, axis along x, +-30 degrees about the top, `length` long) and a flat
/// strip `gap` below its crest, as narrow as keeps the dense sheets apart (|y| < sqrt(r gap)),
/// as grids of about `step`: a chord of the cylinder across the strip sags by L^2 / 8r, through
/// the strip once L > sqrt(8 r gap), well within the distance bound.
TriangleSoup strip_under_cylinder(double r, double gap, double length, double step) {
  TriangleSoup s;
  const int na = int(std::ceil(r * M_PI / 3 / step)), nl = int(std::ceil(length / step));
  for (int j = 0; j <= nl; ++j)
    for (int i = 0; i <= na; ++i) {
      const double a = M_PI / 3 + M_PI / 3 * i / na;
      s.positions.push_back({length * j / nl, r * std::cos(a), r * std::sin(a)});
    }
  auto id = [&](int i, int j) { return uint32_t(j * (na + 1) + i); };
  for (int j = 0; j < nl; ++j)
    for (int i = 0; i < na; ++i) {  // normals point away from the axis (up)
      s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  const double w = std::sqrt(r * gap);
  add_rect(s, {0, -w, r - gap}, {length, 0, 0}, {0, 2 * w, 0}, 0.25 * step);
  return s;
}

TEST(Simplify, NoCollapseMakesASheetCrossItsNeighbour) {
  // r 0.3 m, gap 0.5 mm: a cylinder chord longer than 3.5 cm across the strip passes through it.
  const TriangleSoup dense = strip_under_cylinder(0.3, 0.0005, 1.0, 0.01);
  ASSERT_EQ(owt::count_self_intersecting_pairs(dense, 2), 0u);
  owt::SimplifyParams p;
  p.threads = 1;
  Checked c = simplify_and_check(dense, p, "strip under a cylinder");  // asserts 0 crossing pairs
  EXPECT_LT(c.simple.triangles.size(), dense.triangles.size() / 4);
  // Without the test the same collapses do make the sheets cross: the scene exercises it.
  p.prevent_self_intersections = false;
  const TriangleSoup unchecked = owt::soup_from_mesh(owt::simplify(dense, p).mesh);
  EXPECT_GT(owt::count_self_intersecting_pairs(unchecked, 2), 0u);
}

/// The bundled sample remeshed at kSampleVoxel, computed once for the tests that use it; null
/// when the sample is not there.
constexpr double kSampleVoxel = 0.1;
const TriangleSoup* sample_dense() {
  static const std::unique_ptr<TriangleSoup> dense = [] {
    const std::string prod = std::string(OWT_DATA_DIR) + "/samples/tiny-1/production";
    if (!std::filesystem::exists(prod)) return std::unique_ptr<TriangleSoup>();
    owt::IngestParams ip;
    ip.threads = 2;
    owt::RemeshParams rp;
    rp.voxel_size = kSampleVoxel;
    rp.threads = 2;
    return std::make_unique<TriangleSoup>(owt::soup_from_mesh(owt::remesh(owt::read_input(prod, ip).soup, rp).mesh));
  }();
  return dense.get();
}

TEST(Simplify, RmsPerBlockKeepsTheBoundsWithFewerFaces) {
  // The same sample at 0.1 m, the RMS bound kept per ring (the default) and per block: per
  // block must meet every bound of simplify_and_check and the sample's RMS target (a fifth of
  // the bound) with clearly fewer faces.
  if (!sample_dense()) GTEST_SKIP() << "no sample in " << OWT_DATA_DIR;
  const TriangleSoup& dense = *sample_dense();
  owt::SimplifyParams p;
  p.voxel_size = kSampleVoxel;
  p.threads = 2;
  const std::size_t per_ring = owt::simplify(dense, p).faces_after;
  p.rms_per_block = true;
  Checked c = simplify_and_check(dense, p, "sample at 0.1 m, RMS per block");
  EXPECT_LT(double(c.simple.triangles.size()), 0.8 * double(per_ring));
  EXPECT_LE(c.d.a_to_b.rms, 0.2 * 0.5 * kSampleVoxel);  // dense -> simplified: what the budget bounds
  EXPECT_LE(c.d.both.rms, 0.2 * 0.5 * kSampleVoxel);
  EXPECT_NEAR(c.simple.area() / dense.area(), 1.0, 0.01);
}

TEST(Simplify, TriangleCrossingTestKnowsSharedCornersAndPlanes) {
  using owt::simplify_detail::triangles_cross;
  using T = std::array<owt::simplify_detail::Vec, 3>;
  const double on = 1e-6;
  const T a{{{0, 0, 0}, {2, 0, 0}, {0, 2, 0}}};
  // b pierces a through its interior (one corner below, two above)
  EXPECT_TRUE(triangles_cross(a, T{{{0.5, 0.5, -1}, {0.5, 0.5, 1}, {1.5, 1.5, 1}}}, {}, on));
  // a pierces b: b is vertical and a's edge along x runs through it
  EXPECT_TRUE(triangles_cross(a, T{{{1, -1, -1}, {1, 1, -1}, {1, 0, 1}}}, {}, on));
  // b strictly above a's plane, and one corner a micrometre above it (within nothing)
  EXPECT_FALSE(triangles_cross(a, T{{{0.5, 0.5, 0.1}, {1, 0.5, 1}, {0.5, 1, 1}}}, {}, on));
  EXPECT_FALSE(triangles_cross(a, T{{{0.5, 0.5, 1e-5}, {1, 0.5, 1}, {0.5, 1, 1}}}, {}, on));
  // the same corner within on_plane of a's interior: touching counts
  EXPECT_TRUE(triangles_cross(a, T{{{0.5, 0.5, 1e-7}, {1, 0.5, 1}, {0.5, 1, 1}}}, {}, on));
  // beside a, crossing its plane but not the triangle
  EXPECT_FALSE(triangles_cross(a, T{{{3, 3, -1}, {3, 3, 1}, {4, 3, 1}}}, {}, on));
  // coplanar overlap is not a crossing (documented limit)
  EXPECT_FALSE(triangles_cross(a, T{{{0.5, 0.5, 0}, {1.5, 0.5, 0}, {0.5, 1.5, 0}}}, {}, on));
  // one shared corner (a0 == b0): crossing when b's opposite edge passes through a
  EXPECT_TRUE(triangles_cross(a, T{{{0, 0, 0}, {1, 0.5, -1}, {0.5, 1, 1}}}, {{0, 0}}, on));
  EXPECT_FALSE(triangles_cross(a, T{{{0, 0, 0}, {1, 0.5, 1}, {0.5, 1, 1}}}, {{0, 0}}, on));
  // two shared corners: a shared edge is never a crossing (the normal bound covers folds)
  EXPECT_FALSE(triangles_cross(a, T{{{0, 0, 0}, {2, 0, 0}, {1, 0.5, -1}}}, {{0, 0}, {1, 1}}, on));
  // a degenerate b (a segment) still pierces a; nothing passes through it
  EXPECT_TRUE(triangles_cross(a, T{{{0.5, 0.5, -1}, {0.5, 0.5, 1}, {0.5, 0.5, 0.5}}}, {}, on));
  EXPECT_FALSE(triangles_cross(T{{{0.5, 0.5, -1}, {0.5, 0.5, 1}, {0.5, 0.5, 0.5}}},
                               T{{{5, 5, 5}, {6, 5, 5}, {5, 6, 5}}}, {}, on));
}

TEST(Simplify, RejectsBadParametersAndHandlesEmpty) {
  const TriangleSoup plane = flat_grid(4, 1.0);
  owt::SimplifyParams p;
  p.max_error = -1;
  EXPECT_THROW(owt::simplify(plane, p), owt::UsageError);
  p = {};
  p.min_angle_deg = 70;
  EXPECT_THROW(owt::simplify(plane, p), owt::UsageError);
  p = {};
  p.voxel_size = 0;
  EXPECT_THROW(owt::simplify(plane, p), owt::UsageError);
  p = {};
  p.threads = -2;
  EXPECT_THROW(owt::simplify(plane, p), owt::UsageError);
  EXPECT_EQ(owt::simplify(TriangleSoup{}, owt::SimplifyParams{}).faces_after, 0u);
  TriangleSoup bad = plane;
  bad.triangles.push_back(bad.triangles[0]);  // a duplicate face: not a manifold
  EXPECT_THROW(owt::simplify(bad, owt::SimplifyParams{}), owt::InputError);
}

TEST(Simplify, SampleAtCoarseVoxelMeetsTheBounds) {
  if (!sample_dense()) GTEST_SKIP() << "no sample in " << OWT_DATA_DIR;
  const TriangleSoup& dense = *sample_dense();
  owt::SimplifyParams p;
  p.voxel_size = kSampleVoxel;
  p.threads = 2;
  Checked c = simplify_and_check(dense, p, "sample at 0.1 m");
  EXPECT_LT(c.simple.triangles.size(), dense.triangles.size() / 8);
  EXPECT_LE(c.d.both.rms, 0.2 * 0.5 * kSampleVoxel);  // the sample target: RMS <= 5 mm at a 25 mm bound
  EXPECT_NEAR(c.simple.area() / dense.area(), 1.0, 0.01);
}

}  // namespace
