// Tests of the remesh stage on generated scenes with known answers.
#include <owt/distance.hpp>
#include <owt/error.hpp>
#include <owt/mesh.hpp>
#include <owt/remesh.hpp>

#include <gtest/gtest.h>

#include <set>

#include <cmath>
#include <functional>
#include <random>

#if __has_include(<owt/diagnose.hpp>)
#include <owt/diagnose.hpp>
#define OWT_HAVE_DIAGNOSE 1
#endif

namespace {

using owt::TriangleSoup;
using owt::Vec3;

// Analytic terrain used by the sheet tests.
double terrain(double x, double y) { return 0.3 * std::sin(0.35 * x) + 0.2 * std::cos(0.27 * y) + 0.02 * x; }

/// A triangulated height field over [x0,x1]x[y0,y1] with grid step `step`, vertex noise
/// `noise` (normal distributed, along z), triangulation diagonal chosen by `diag_seed`.
TriangleSoup height_sheet(double x0, double y0, double x1, double y1, double step, double noise,
                          uint32_t seed, const std::function<double(double, double)>& z = terrain) {
  TriangleSoup s;
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, noise);
  std::uniform_real_distribution<double> jit(-0.3 * step, 0.3 * step);
  int nx = int(std::round((x1 - x0) / step)), ny = int(std::round((y1 - y0) / step));
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      double x = x0 + i * step, y = y0 + j * step;
      if (i > 0 && i < nx) x += jit(rng);
      if (j > 0 && j < ny) y += jit(rng);
      s.positions.push_back({x, y, z(x, y) + (noise > 0 ? nd(rng) : 0.0)});
    }
  auto id = [&](int i, int j) { return uint32_t(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      if ((rng() & 1u) == 0) {
        s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
        s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
      } else {
        s.triangles.push_back({id(i, j), id(i + 1, j), id(i, j + 1)});
        s.triangles.push_back({id(i + 1, j), id(i + 1, j + 1), id(i, j + 1)});
      }
    }
  return s;
}

void append(TriangleSoup& d, const TriangleSoup& s) {
  uint32_t o = uint32_t(d.positions.size());
  d.positions.insert(d.positions.end(), s.positions.begin(), s.positions.end());
  for (auto t : s.triangles) d.triangles.push_back({t[0] + o, t[1] + o, t[2] + o});
}

double area(const TriangleSoup& s) {
  double a = 0;
  for (auto& t : s.triangles) a += owt::triangle_area(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]]);
  return a;
}

/// Area of z = terrain over a rectangle (numerical integration of sqrt(1+|grad|^2)).
double true_sheet_area(double x0, double y0, double x1, double y1) {
  const int n = 400;
  double dx = (x1 - x0) / n, dy = (y1 - y0) / n, a = 0;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      double x = x0 + (i + 0.5) * dx, y = y0 + (j + 0.5) * dy;
      double gx = 0.3 * 0.35 * std::cos(0.35 * x) + 0.02, gy = -0.2 * 0.27 * std::sin(0.27 * y);
      a += std::sqrt(1 + gx * gx + gy * gy) * dx * dy;
    }
  return a;
}

/// RMS and max of the vertical distance of output vertices to the terrain, scaled by the slope
/// factor (first-order distance to the surface), over vertices inside [x0,x1]x[y0,y1].
std::pair<double, double> sheet_distance(const TriangleSoup& s, double x0, double y0, double x1, double y1) {
  double s2 = 0, mx = 0;
  std::size_t n = 0;
  for (auto& p : s.positions) {
    if (p.x < x0 || p.x > x1 || p.y < y0 || p.y > y1) continue;
    double gx = 0.3 * 0.35 * std::cos(0.35 * p.x) + 0.02, gy = -0.2 * 0.27 * std::sin(0.27 * p.y);
    double d = std::fabs(p.z - terrain(p.x, p.y)) / std::sqrt(1 + gx * gx + gy * gy);
    s2 += d * d;
    mx = std::max(mx, d);
    ++n;
  }
  return {n ? std::sqrt(s2 / n) : INFINITY, mx};
}

void expect_clean(const owt::RemeshResult& r, const char* what) {
  TriangleSoup s = owt::soup_from_mesh(r.mesh);
  owt::ManifoldCheck mc = owt::check_manifold(s);
  EXPECT_EQ(mc.nonmanifold_edges, 0u) << what;
  EXPECT_EQ(mc.nonmanifold_vertices, 0u) << what;
  EXPECT_EQ(mc.inconsistent_edges, 0u) << what;
  EXPECT_EQ(mc.components, 1u) << what;
  EXPECT_GT(s.triangles.size(), 0u) << what;
#ifdef OWT_HAVE_DIAGNOSE
  EXPECT_EQ(owt::count_self_intersecting_pairs(s, 2), 0u) << what;
#endif
}

TEST(Remesh, McTablesGiveClosedManifoldSphere) {
  // A closed, finely triangulated sphere: the output must be a closed manifold near radius 1.
  TriangleSoup s;
  const int nu = 80, nv = 40;
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i < nu; ++i) {
      double th = M_PI * j / nv, ph = 2 * M_PI * i / nu;
      s.positions.push_back({std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)});
    }
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      uint32_t a = j * nu + i, b = j * nu + (i + 1) % nu, c = (j + 1) * nu + i, d = (j + 1) * nu + (i + 1) % nu;
      s.triangles.push_back({a, c, b});
      s.triangles.push_back({b, c, d});
    }
  owt::RemeshParams p;
  p.voxel_size = 0.05;
  owt::RemeshResult r = owt::remesh(s, p);
  expect_clean(r, "sphere");
  TriangleSoup o = owt::soup_from_mesh(r.mesh);
  EXPECT_EQ(owt::check_manifold(o).boundary_edges, 0u);
  double e = 0;
  for (auto& q : o.positions) e = std::max(e, std::fabs(owt::norm(q) - 1.0));
  EXPECT_LT(e, 0.5 * p.voxel_size);
  EXPECT_NEAR(area(o) / (4 * M_PI), 1.0, 0.03);
}

TEST(Remesh, NoisyOpenSheet) {
  const double L = 6;
  TriangleSoup s = height_sheet(0, 0, L, L, 0.06, 0.01, 7);
  owt::RemeshParams p;
  owt::RemeshResult r = owt::remesh(s, p);
  expect_clean(r, "sheet");
  TriangleSoup o = owt::soup_from_mesh(r.mesh);
  double ratio = area(o) / true_sheet_area(0, 0, L, L);
  EXPECT_GE(ratio, 0.95);
  EXPECT_LE(ratio, 1.10);
  auto [rms, mx] = sheet_distance(o, 0, 0, L, L);
  EXPECT_LE(rms, 0.5 * p.voxel_size);
  // Normals point up (the majority orientation of the input).
  double up = 0;
  for (auto& t : o.triangles) up += owt::triangle_area_vector(o.positions[t[0]], o.positions[t[1]], o.positions[t[2]]).z;
  EXPECT_GT(up, 0);
  std::printf("sheet: faces %zu area ratio %.4f rms %.4f max %.4f gated %zu pinch %zu comps %zu\n",
              r.faces, ratio, rms, mx, r.faces_gated, r.faces_pinch_removed, r.components_before);
}


TEST(Remesh, OverlappingTilesGiveOneSheet) {
  // Two independently triangulated and independently noisy tiles overlapping by 1.5 m.
  TriangleSoup s = height_sheet(0, 0, 4.5, 4, 0.07, 0.01, 11);
  append(s, height_sheet(3, 0, 7.5, 4, 0.055, 0.01, 12));
  owt::RemeshResult r = owt::remesh(s, {});
  expect_clean(r, "overlap");
  TriangleSoup o = owt::soup_from_mesh(r.mesh);
  double ratio = area(o) / true_sheet_area(0, 0, 7.5, 4);
  EXPECT_GE(ratio, 0.95);
  EXPECT_LE(ratio, 1.10);  // a duplicate sheet in the overlap would give about 1.25
  // In the overlap band alone: one sheet, not two.
  double a_ov = 0;
  for (auto& t : o.triangles) {
    Vec3 c = (o.positions[t[0]] + o.positions[t[1]] + o.positions[t[2]]) / 3.0;
    if (c.x > 3.2 && c.x < 4.3 && c.y > 0.2 && c.y < 3.8)
      a_ov += owt::triangle_area(o.positions[t[0]], o.positions[t[1]], o.positions[t[2]]);
  }
  EXPECT_NEAR(a_ov / true_sheet_area(3.2, 0.2, 4.3, 3.8), 1.0, 0.06);
  EXPECT_LE(sheet_distance(o, 0, 0, 7.5, 4).first, 0.5 * 0.05);
}

TEST(Remesh, FlippedTrianglesDoNotMatter) {
  const double L = 6;
  TriangleSoup s = height_sheet(0, 0, L, L, 0.06, 0.01, 21);
  std::mt19937 rng(5);
  std::size_t flipped = 0;
  for (auto& t : s.triangles)
    if (rng() % 100 < 5) {
      std::swap(t[1], t[2]);
      ++flipped;
    }
  ASSERT_GT(flipped, 0u);
  for (owt::SignMethod m : {owt::SignMethod::plane_vote, owt::SignMethod::winding_number}) {
    owt::RemeshParams p;
    p.sign = m;
    owt::RemeshResult r = owt::remesh(s, p);
    const char* name = m == owt::SignMethod::plane_vote ? "flipped/plane" : "flipped/winding";
    expect_clean(r, name);
    TriangleSoup o = owt::soup_from_mesh(r.mesh);
    double ratio = area(o) / true_sheet_area(0, 0, L, L);
    EXPECT_GE(ratio, 0.95) << name;
    EXPECT_LE(ratio, 1.10) << name;
    EXPECT_LE(sheet_distance(o, 0, 0, L, L).first, 0.5 * p.voxel_size) << name;
  }
}

// Photogrammetry exports are decimated: facets of half a metre to a metre, meeting at creases of
// a few degrees. With PlaneFit::nearest_points the remesh follows those facets; the plane
// through the centroids of the nearest faces cuts across them (millimetres to centimetres off
// at every crease, with steps where the set of nearest faces changes), so the simplification
// then finds no planes where the input has them.
TEST(Remesh, NearestPointPlanesFollowLargeFacets) {
  auto hills = [](double x, double y) { return 0.6 * std::sin(0.55 * x) + 0.5 * std::cos(0.45 * y); };
  const double L = 10;
  TriangleSoup s = height_sheet(0, 0, L, L, 0.8, 0.0, 31, hills);
  auto distances = [&](owt::PlaneFit fit) {
    owt::RemeshParams p;
    p.plane_fit = fit;
    owt::RemeshResult r = owt::remesh(s, p);
    expect_clean(r, owt::to_string(fit));
    TriangleSoup o = owt::soup_from_mesh(r.mesh);
    std::vector<Vec3> inner;  // output vertices away from the sheet's rim
    for (const Vec3& v : o.positions)
      if (v.x > 1 && v.x < L - 1 && v.y > 1 && v.y < L - 1) inner.push_back(v);
    EXPECT_GT(inner.size(), 10000u);
    const owt::DistanceStats d = owt::distance_stats(owt::nearest_distances(s, inner));
    std::printf("facets, %s: %zu vertices, distance to the input median %.5f p90 %.5f max %.5f m\n",
                owt::to_string(fit), d.samples, d.median, d.p90, d.max);
    return d;
  };
  const double h = owt::RemeshParams{}.voxel_size;
  const owt::DistanceStats nearest = distances(owt::PlaneFit::nearest_points);
  EXPECT_LE(nearest.median, 0.01 * h);  // half a millimetre at 5 cm voxels
  EXPECT_LE(nearest.p90, 0.04 * h);
  EXPECT_LE(nearest.max, 0.3 * h);
  const owt::DistanceStats centroids = distances(owt::PlaneFit::centroids);
  EXPECT_GT(centroids.p90, 3 * nearest.p90);
}

// Flat ground z=0 over [0,8]^2 with a box building [3,5]x[3,5.5], height 2.5, as photogrammetry
// gives it: ground (with the footprint cut out raggedly), walls and roof as separate noisy grids.
constexpr double kBx0 = 3, kBy0 = 3, kBx1 = 5, kBy1 = 5.5, kBh = 2.5;

TriangleSoup rect_grid(Vec3 o, Vec3 u, Vec3 v, double step, double noise, uint32_t seed) {
  TriangleSoup s;
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, noise);
  Vec3 n = owt::normalized(owt::cross(u, v));
  int nu = std::max(1, int(std::round(owt::norm(u) / step))), nv = std::max(1, int(std::round(owt::norm(v) / step)));
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) s.positions.push_back(o + u * (double(i) / nu) + v * (double(j) / nv) + n * nd(rng));
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      uint32_t a = j * (nu + 1) + i, b = a + 1, c = a + nu + 1, d = c + 1;
      s.triangles.push_back({a, b, d});
      s.triangles.push_back({a, d, c});
    }
  return s;
}

double dist_rect(const Vec3& p, Vec3 o, Vec3 u, Vec3 v) {
  double lu = owt::dot(u, u), lv = owt::dot(v, v);
  double a = std::clamp(owt::dot(p - o, u) / lu, 0.0, 1.0), b = std::clamp(owt::dot(p - o, v) / lv, 0.0, 1.0);
  return owt::norm(p - (o + u * a + v * b));
}

double dist_building_scene(const Vec3& p) {
  // Ground outside the footprint.
  double dx = std::max({kBx0 - p.x, 0.0, p.x - kBx1}), dy = std::max({kBy0 - p.y, 0.0, p.y - kBy1});
  double dg = std::sqrt(p.z * p.z + dx * dx + dy * dy);
  if (dx > 0 || dy > 0) dg = std::fabs(p.z);
  double d = dg;
  Vec3 A{kBx0, kBy0, 0}, B{kBx1, kBy0, 0}, C{kBx1, kBy1, 0}, D{kBx0, kBy1, 0}, H{0, 0, kBh};
  d = std::min(d, dist_rect(p, A, B - A, H));
  d = std::min(d, dist_rect(p, B, C - B, H));
  d = std::min(d, dist_rect(p, C, D - C, H));
  d = std::min(d, dist_rect(p, D, A - D, H));
  d = std::min(d, dist_rect(p, A + H, B - A, D - A));
  return d;
}

TriangleSoup building_scene(bool with_floater) {
  auto flat = [](double, double) { return 0.0; };
  TriangleSoup g = height_sheet(0, 0, 8, 8, 0.08, 0.008, 31, flat), s;
  // Cut the footprint out by face centroid (ragged edge, as in real meshes).
  for (auto& t : g.triangles) {
    Vec3 c = (g.positions[t[0]] + g.positions[t[1]] + g.positions[t[2]]) / 3.0;
    if (c.x > kBx0 && c.x < kBx1 && c.y > kBy0 && c.y < kBy1) continue;
    s.triangles.push_back(t);
  }
  s.positions = g.positions;
  Vec3 A{kBx0, kBy0, 0}, B{kBx1, kBy0, 0}, C{kBx1, kBy1, 0}, D{kBx0, kBy1, 0}, H{0, 0, kBh};
  append(s, rect_grid(A, B - A, H, 0.07, 0.008, 1));  // outward normals: (B-A) x H
  append(s, rect_grid(B, C - B, H, 0.07, 0.008, 2));
  append(s, rect_grid(C, D - C, H, 0.07, 0.008, 3));
  append(s, rect_grid(D, A - D, H, 0.07, 0.008, 4));
  append(s, rect_grid(A + H, B - A, D - A, 0.07, 0.008, 5));
  if (with_floater) {  // a small closed blob in the air (an octahedron-ish box), and a sinker
    append(s, rect_grid({6, 6, 1.5}, {0.3, 0, 0}, {0, 0.3, 0}, 0.05, 0.0, 6));
    append(s, rect_grid({6, 6.3, 1.8}, {0.3, 0, 0}, {0, -0.3, 0}, 0.05, 0.0, 7));
    append(s, rect_grid({1, 1, -0.8}, {0.4, 0, 0}, {0, 0.4, 0}, 0.05, 0.0, 8));
  }
  return s;
}

TEST(Remesh, BoxBuildingOnGround) {
  TriangleSoup s = building_scene(false);
  owt::RemeshParams p;
  owt::RemeshResult r = owt::remesh(s, p);
  expect_clean(r, "building");
  TriangleSoup o = owt::soup_from_mesh(r.mesh);
  // Distance of output vertices to the true visible surface.
  std::vector<double> d;
  for (auto& q : o.positions)
    if (q.x > 0.3 && q.x < 7.7 && q.y > 0.3 && q.y < 7.7) d.push_back(dist_building_scene(q));
  ASSERT_FALSE(d.empty());
  double s2 = 0;
  for (double x : d) s2 += x * x;
  std::sort(d.begin(), d.end());
  double rms = std::sqrt(s2 / d.size()), p95 = d[d.size() * 95 / 100];
  EXPECT_LE(rms, 0.5 * p.voxel_size);
  EXPECT_LE(p95, p.voxel_size);
  // Walls and roof are there: output vertices close to the middle of each wall and of the roof.
  auto near = [&](Vec3 c) {
    double best = INFINITY;
    for (auto& q : o.positions) best = std::min(best, owt::norm(q - c));
    return best;
  };
  EXPECT_LT(near({4, kBy0, 1.2}), p.voxel_size);
  EXPECT_LT(near({kBx1, 4.2, 1.2}), p.voxel_size);
  EXPECT_LT(near({4, kBy1, 1.2}), p.voxel_size);
  EXPECT_LT(near({kBx0, 4.2, 1.2}), p.voxel_size);
  EXPECT_LT(near({4, 4.2, kBh}), p.voxel_size);
  // Single-sided: area ratio to the visible surface (ground minus footprint + walls + roof).
  double true_area = 64 - 2 * 2.5 + 2 * (2 + 2.5) * kBh + 2 * 2.5;
  double ratio = area(o) / true_area;
  EXPECT_GE(ratio, 0.95);
  EXPECT_LE(ratio, 1.10);
  // Outward orientation: the roof faces point up.
  double up = 0;
  for (auto& t : o.triangles) {
    Vec3 c = (o.positions[t[0]] + o.positions[t[1]] + o.positions[t[2]]) / 3.0;
    if (std::fabs(c.z - kBh) < 0.05 && c.x > 3.3 && c.x < 4.7 && c.y > 3.3 && c.y < 5.2)
      up += owt::triangle_area_vector(o.positions[t[0]], o.positions[t[1]], o.positions[t[2]]).z;
  }
  EXPECT_GT(up, 0);
  std::printf("building: faces %zu rms %.4f p95 %.4f area ratio %.4f\n", r.faces, rms, p95, ratio);
}

// The exact band and OpenVDB's meshToVolume band hold the same distances: the remeshed surfaces
// agree up to float rounding at a handful of crossings.
TEST(Remesh, ExactBandMatchesOpenVdbBand) {
  TriangleSoup s = building_scene(false);
  owt::RemeshParams p;
  p.voxel_size = 0.1;
  owt::RemeshResult exact = owt::remesh(s, p);
  p.band = owt::BandMethod::openvdb;
  owt::RemeshResult vdb = owt::remesh(s, p);
  expect_clean(exact, "exact band");
  expect_clean(vdb, "openvdb band");
  // meshToVolume's distances away from the faces it rasterised are not all exact, so a few
  // voxels near the band limit fall on the other side of it.
  EXPECT_NEAR(double(exact.signed_voxels) / double(vdb.signed_voxels), 1.0, 0.02);
  EXPECT_GT(vdb.band_voxels, exact.band_voxels);  // VDB's band is wider than what the sign needs
  const double df = std::fabs(double(exact.faces) - double(vdb.faces));
  EXPECT_LE(df, 0.001 * double(vdb.faces));
  const double ae = area(owt::soup_from_mesh(exact.mesh)), av = area(owt::soup_from_mesh(vdb.mesh));
  EXPECT_NEAR(ae / av, 1.0, 1e-3);
}

TEST(Remesh, FloatersAndSinkersAreDropped) {
  TriangleSoup s = building_scene(true);
  owt::RemeshResult r = owt::remesh(s, {});
  expect_clean(r, "floater");
  EXPECT_GE(r.components_dropped, 2u);
  EXPECT_GT(r.faces_dropped, 0u);
  EXPECT_EQ(r.components_before, 1 + r.components_dropped);
  TriangleSoup o = owt::soup_from_mesh(r.mesh);
  for (auto& q : o.positions) {
    ASSERT_FALSE(q.x > 5.8 && q.x < 6.5 && q.y > 5.8 && q.y < 6.5 && q.z > 1.0) << "floater kept";
    ASSERT_FALSE(q.z < -0.5) << "sinker kept";
  }
  // Keeping components above a small size keeps the floater too.
  owt::RemeshParams p;
  p.keep_components_above = 50;
  owt::RemeshResult r2 = owt::remesh(s, p);
  EXPECT_LT(r2.components_dropped, r.components_dropped);
  EXPECT_GT(r2.faces, r.faces);
}

TEST(Remesh, MemoryRefusalNamesAFittingVoxel) {
  TriangleSoup s = height_sheet(0, 0, 20, 20, 0.2, 0.0, 3);
  double need = owt::estimate_remesh_memory(s, 0.05);
  ASSERT_GT(need, 0);
  EXPECT_NEAR(owt::estimate_remesh_memory(s, 0.1) / need, 0.25, 0.1);  // sparse: ~ 1/h^2
  owt::RemeshParams p;
  p.max_memory_bytes = need / 3;
  try {
    owt::remesh(s, p);
    FAIL() << "expected UsageError";
  } catch (const owt::UsageError& e) {
    std::string m = e.what();
    auto k = m.find("--voxel ");
    ASSERT_NE(k, std::string::npos) << m;
    double fit = std::stod(m.substr(k + 8));
    EXPECT_GT(fit, 0.05);
    EXPECT_LE(owt::estimate_remesh_memory(s, fit), p.max_memory_bytes) << m;
    EXPECT_GT(owt::estimate_remesh_memory(s, fit - 0.005), p.max_memory_bytes) << m;
  }
  EXPECT_THROW(owt::remesh(s, [] { owt::RemeshParams q; q.voxel_size = 0; return q; }()), owt::UsageError);
  EXPECT_THROW(owt::remesh(s, [] { owt::RemeshParams q; q.voxel_size = -1; return q; }()), owt::UsageError);
  EXPECT_THROW(owt::remesh(s, [] { owt::RemeshParams q; q.sign_neighbours = 1; return q; }()), owt::UsageError);
}

TEST(Remesh, EmptyAndDegenerateInput) {
  TriangleSoup s;
  owt::RemeshResult r = owt::remesh(s, {});
  EXPECT_EQ(r.faces, 0u);
  EXPECT_FALSE(r.warnings.empty());
  s.positions = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  s.triangles = {{0, 1, 2}, {0, 0, 1}};
  r = owt::remesh(s, {});
  EXPECT_EQ(r.faces, 0u);
}

TEST(Remesh, MeshFromSoupRejectsNonManifold) {
  TriangleSoup s;
  s.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  s.triangles = {{0, 1, 2}, {0, 1, 3}, {0, 1, 4}};  // edge 0-1 used three times
  EXPECT_THROW(owt::mesh_from_soup(s), owt::InputError);
  s.triangles = {{0, 1, 2}, {1, 0, 3}};
  owt::SurfaceMesh m = owt::mesh_from_soup(s);
  EXPECT_EQ(m.n_faces(), 2u);
  TriangleSoup back = owt::soup_from_mesh(m);
  EXPECT_EQ(back.triangles.size(), 2u);
  EXPECT_EQ(owt::check_manifold(back).boundary_edges, 4u);
}


// The direct halfedge construction must give the same connectivity OpenMesh's add_face builds:
// every halfedge invariant holds, boundary loops close, and circulators see whole fans.
TEST(Remesh, MeshFromSoupConnectivity) {
  TriangleSoup s;
  const int n = 12;
  for (int y = 0; y <= n; ++y)
    for (int x = 0; x <= n; ++x) s.positions.push_back({double(x), double(y), 0.01 * x * y});
  auto id = [&](int x, int y) { return uint32_t(y * (n + 1) + x); };
  for (int y = 0; y < n; ++y)
    for (int x = 0; x < n; ++x) {
      if (x >= 4 && x < 7 && y >= 5 && y < 8) continue;  // a 3x3 hole: a second boundary loop
      s.triangles.push_back({id(x, y), id(x + 1, y), id(x + 1, y + 1)});
      s.triangles.push_back({id(x, y), id(x + 1, y + 1), id(x, y + 1)});
    }
  s.positions.push_back({100, 100, 100});  // an isolated vertex
  owt::SurfaceMesh m = owt::mesh_from_soup(s);
  ASSERT_EQ(m.n_faces(), s.triangles.size());
  ASSERT_EQ(m.n_vertices(), s.positions.size());
  std::size_t boundary_halfedges = 0;
  for (auto h : m.halfedges()) {
    EXPECT_EQ(m.next_halfedge_handle(m.prev_halfedge_handle(h)), h);
    EXPECT_EQ(m.to_vertex_handle(h), m.from_vertex_handle(m.next_halfedge_handle(h)));
    EXPECT_EQ(m.opposite_halfedge_handle(m.opposite_halfedge_handle(h)), h);
    if (m.is_boundary(h)) ++boundary_halfedges;
    else EXPECT_EQ(m.face_handle(m.next_halfedge_handle(h)), m.face_handle(h));
  }
  const owt::ManifoldCheck mc = owt::check_manifold(s);
  EXPECT_EQ(boundary_halfedges, mc.boundary_edges);
  EXPECT_EQ(boundary_halfedges, std::size_t(4 * n + 4 * 3));
  // Two boundary loops: the outer rim and the hole.
  std::set<int> visited;
  int loops = 0;
  for (auto h : m.halfedges()) {
    if (!m.is_boundary(h) || visited.count(h.idx())) continue;
    ++loops;
    auto g = h;
    do {
      visited.insert(g.idx());
      g = m.next_halfedge_handle(g);
    } while (g != h && visited.size() < 1000);
    EXPECT_EQ(g, h);
  }
  EXPECT_EQ(loops, 2);
  for (auto v : m.vertices()) {
    std::size_t faces_around = 0;
    for (auto f : m.vf_range(v)) {
      (void)f;
      ++faces_around;
    }
    std::size_t expected = 0;
    for (const auto& t : s.triangles) expected += t[0] == uint32_t(v.idx()) || t[1] == uint32_t(v.idx()) || t[2] == uint32_t(v.idx());
    EXPECT_EQ(faces_around, expected) << "vertex " << v.idx();
    if (expected > 0 && m.is_boundary(v)) EXPECT_TRUE(m.is_boundary(m.halfedge_handle(v)));
  }
  // Faces keep their vertex order.
  for (auto f : m.faces()) {
    std::vector<uint32_t> vs;
    for (auto v : m.fv_range(f)) vs.push_back(uint32_t(v.idx()));
    const owt::Tri& t = s.triangles[f.idx()];
    auto it = std::find(vs.begin(), vs.end(), t[0]);
    ASSERT_NE(it, vs.end());
    std::rotate(vs.begin(), it, vs.end());
    EXPECT_EQ(vs, (std::vector<uint32_t>{t[0], t[1], t[2]}));
  }
  // A pinched vertex (two fans meeting at one vertex) is refused.
  TriangleSoup p;
  p.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {-1, 0, 0}, {0, -1, 0}};
  p.triangles = {{0, 1, 2}, {0, 3, 4}};
  EXPECT_THROW(owt::mesh_from_soup(p), owt::InputError);
}

}  // namespace
