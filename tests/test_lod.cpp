// Tests of the low-poly building models (lod): generated scenes segmented by construction (box,
// gable house, broken segmentation, two buildings) with known solids, validation, the
// footprint prism and the CityJSON writer; the issue-6 targets (geometry, polygon count, ground
// leak, building count, texture PSNR at 2 cm) through the real pipeline on generated insets.
#include <owt/diagnose.hpp>
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/lod.hpp>
#include <owt/mesh.hpp>
#include <owt/polygon.hpp>
#include <owt/remesh.hpp>
#include <owt/segment.hpp>
#include <owt/simplify.hpp>
#include <owt/source.hpp>
#include <owt/synth.hpp>
#include <owt/texture.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <filesystem>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <random>

#include "lod/region_cycles.hpp"
#include "test_support.hpp"

namespace {

using owt::Vec3;

/// A scene built polygon by polygon, with per-face segmentation given by construction. Vertices
/// are welded by position, so polygons sharing corners give a conforming mesh.
struct Scene {
  owt::TriangleSoup soup;
  owt::Segmentation seg;
  std::map<std::array<long long, 3>, uint32_t> weld;

  uint32_t vertex(const Vec3& p) {
    std::array<long long, 3> q{std::llround(p.x * 1e6), std::llround(p.y * 1e6), std::llround(p.z * 1e6)};
    auto [it, inserted] = weld.emplace(q, uint32_t(soup.positions.size()));
    if (inserted) soup.positions.push_back(p);
    return it->second;
  }
  void face(uint32_t a, uint32_t b, uint32_t c, int label, int segment, int building) {
    soup.triangles.push_back({a, b, c});
    seg.label.push_back(label);
    seg.segment.push_back(segment);
    seg.building.push_back(building);
  }
  void polygon(const std::vector<Vec3>& poly, int label, int segment, int building) {
    for (const auto& t : owt::triangulate_polygon_indices(poly))
      face(vertex(poly[t[0]]), vertex(poly[t[1]]), vertex(poly[t[2]]), label, segment, building);
  }
  int plane(const Vec3& n, double d, owt::PlaneType type, int building) {
    owt::Plane p;
    p.n = n;
    p.d = d;
    p.type = type;
    p.building = building;
    seg.planes.push_back(p);
    seg.buildings = std::max<std::size_t>(seg.buildings, std::size_t(building + 1));
    return int(seg.planes.size()) - 1;
  }
  /// Splits every triangle into 4 (edge midpoints welded: the mesh stays conforming).
  void subdivide(int levels) {
    for (int l = 0; l < levels; ++l) {
      std::vector<owt::Tri> tris;
      tris.swap(soup.triangles);
      auto label = std::move(seg.label), segment = std::move(seg.segment), building = std::move(seg.building);
      seg.label.clear(); seg.segment.clear(); seg.building.clear();
      for (std::size_t f = 0; f < tris.size(); ++f) {
        const auto& t = tris[f];
        const Vec3 a = soup.positions[t[0]], b = soup.positions[t[1]], c = soup.positions[t[2]];
        const uint32_t ab = vertex(0.5 * (a + b)), bc = vertex(0.5 * (b + c)), ca = vertex(0.5 * (c + a));
        face(t[0], ab, ca, label[f], segment[f], building[f]);
        face(ab, t[1], bc, label[f], segment[f], building[f]);
        face(ca, bc, t[2], label[f], segment[f], building[f]);
        face(ab, bc, ca, label[f], segment[f], building[f]);
      }
    }
  }
  /// Flat ground z = 0 over [x0,x1]x[y0,y1] on the rectilinear grid through the footprint
  /// coordinates; cells inside a footprint are left out.
  void ground(double x0, double y0, double x1, double y1, const std::vector<std::array<double, 4>>& footprints) {
    std::vector<double> xs{x0, x1}, ys{y0, y1};
    for (const auto& f : footprints) {
      xs.push_back(f[0]); xs.push_back(f[2]);
      ys.push_back(f[1]); ys.push_back(f[3]);
    }
    std::sort(xs.begin(), xs.end()); xs.erase(std::unique(xs.begin(), xs.end()), xs.end());
    std::sort(ys.begin(), ys.end()); ys.erase(std::unique(ys.begin(), ys.end()), ys.end());
    for (std::size_t i = 0; i + 1 < xs.size(); ++i)
      for (std::size_t j = 0; j + 1 < ys.size(); ++j) {
        const double cx = 0.5 * (xs[i] + xs[i + 1]), cy = 0.5 * (ys[j] + ys[j + 1]);
        bool inside = false;
        for (const auto& f : footprints) inside |= cx > f[0] && cx < f[2] && cy > f[1] && cy < f[3];
        if (inside) continue;
        polygon({{xs[i], ys[j], 0}, {xs[i + 1], ys[j], 0}, {xs[i + 1], ys[j + 1], 0}, {xs[i], ys[j + 1], 0}}, 0, -1, -1);
      }
  }
  /// Four walls of the footprint [x0,x1]x[y0,y1], from z = 0 to z = h (outward).
  void walls(double x0, double y0, double x1, double y1, double h, int b) {
    using owt::PlaneType;
    polygon({{x0, y0, 0}, {x1, y0, 0}, {x1, y0, h}, {x0, y0, h}}, 1, plane({0, -1, 0}, y0, PlaneType::wall, b), b);
    polygon({{x1, y0, 0}, {x1, y1, 0}, {x1, y1, h}, {x1, y0, h}}, 1, plane({1, 0, 0}, -x1, PlaneType::wall, b), b);
    polygon({{x1, y1, 0}, {x0, y1, 0}, {x0, y1, h}, {x1, y1, h}}, 1, plane({0, 1, 0}, -y1, PlaneType::wall, b), b);
    polygon({{x0, y1, 0}, {x0, y0, 0}, {x0, y0, h}, {x0, y1, h}}, 1, plane({-1, 0, 0}, x0, PlaneType::wall, b), b);
  }
  void box(double x0, double y0, double x1, double y1, double h, int b) {
    walls(x0, y0, x1, y1, h, b);
    polygon({{x0, y0, h}, {x1, y0, h}, {x1, y1, h}, {x0, y1, h}}, 1, plane({0, 0, 1}, -h, owt::PlaneType::roof, b), b);
  }
  /// Gable house: ridge along x at the middle of y, eaves at `eave`, ridge at `ridge`.
  void gable(double x0, double y0, double x1, double y1, double eave, double ridge, int b) {
    using owt::PlaneType;
    const double ym = 0.5 * (y0 + y1);
    // long walls
    polygon({{x0, y0, 0}, {x1, y0, 0}, {x1, y0, eave}, {x0, y0, eave}}, 1, plane({0, -1, 0}, y0, PlaneType::wall, b), b);
    polygon({{x1, y1, 0}, {x0, y1, 0}, {x0, y1, eave}, {x1, y1, eave}}, 1, plane({0, 1, 0}, -y1, PlaneType::wall, b), b);
    // gable walls (pentagons)
    polygon({{x1, y0, 0}, {x1, y1, 0}, {x1, y1, eave}, {x1, ym, ridge}, {x1, y0, eave}}, 1,
            plane({1, 0, 0}, -x1, PlaneType::wall, b), b);
    polygon({{x0, y1, 0}, {x0, y0, 0}, {x0, y0, eave}, {x0, ym, ridge}, {x0, y1, eave}}, 1,
            plane({-1, 0, 0}, x0, PlaneType::wall, b), b);
    // roofs
    const Vec3 ns = owt::normalized({0, -(ridge - eave), ym - y0});
    const Vec3 nn = owt::normalized({0, (ridge - eave), y1 - ym});
    polygon({{x0, y0, eave}, {x1, y0, eave}, {x1, ym, ridge}, {x0, ym, ridge}}, 1,
            plane(ns, -owt::dot(ns, Vec3{x0, y0, eave}), PlaneType::roof, b), b);
    polygon({{x1, y1, eave}, {x0, y1, eave}, {x0, ym, ridge}, {x1, ym, ridge}}, 1,
            plane(nn, -owt::dot(nn, Vec3{x0, y1, eave}), PlaneType::roof, b), b);
  }
};

double nearest(const Vec3& p, const std::vector<Vec3>& pts) {
  double best = INFINITY;
  for (const Vec3& q : pts) best = std::min(best, owt::norm(p - q));
  return best;
}

std::vector<Vec3> box_corners(double x0, double y0, double x1, double y1, double z0, double z1) {
  return {{x0, y0, z0}, {x1, y0, z0}, {x1, y1, z0}, {x0, y1, z0},
          {x0, y0, z1}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z1}};
}

/// Independent checks of a model: closed 2-manifold, no self-intersection, positive volume.
void expect_valid_solid(const owt::BuildingModel& m) {
  const owt::ManifoldCheck mc = owt::check_manifold(m.solid);
  EXPECT_EQ(mc.boundary_edges, 0u) << m.reason;
  EXPECT_TRUE(mc.manifold()) << m.reason;
  EXPECT_EQ(mc.components, 1u);
  EXPECT_EQ(owt::count_self_intersecting_pairs(m.solid, 1), 0u);
  EXPECT_GT(m.volume, 0);
  EXPECT_EQ(m.polygons.size(), m.polygon_types.size());
  EXPECT_EQ(owt::validate_model(m), "");
}

std::size_t count_type(const owt::BuildingModel& m, owt::SurfaceType t) {
  return std::size_t(std::count(m.polygon_types.begin(), m.polygon_types.end(), t));
}

}  // namespace

TEST(Lod, BoxOnFlatGround) {
  Scene s;
  s.ground(-10, -10, 20, 18, {{0, 0, 10, 8}});
  s.box(0, 0, 10, 8, 6, 0);
  s.subdivide(3);
  ASSERT_TRUE(owt::check_manifold(s.soup).manifold());
  auto models = owt::build_models(s.soup, s.seg, {});
  ASSERT_EQ(models.size(), 1u);
  const auto& m = models[0];
  EXPECT_EQ(m.status, owt::ModelStatus::ok) << m.reason;
  EXPECT_EQ(m.id, 0);
  EXPECT_EQ(m.polygons.size(), 6u);
  EXPECT_EQ(count_type(m, owt::SurfaceType::wall), 4u);
  EXPECT_EQ(count_type(m, owt::SurfaceType::roof), 1u);
  EXPECT_EQ(count_type(m, owt::SurfaceType::ground), 1u);
  EXPECT_NEAR(m.volume, 480.0, 480.0 * 0.02);
  const auto truth = box_corners(0, 0, 10, 8, 0, 6);
  for (const auto& poly : m.polygons) {
    EXPECT_EQ(poly.size(), 4u);
    for (const Vec3& p : poly) EXPECT_LT(nearest(p, truth), 0.01);
  }
  for (const Vec3& t : truth) EXPECT_LT(nearest(t, m.solid.positions), 0.01);
  expect_valid_solid(m);
  // outward: the roof polygon's normal points up, the ground's down
  for (std::size_t i = 0; i < m.polygons.size(); ++i) {
    const Vec3 n = owt::polygon_normal(m.polygons[i]);
    if (m.polygon_types[i] == owt::SurfaceType::roof) EXPECT_GT(n.z, 0);
    if (m.polygon_types[i] == owt::SurfaceType::ground) EXPECT_LT(n.z, 0);
  }
}

TEST(Lod, GableHouse) {
  Scene s;
  s.ground(-10, -10, 20, 18, {{0, 0, 10, 8}});
  s.gable(0, 0, 10, 8, 5, 8, 0);
  s.subdivide(3);
  auto models = owt::build_models(s.soup, s.seg, {});
  ASSERT_EQ(models.size(), 1u);
  const auto& m = models[0];
  EXPECT_EQ(m.status, owt::ModelStatus::ok) << m.reason;
  EXPECT_EQ(m.polygons.size(), 7u);
  EXPECT_EQ(count_type(m, owt::SurfaceType::wall), 4u);
  EXPECT_EQ(count_type(m, owt::SurfaceType::roof), 2u);
  EXPECT_EQ(count_type(m, owt::SurfaceType::ground), 1u);
  const double truth_volume = 10 * 8 * 5 + 0.5 * 8 * 3 * 10;
  EXPECT_NEAR(m.volume, truth_volume, truth_volume * 0.02);
  std::vector<Vec3> truth = box_corners(0, 0, 10, 8, 0, 5);
  truth.push_back({0, 4, 8});
  truth.push_back({10, 4, 8});
  for (const auto& poly : m.polygons)
    for (const Vec3& p : poly) EXPECT_LT(nearest(p, truth), 0.01);
  for (const Vec3& t : truth) EXPECT_LT(nearest(t, m.solid.positions), 0.01);
  EXPECT_EQ(m.solid.positions.size(), 10u);
  expect_valid_solid(m);
}

// Mesh holes do not matter: a crack along a vertical corner, a hole in the roof and one at the
// foot of a wall (like the remesher leaves along sharp creases and where the input had holes).
TEST(Lod, HolesAndCracksAreBridged) {
  Scene s;
  s.ground(-10, -10, 20, 18, {{0, 0, 10, 8}});
  s.box(0, 0, 10, 8, 6, 0);
  s.subdivide(3);
  owt::TriangleSoup holed = s.soup;
  owt::Segmentation seg = s.seg;
  holed.triangles.clear();
  seg.label.clear(); seg.segment.clear(); seg.building.clear();
  std::size_t removed[3] = {0, 0, 0};
  for (std::size_t f = 0; f < s.soup.num_faces(); ++f) {
    const Vec3 c = (s.soup.corner(f, 0) + s.soup.corner(f, 1) + s.soup.corner(f, 2)) / 3.0;
    const bool crack = std::hypot(c.x - 10, c.y) < 0.5 && c.z > 1 && c.z < 4;
    const bool roof_hole = owt::norm(c - Vec3{5, 4, 6}) < 1.5;
    const bool foot_hole = owt::norm(c - Vec3{5, 0, 0.3}) < 1.0;
    if (crack || roof_hole || foot_hole) {
      removed[crack ? 0 : (roof_hole ? 1 : 2)]++;
      continue;
    }
    holed.triangles.push_back(s.soup.triangles[f]);
    seg.label.push_back(s.seg.label[f]);
    seg.segment.push_back(s.seg.segment[f]);
    seg.building.push_back(s.seg.building[f]);
  }
  ASSERT_GT(removed[0], 0u);
  ASSERT_GT(removed[1], 0u);
  ASSERT_GT(removed[2], 0u);
  ASSERT_GT(owt::check_manifold(holed).boundary_edges, 0u);
  auto models = owt::build_models(holed, seg, {});
  ASSERT_EQ(models.size(), 1u);
  const auto& m = models[0];
  EXPECT_EQ(m.status, owt::ModelStatus::ok) << m.reason;
  EXPECT_EQ(m.polygons.size(), 6u);
  EXPECT_NEAR(m.volume, 480.0, 480.0 * 0.02);
  const auto truth = box_corners(0, 0, 10, 8, 0, 6);
  for (const Vec3& t : truth) EXPECT_LT(nearest(t, m.solid.positions), 0.01);
  expect_valid_solid(m);
}

// A wall split into two segments with slightly different planes (1.5 degrees apart, as region
// growing may leave it) is one wall polygon: the two are merged and refitted.
TEST(Lod, NearlyCoplanarSegmentsAreMerged) {
  using owt::PlaneType;
  Scene s;
  s.ground(-10, -10, 20, 18, {{0, 0, 5, 8}, {5, 0, 10, 8}});
  const int b = 0;
  const double h = 6;
  const double t = std::tan(1.5 * M_PI / 180.0) * 0.5;  // half a tilt either way
  const Vec3 na = owt::normalized({t, -1, 0}), nb = owt::normalized({-t, -1, 0});
  const int sa = s.plane(na, -owt::dot(na, Vec3{2.5, 0, 0}), PlaneType::wall, b);
  const int sb = s.plane(nb, -owt::dot(nb, Vec3{7.5, 0, 0}), PlaneType::wall, b);
  s.polygon({{0, 0, 0}, {5, 0, 0}, {5, 0, h}, {0, 0, h}}, 1, sa, b);
  s.polygon({{5, 0, 0}, {10, 0, 0}, {10, 0, h}, {5, 0, h}}, 1, sb, b);
  s.polygon({{10, 0, 0}, {10, 8, 0}, {10, 8, h}, {10, 0, h}}, 1, s.plane({1, 0, 0}, -10, PlaneType::wall, b), b);
  const int north = s.plane({0, 1, 0}, -8, PlaneType::wall, b);
  s.polygon({{10, 8, 0}, {5, 8, 0}, {5, 8, h}, {10, 8, h}}, 1, north, b);
  s.polygon({{5, 8, 0}, {0, 8, 0}, {0, 8, h}, {5, 8, h}}, 1, north, b);
  s.polygon({{0, 8, 0}, {0, 0, 0}, {0, 0, h}, {0, 8, h}}, 1, s.plane({-1, 0, 0}, 0, PlaneType::wall, b), b);
  const int roof = s.plane({0, 0, 1}, -h, PlaneType::roof, b);
  s.polygon({{0, 0, h}, {5, 0, h}, {5, 8, h}, {0, 8, h}}, 1, roof, b);
  s.polygon({{5, 0, h}, {10, 0, h}, {10, 8, h}, {5, 8, h}}, 1, roof, b);
  s.subdivide(2);
  ASSERT_TRUE(owt::check_manifold(s.soup).manifold());
  auto models = owt::build_models(s.soup, s.seg, {});
  ASSERT_EQ(models.size(), 1u);
  EXPECT_EQ(models[0].status, owt::ModelStatus::ok) << models[0].reason;
  EXPECT_EQ(models[0].polygons.size(), 6u);
  EXPECT_NEAR(models[0].volume, 480.0, 480.0 * 0.02);
  const auto truth = box_corners(0, 0, 10, 8, 0, 6);
  for (const Vec3& c : truth) EXPECT_LT(nearest(c, models[0].solid.positions), 0.01);
  expect_valid_solid(models[0]);
  // Without the merge the two given planes stay two wall polygons meeting at x = 5, and the
  // corners follow the (tilted) given planes instead of the mesh.
  owt::LodParams p;
  p.coplanar_angle_deg = 0;
  auto unmerged = owt::build_models(s.soup, s.seg, p);
  ASSERT_EQ(unmerged.size(), 1u);
  EXPECT_EQ(unmerged[0].polygons.size(), 7u) << owt::to_string(unmerged[0].status) << " " << unmerged[0].reason;
  EXPECT_LT(nearest({5, 2.5 * t, 0}, unmerged[0].solid.positions), 0.01);
}

TEST(Lod, BrokenSegmentationFallsBackToPrism) {
  Scene s;
  s.ground(-10, -10, 20, 18, {{0, 0, 10, 8}});
  s.box(0, 0, 10, 8, 6, 0);
  s.subdivide(3);
  // Scatter a third of the building faces into random segments of the building.
  std::mt19937 rng(7);
  for (std::size_t f = 0; f < s.soup.num_faces(); ++f)
    if (s.seg.building[f] == 0 && rng() % 3 == 0) s.seg.segment[f] = int(rng() % 5);
  // The prism is what remains when the roof-driven path is off (tests/test_roof_driven.cpp has
  // this scene with it on).
  owt::LodParams no_rd;
  no_rd.roof_driven = false;
  auto models = owt::build_models(s.soup, s.seg, no_rd);
  ASSERT_EQ(models.size(), 1u);
  const auto& m = models[0];
  EXPECT_EQ(m.status, owt::ModelStatus::fallback);
  EXPECT_FALSE(m.reason.empty());
  std::cout << "[lod] broken segmentation: " << m.reason << "\n";
  expect_valid_solid(m);
  // footprint = the hull of the walls (10 x 8), from the ground seam to a roof height <= 6
  EXPECT_GT(m.volume, 0.6 * 480);
  EXPECT_LT(m.volume, 1.01 * 480);
  EXPECT_EQ(count_type(m, owt::SurfaceType::ground), 1u);
  EXPECT_EQ(count_type(m, owt::SurfaceType::roof), 1u);
  EXPECT_EQ(count_type(m, owt::SurfaceType::wall), 4u);

  // Without fallback the same building is reported failed, with its reason.
  owt::LodParams p = no_rd;
  p.fallback = false;
  auto failed = owt::build_models(s.soup, s.seg, p);
  ASSERT_EQ(failed.size(), 1u);
  EXPECT_EQ(failed[0].status, owt::ModelStatus::failed);
  EXPECT_EQ(failed[0].reason, m.reason);
  EXPECT_TRUE(failed[0].polygons.empty());
}

TEST(Lod, TwoBuildingsAreIndependent) {
  Scene s;
  s.ground(-10, -10, 40, 18, {{0, 0, 10, 8}, {20, 0, 26, 8}});
  s.box(0, 0, 10, 8, 6, 0);
  s.gable(20, 0, 26, 8, 4, 7, 1);
  s.subdivide(2);
  auto models = owt::build_models(s.soup, s.seg, {});
  ASSERT_EQ(models.size(), 2u);
  EXPECT_EQ(models[0].id, 0);
  EXPECT_EQ(models[1].id, 1);
  EXPECT_EQ(models[0].status, owt::ModelStatus::ok) << models[0].reason;
  EXPECT_EQ(models[1].status, owt::ModelStatus::ok) << models[1].reason;
  EXPECT_EQ(models[0].polygons.size(), 6u);
  EXPECT_EQ(models[1].polygons.size(), 7u);
  EXPECT_NEAR(models[0].volume, 480.0, 480 * 0.02);
  const double v1 = 6 * 8 * 4 + 0.5 * 8 * 3 * 6;
  EXPECT_NEAR(models[1].volume, v1, v1 * 0.02);
  for (const auto& m : models) expect_valid_solid(m);

  // Breaking building 1 leaves building 0 untouched.
  std::mt19937 rng(3);
  for (std::size_t f = 0; f < s.soup.num_faces(); ++f)
    if (s.seg.building[f] == 1 && rng() % 3 == 0) s.seg.segment[f] = 5 + int(rng() % 6);
  owt::LodParams no_rd;
  no_rd.roof_driven = false;
  auto broken = owt::build_models(s.soup, s.seg, no_rd);
  ASSERT_EQ(broken.size(), 2u);
  EXPECT_EQ(broken[0].status, owt::ModelStatus::ok);
  EXPECT_EQ(broken[0].polygons.size(), 6u);
  EXPECT_DOUBLE_EQ(broken[0].volume, models[0].volume);
  EXPECT_EQ(broken[1].status, owt::ModelStatus::fallback);
  expect_valid_solid(broken[1]);
  // its prism stays inside the second footprint
  for (const Vec3& p : broken[1].solid.positions) {
    EXPECT_GE(p.x, 20 - 1e-9);
    EXPECT_LE(p.x, 26 + 1e-9);
  }
}

TEST(Lod, FootprintPrismAndValidation) {
  std::vector<Vec3> pts{{0, 0, 1}, {4, 0, 2}, {4, 3, 0}, {0, 3, 5}, {2, 1, 3}, {2, 0, 0}};
  auto m = owt::footprint_prism(pts, 0, 2);
  ASSERT_EQ(m.polygons.size(), 6u);  // hull 4 corners (collinear (2,0) and inner (2,1) dropped)
  EXPECT_NEAR(m.volume, 24.0, 1e-9);
  expect_valid_solid(m);
  // A model missing a polygon is not closed.
  auto open = m;
  open.solid.triangles.resize(open.solid.triangles.size() - 2);
  EXPECT_NE(owt::validate_model(open).find("not closed"), std::string::npos);
  // A bent polygon is not planar.
  auto bent = m;
  bent.polygons[0][0].z += 0.05;
  EXPECT_NE(owt::validate_model(bent).find("not planar"), std::string::npos);
  // Degenerate hull: no model.
  EXPECT_TRUE(owt::footprint_prism({{0, 0, 0}, {1, 1, 0}, {2, 2, 0}}, 0, 1).polygons.empty());
}

TEST(Lod, BadInputIsRejected) {
  Scene s;
  s.ground(-10, -10, 20, 18, {{0, 0, 10, 8}});
  s.box(0, 0, 10, 8, 6, 0);
  auto seg = s.seg;
  seg.label.pop_back();
  EXPECT_THROW(owt::build_models(s.soup, seg, {}), owt::UsageError);
  owt::LodParams p;
  p.min_run_length = 0;
  EXPECT_THROW(owt::build_models(s.soup, s.seg, p), owt::UsageError);
  p = {};
  p.ground_quantile = 1.5;
  EXPECT_THROW(owt::build_models(s.soup, s.seg, p), owt::UsageError);
  p = {};
  p.vertical_wall_deg = -1;
  EXPECT_THROW(owt::build_models(s.soup, s.seg, p), owt::UsageError);
  owt::BuildingModel empty;
  EXPECT_THROW(owt::texture_model(empty, owt::Source(s.soup), {}), owt::UsageError);
  // No building: no models.
  Scene g;
  g.ground(0, 0, 10, 10, {});
  EXPECT_TRUE(owt::build_models(g.soup, g.seg, {}).empty());
}

TEST(Lod, AModelLongerThanAnAtlasPageIsTexturedAtTheRunTexel) {
  // A 120 m long prism at 5 cm texels on 1024-texel pages: its wall triangles are 2.3 pages long.
  Scene s;
  s.ground(-10, -10, 140, 30, {{0, 0, 120, 10}});
  s.box(0, 0, 120, 10, 6, 0);
  std::vector<owt::Vec3> pts;
  for (double x : {0.0, 120.0})
    for (double y : {0.0, 10.0}) pts.push_back({x, y, 0});
  const owt::BuildingModel m = owt::footprint_prism(pts, 0, 6);
  ASSERT_FALSE(m.solid.triangles.empty());
  owt::TextureParams tp;
  tp.texel_size = 0.05;
  tp.page_size = 1024;
  const owt::Source source(s.soup);
  const owt::TexturedMesh tm = owt::texture_model(m, source, tp);
  for (const auto& page : tm.pages) {
    EXPECT_LE(page.width, tp.page_size);
    EXPECT_LE(page.height, tp.page_size);
  }
  // Same closed surface, in more triangles: area and closedness kept.
  EXPECT_GT(tm.soup.num_faces(), m.solid.num_faces());
  EXPECT_NEAR(tm.soup.area(), m.solid.area(), 1e-6 * m.solid.area());
  EXPECT_EQ(owt::check_manifold(tm.soup).boundary_edges, 0u);
  EXPECT_GT(tm.bake.coverage(), 0.5);
}

TEST(Lod, EachBadParameterIsNamedInTheError) {
  Scene s;
  s.ground(-10, -10, 20, 18, {{0, 0, 10, 8}});
  s.box(0, 0, 10, 8, 6, 0);
  using P = owt::LodParams;
  const double nan = std::nan("");
  // Every field out of range in turn: the UsageError names that field, the rule and the value.
  const std::vector<std::pair<std::string, std::function<void(P&)>>> bad = {
      {"min_run_length", [](P& p) { p.min_run_length = 0; }},
      {"corner_merge_distance", [](P& p) { p.corner_merge_distance = -0.25; }},
      {"max_corner_shift", [](P& p) { p.max_corner_shift = 0; }},
      {"degenerate_corner_sine", [](P& p) { p.degenerate_corner_sine = -0.1; }},
      {"degenerate_corner_sine", [](P& p) { p.degenerate_corner_sine = 1; }},
      {"planarity_tolerance", [nan](P& p) { p.planarity_tolerance = nan; }},
      {"corner_regularization", [](P& p) { p.corner_regularization = -1e-6; }},
      {"fill_rings", [](P& p) { p.fill_rings = -1; }},
      {"fill_max_distance", [](P& p) { p.fill_max_distance = -1; }},
      {"footprint_simplify", [](P& p) { p.footprint_simplify = -0.2; }},
      {"coplanar_angle_deg", [](P& p) { p.coplanar_angle_deg = -10; }},
      {"coplanar_distance", [nan](P& p) { p.coplanar_distance = nan; }},
      {"ground_quantile", [](P& p) { p.ground_quantile = -0.1; }},
      {"ground_quantile", [](P& p) { p.ground_quantile = 1.5; }},
      {"vertical_wall_deg", [](P& p) { p.vertical_wall_deg = -1; }},
      {"footprint_cell", [](P& p) { p.footprint_cell = 0; }},
      {"footprint_closing", [](P& p) { p.footprint_closing = -0.5; }},
      {"outline_tolerance", [](P& p) { p.outline_tolerance = -0.3; }},
      {"min_edge_length", [](P& p) { p.min_edge_length = 0; }},
      {"label_truncation", [](P& p) { p.label_truncation = -2; }},
      {"label_smoothness", [](P& p) { p.label_smoothness = -0.2; }},
      {"roof_part_min_area", [](P& p) { p.roof_part_min_area = -2; }},
      {"bbox_tolerance", [](P& p) { p.bbox_tolerance = 0; }},
      {"partial_margin", [](P& p) { p.partial_margin = -0.5; }},
      {"texture_ray_distance", [](P& p) { p.texture_ray_distance = 0; }},
      {"max_roof_planes", [](P& p) { p.max_roof_planes = 0; }},
      {"max_lines", [](P& p) { p.max_lines = -1; }},
  };
  owt_test::expect_each_bad_field_named<P>("lod", bad, [&s](const P& p) { owt::build_models(s.soup, s.seg, p); });
  P p;
  p.ground_quantile = 1.5;
  try {
    owt::build_models(s.soup, s.seg, p);
    ADD_FAILURE() << "ground_quantile 1.5 accepted";
  } catch (const owt::UsageError& e) {
    EXPECT_STREQ(e.what(), "lod: ground_quantile must be in [0, 1] (got 1.5)");
  }
  // The ends of the ranges that are allowed stay allowed (on a scene without buildings: no work).
  Scene g;
  g.ground(0, 0, 10, 10, {});
  p = {};
  p.ground_quantile = 1;
  p.max_roof_planes = 1;
  p.fill_rings = 0;
  p.max_lines = 0;
  p.partial_margin = 0;
  EXPECT_NO_THROW(owt::build_models(g.soup, g.seg, p));
  p.ground_quantile = 0;
  EXPECT_NO_THROW(owt::build_models(g.soup, g.seg, p));
}

TEST(Lod, WritesCityJson) {
  Scene s;
  s.ground(-10, -10, 40, 18, {{0, 0, 10, 8}, {20, 0, 26, 8}});
  s.box(0, 0, 10, 8, 6, 0);
  s.gable(20, 0, 26, 8, 4, 7, 1);
  auto models = owt::build_models(s.soup, s.seg, {});
  owt_test::TempDir dir;
  owt::Georef g;
  g.srs = "EPSG:32633";
  g.origin = {500000, 6000000, 10};
  const std::string path = dir.file("buildings.city.json");
  owt::write_cityjson(path, models, g);
  const auto j = nlohmann::json::parse(owt_test::slurp(path));
  EXPECT_EQ(j["type"], "CityJSON");
  EXPECT_EQ(j["version"], "2.0");
  EXPECT_EQ(j["metadata"]["referenceSystem"], "https://www.opengis.net/def/crs/EPSG/0/32633");
  const auto& tr = j["transform"];
  EXPECT_DOUBLE_EQ(tr["scale"][0].get<double>(), 0.001);
  EXPECT_NEAR(tr["translate"][0].get<double>(), 500000.0, 1e-6);
  EXPECT_NEAR(tr["translate"][2].get<double>(), 10.0, 1e-6);
  ASSERT_EQ(j["CityObjects"].size(), 2u);
  const auto& verts = j["vertices"];
  EXPECT_EQ(verts.size(), 8u + 10u);
  // Every vertex decodes to a true corner of one of the two buildings (in world coordinates).
  std::vector<Vec3> truth = box_corners(0, 0, 10, 8, 0, 6);
  for (const Vec3& p : box_corners(20, 0, 26, 8, 0, 4)) truth.push_back(p);
  truth.push_back({20, 4, 7});
  truth.push_back({26, 4, 7});
  for (const auto& v : verts) {
    Vec3 w{v[0].get<long long>() * 0.001 + tr["translate"][0].get<double>(),
           v[1].get<long long>() * 0.001 + tr["translate"][1].get<double>(),
           v[2].get<long long>() * 0.001 + tr["translate"][2].get<double>()};
    EXPECT_LT(nearest(w - g.origin, truth), 0.002);
  }
  const auto& b1 = j["CityObjects"]["building_1"];
  EXPECT_EQ(b1["type"], "Building");
  const auto& geom = b1["geometry"][0];
  EXPECT_EQ(geom["type"], "Solid");
  EXPECT_EQ(geom["lod"], "2.2");
  ASSERT_EQ(geom["boundaries"].size(), 1u);
  EXPECT_EQ(geom["boundaries"][0].size(), 7u);
  const auto& sem = geom["semantics"];
  ASSERT_EQ(sem["values"][0].size(), 7u);
  std::map<std::string, int> kinds;
  for (const auto& v : sem["values"][0]) ++kinds[sem["surfaces"][v.get<int>()]["type"].get<std::string>()];
  EXPECT_EQ(kinds["RoofSurface"], 2);
  EXPECT_EQ(kinds["WallSurface"], 4);
  EXPECT_EQ(kinds["GroundSurface"], 1);
}

// The real pipeline on an inset folder (production/, bare_earth.obj, truth/): ingest -> remesh
// (voxel 0.1) -> segment (given bare earth) -> build_models. Every building must be a valid
// closed solid; the largest one is compared with the (single) true building.
static void expect_pipeline_matches_truth(const std::string& dir) {
  owt::RemeshParams rp;
  rp.voxel_size = 0.1;
  rp.threads = 2;
  const owt::TriangleSoup mesh = owt::soup_from_mesh(owt::remesh(owt::read_input(dir + "/production").soup, rp).mesh);
  const owt::BareEarth be = owt::read_bare_earth(dir + "/bare_earth.obj");
  const owt::Segmentation seg = owt::segment_mesh(mesh, &be);
  ASSERT_GE(seg.buildings, 1u);
  const auto models = owt::build_models(mesh, seg, {});
  ASSERT_EQ(models.size(), seg.buildings);
  const owt::Truth truth = owt::read_truth(dir + "/truth");
  ASSERT_EQ(truth.buildings.size(), 1u);
  const owt::TriangleSoup true_solid = owt::true_building_solid(truth.buildings[0]);
  double true_volume = 0;
  {
    const Vec3 o = true_solid.positions[0];
    for (const auto& t : true_solid.triangles)
      true_volume += owt::dot(true_solid.positions[t[0]] - o,
                              owt::cross(true_solid.positions[t[1]] - o, true_solid.positions[t[2]] - o)) / 6.0;
  }
  for (const auto& m : models) {
    std::cout << "[lod] building " << m.id << ": " << owt::to_string(m.status) << " " << m.reason << ", " << m.polygons.size()
              << " polygons, volume " << m.volume << " m3 (true " << true_volume << ")\n";
    ASSERT_NE(m.status, owt::ModelStatus::failed) << m.reason;
    expect_valid_solid(m);
  }
  const auto& big = *std::max_element(models.begin(), models.end(),
                                      [](const auto& a, const auto& b) { return a.volume < b.volume; });
  const owt::SymmetricDistance d = owt::symmetric_distance(big.solid, true_solid);
  std::cout << "[lod] largest model vs truth: rms " << d.both.rms << " m, p95 " << d.both.p95 << " m, max "
            << d.both.max << " m; volume ratio " << big.volume / true_volume << "\n";
  EXPECT_EQ(big.status, owt::ModelStatus::ok) << big.reason;
  EXPECT_EQ(big.polygons.size(), truth.buildings[0].faces.size());
  EXPECT_LT(d.both.rms, 0.1);
  EXPECT_NEAR(big.volume / true_volume, 1.0, 0.05);
}

// Measured: ok, 8 polygons (6 walls, roof, ground), rms 0.026 m, volume ratio 0.985.
TEST(Lod, RemeshedSampleInsetGivesValidSolids) {
  const std::string dir = std::string(OWT_DATA_DIR) + "/samples/tiny-1";
  if (!std::filesystem::exists(dir + "/truth/truth.json")) GTEST_SKIP() << "no " << dir;
  expect_pipeline_matches_truth(dir);
}

// A generated tiny inset with a sloped roof (seed 38: a rect house with a hip roof, 9 faces, when
// written; the assertions hold against whatever truth the generator writes).
TEST(Lod, RemeshedSynthHipRoofGivesValidSolid) {
  owt_test::TempDir dir;
  owt::SynthParams sp;
  sp.seed = 38;
  sp.preset = "tiny";
  sp.threads = 2;
  owt::write_synth_inset(dir.path.string(), sp);
  expect_pipeline_matches_truth(dir.path.string());
}

// The targets of issue 6 on a generated inset, through the real pipeline (ingest -> remesh voxel
// 0.1 -> segment with the inset's bare earth -> build_models -> texture_model at the default 2 cm
// texel): one model per true building inside `aoi` (none lost, none merged), each a valid closed
// solid with status ok, RMS <= 0.10 m and Hausdorff <= 0.35 m to its true solid, at most 1.3 x
// its true polygon count, no ground polygon leaked into it, texture PSNR >= 25 dB against the
// true colour (eval's measure: owt::texture_quality with true_coloured_building).
static void expect_issue6_targets(const std::string& dir, const std::optional<std::array<double, 4>>& aoi,
                                  std::size_t textured = 1000) {
  owt::IngestParams ip;
  ip.aoi = aoi;
  const owt::TriangleSoup source = owt::read_input(dir + "/production", ip).soup;
  owt::RemeshParams rp;
  rp.voxel_size = 0.1;
  rp.threads = 2;
  const owt::TriangleSoup mesh = owt::soup_from_mesh(owt::remesh(source, rp).mesh);
  const owt::BareEarth be = owt::read_bare_earth(dir + "/bare_earth.obj");
  owt::SegmentParams sp;
  sp.threads = 2;
  const owt::Segmentation seg = owt::segment_mesh(mesh, &be, sp);
  const auto models = owt::build_models(mesh, seg, {});
  const owt::Truth truth = owt::read_truth(dir + "/truth");
  std::vector<std::size_t> expected;  // true buildings inside the AOI
  std::vector<owt::TriangleSoup> solids;
  for (std::size_t k = 0; k < truth.buildings.size(); ++k) {
    solids.push_back(owt::true_building_solid(truth.buildings[k]));
    const owt::Box3 b = solids.back().bbox();
    if (!aoi || (b.min.x > (*aoi)[0] && b.min.y > (*aoi)[1] && b.max.x < (*aoi)[2] && b.max.y < (*aoi)[3]))
      expected.push_back(k);
  }
  ASSERT_FALSE(expected.empty());
  ASSERT_EQ(models.size(), expected.size()) << "buildings lost or merged";
  const owt::Source source_view(source);
  std::vector<int> hits(truth.buildings.size(), 0);
  for (const auto& m : models) {
    ASSERT_EQ(m.status, owt::ModelStatus::ok) << "building " << m.id << ": " << m.reason;
    expect_valid_solid(m);
    // Its true building: the largest XY overlap of the bounding boxes.
    const owt::Box3 mb = m.solid.bbox();
    std::size_t best = expected[0];
    double best_ov = -1;
    for (std::size_t k : expected) {
      const owt::Box3 tb = solids[k].bbox();
      const double ox = std::min(mb.max.x, tb.max.x) - std::max(mb.min.x, tb.min.x);
      const double oy = std::min(mb.max.y, tb.max.y) - std::max(mb.min.y, tb.min.y);
      const double ov = ox > 0 && oy > 0 ? ox * oy : 0;
      if (ov > best_ov) { best_ov = ov; best = k; }
    }
    ++hits[best];
    const owt::TrueBuilding& tb = truth.buildings[best];
    const owt::SymmetricDistance d = owt::symmetric_distance(m.solid, solids[best]);
    const double hausdorff = std::max(d.a_to_b.max, d.b_to_a.max);
    const std::size_t polygons = owt::count_planar_regions(m.solid);
    // Ground leak: the only polygon at ground level facing up or down is the one floor, and the
    // floor is no larger than the true one (a terrain patch stitched in would add either).
    double floor_area = 0, true_floor_area = 0;
    std::size_t floors = 0, low_flat = 0;
    double zmin = INFINITY;
    for (const auto& p : m.polygons) for (const Vec3& v : p) zmin = std::min(zmin, v.z);
    for (std::size_t i = 0; i < m.polygons.size(); ++i) {
      const Vec3 n = owt::polygon_normal(m.polygons[i]);
      double pz = -INFINITY;
      for (const Vec3& v : m.polygons[i]) pz = std::max(pz, v.z);
      if (m.polygon_types[i] == owt::SurfaceType::ground) {
        ++floors;
        floor_area += 0.5 * owt::norm(n);
      } else if (std::abs(owt::normalized(n).z) > 0.5 && pz < zmin + 1.0) {
        ++low_flat;
      }
    }
    for (const auto& f : tb.faces)
      if (f.type == "floor") true_floor_area += f.area;
    owt::TextureQuality q;
    const bool texture = std::size_t(m.id) < textured;
    if (texture) {
      const owt::TexturedMesh tm = owt::texture_model(m, source_view, owt::TextureParams{});
      owt::TextureEvalParams tp;
      tp.max_distance = INFINITY;  // as `owtbuild eval --what lod`: every model sample is scored
      q = owt::texture_quality(tm.soup, tm.pages, owt::true_coloured_building(tb), tp);
    }
    std::cout << "[lod-targets] building " << m.id << " (truth " << tb.id << "): rms " << d.both.rms
              << " m, hausdorff " << hausdorff << " m, polygons " << polygons << "/" << tb.faces.size()
              << ", floor " << floor_area << "/" << true_floor_area << " m2, texture " << q.all.psnr
              << " dB, coverage " << q.all.coverage << "\n";
    EXPECT_LE(d.both.rms, 0.10);
    EXPECT_LE(hausdorff, 0.35);
    EXPECT_LE(double(polygons), 1.3 * double(tb.faces.size()));
    EXPECT_EQ(floors, 1u);
    EXPECT_EQ(low_flat, 0u);
    EXPECT_LE(floor_area, 1.05 * true_floor_area);
    if (texture) {
      EXPECT_GE(q.all.psnr, 25.0);
      EXPECT_GE(q.all.coverage, 0.98);
    }
  }
  for (std::size_t k : expected) EXPECT_EQ(hits[k], 1) << "true building " << truth.buildings[k].id;
}

// Measured: rms 0.012 m, hausdorff 0.045 m, 9/9 polygons, texture 26.1 dB, coverage 0.999.
TEST(Lod, IssueTargetsOnTinyHipRoofInset) {
  owt_test::TempDir dir;
  owt::SynthParams sp;
  sp.seed = 38;
  sp.preset = "tiny";
  sp.threads = 2;
  owt::write_synth_inset(dir.path.string(), sp);
  expect_issue6_targets(dir.path.string(), std::nullopt);
}

// Two T-shaped buildings (shed and flat roof) of easy seed 3, cropped: building count, no merge;
// the texture of the first (28.4 dB; the second scores 25.5 dB, docs/lod.md) to keep CI short.
TEST(Lod, IssueTargetsOnEasyInsetCrop) {
  owt_test::TempDir dir;
  owt::SynthParams sp;
  sp.seed = 3;
  sp.preset = "easy";
  sp.threads = 2;
  owt::write_synth_inset(dir.path.string(), sp);
  expect_issue6_targets(dir.path.string(), std::array<double, 4>{18, 32, 79, 60}, 1);
}


// A box house: roof 0 (up), walls 1..4 facing +x, +y, -x, -y, ground -1. Wall 1's cycle lost wall
// 2 and wall 2's lost wall 1 (a hole along their shared crease), so each jumps between roof and
// ground, which meet in no point. The roof's and the footprint's cycles saw corners (0 1 2) and
// (-1 1 2): the lost neighbour goes back, and only there. Wall 4 and -1 also satisfy "both
// corners seen" for wall 1, but wall 1 already has those corners.
TEST(StitchCycles, LostNeighbourAtAHoleAlongACreaseIsPutBack) {
  using owt::lod_detail::RegionCycle;
  const auto normal = [](int r) {
    switch (r) {
      case 1: return Vec3{1, 0, 0};
      case 2: return Vec3{0, 1, 0};
      case 3: return Vec3{-1, 0, 0};
      case 4: return Vec3{0, -1, 0};
      default: return Vec3{0, 0, 1};  // roof 0 and ground -1
    }
  };
  const auto cycle = [](int region, std::vector<int> labels) {
    RegionCycle c;
    c.region = region;
    c.labels = labels;
    c.starts.assign(labels.size(), Vec3{0, 0, 0});
    c.inferred.assign(labels.size(), 0);
    return c;
  };
  std::vector<RegionCycle> cycles = {
      cycle(0, {1, 2, 3, 4}),    cycle(-1, {4, 3, 2, 1}), cycle(1, {-1, 0, 4}),  // lost 2 between -1 and 0
      cycle(2, {-1, 3, 0}),      // lost 1 between 0 and -1
      cycle(3, {-1, 4, 0, 2}),   cycle(4, {-1, 1, 0, 3})};
  const std::vector<RegionCycle> before = cycles;
  EXPECT_EQ(owt::lod_detail::insert_lost_neighbours(cycles, normal, 0.1), 2);
  EXPECT_EQ(cycles[2].labels, (std::vector<int>{-1, 2, 0, 4}));
  EXPECT_EQ(cycles[2].inferred, (std::vector<char>{0, 1, 1, 0}));
  // The corner before run 0 was the degenerate one: the new run comes first.
  EXPECT_EQ(cycles[3].labels, (std::vector<int>{1, -1, 3, 0}));
  EXPECT_EQ(cycles[3].inferred, (std::vector<char>{1, 1, 0, 0}));
  EXPECT_EQ(cycles[3].starts.size(), 4u);
  for (int i : {0, 1, 4, 5}) EXPECT_EQ(cycles[i].labels, before[i].labels) << "cycle " << i;

  // With the roof's and the footprint's evidence gone nothing qualifies: the cycles stay as they are.
  std::vector<RegionCycle> blind = {before[2], before[3]};
  EXPECT_EQ(owt::lod_detail::insert_lost_neighbours(blind, normal, 0.1), 0);
  EXPECT_EQ(blind[0].labels, before[2].labels);
  EXPECT_EQ(blind[1].labels, before[3].labels);
  // min_sine 0 turns the repair off.
  std::vector<RegionCycle> off = before;
  EXPECT_EQ(owt::lod_detail::insert_lost_neighbours(off, normal, 0.0), 0);
}

// The bundled sample at the defaults (0.05 m voxel, simplified to half a voxel, estimated bare
// earth), as the README's run does it: the simplified mesh has holes along the building's
// vertical creases (the single-sided remesh gates cells there), so two walls' cycles lose each
// other; the building must still be stitched (not the roof-driven or prism fallback), with its
// 8 true polygons, within 3.5 cm of the true solid. Measured: stitched, 8 polygons, Hausdorff 0.030 m.
TEST(Lod, SimplifiedSampleAtTheDefaultsIsStitched) {
  const std::string dir = std::string(OWT_DATA_DIR) + "/samples/tiny-1";
  if (!std::filesystem::exists(dir + "/truth/truth.json")) GTEST_SKIP() << "no " << dir;
  owt::RemeshParams rp;
  rp.threads = 2;
  const owt::TriangleSoup source = owt::read_input(dir + "/production").soup;
  const owt::SurfaceMesh dense = owt::remesh(source, rp).mesh;
  owt::SimplifyParams sp;
  sp.voxel_size = rp.voxel_size;
  sp.threads = 2;
  const owt::TriangleSoup mesh = owt::soup_from_mesh(owt::simplify(dense, sp).mesh);
  owt::SegmentParams segp;
  segp.threads = 2;
  const owt::Segmentation seg = owt::segment_mesh(mesh, nullptr, segp);
  const auto models = owt::build_models(mesh, seg, {});
  ASSERT_EQ(models.size(), 1u);
  const owt::BuildingModel& m = models[0];
  EXPECT_EQ(m.status, owt::ModelStatus::ok) << m.reason;
  EXPECT_EQ(m.method, owt::ModelMethod::stitched) << m.reason;
  const owt::Truth truth = owt::read_truth(dir + "/truth");
  ASSERT_EQ(truth.buildings.size(), 1u);
  EXPECT_EQ(m.polygons.size(), truth.buildings[0].faces.size());
  expect_valid_solid(m);
  const owt::SymmetricDistance d = owt::symmetric_distance(m.solid, owt::true_building_solid(truth.buildings[0]));
  std::cout << "[lod] simplified sample: " << owt::to_string(m.method) << ", " << m.polygons.size()
            << " polygons, Hausdorff " << d.both.max << " m, rms " << d.both.rms << " m\n";
  EXPECT_LT(d.both.max, 0.035);
}

// Two 1 m cubes side by side (footprint prisms), the terrain at 0.5 m: samples more than 0.3 m
// under it and samples on the face the cubes share are hidden, the rest are not.
TEST(Lod, HiddenModelSamplesAreBuriedOrShared) {
  owt::BuildingModel a = owt::footprint_prism({{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}}, 0, 1);
  owt::BuildingModel b = owt::footprint_prism({{1, 0, 0}, {2, 0, 0}, {2, 1, 0}, {1, 1, 0}}, 0, 1);
  ASSERT_FALSE(a.solid.triangles.empty());
  ASSERT_FALSE(b.solid.triangles.empty());
  a.id = 0;
  b.id = 1;
  owt::BareEarth earth;
  earth.x0 = -5;
  earth.y0 = -5;
  earth.cell = 1;
  earth.nx = earth.ny = 12;
  earth.z.assign(144, 0.5f);
  const std::vector<Vec3> pts{{0.5, 0.5, 1.0},    // roof
                              {0.0, 0.5, 0.1},    // west wall, 0.4 m under the terrain
                              {0.0, 0.5, 0.25},   // west wall, 0.25 m under it: shown
                              {1.0, 0.5, 0.6},    // the face shared with b
                              {0.5, 0.0, 0.6},    // south wall
                              {0.95, 0.0, 0.6}};  // south wall 5 cm from b's corner edge: on b
  const std::vector<owt::BuildingModel> models{a, b};
  const std::vector<char> h = owt::hidden_model_samples(pts, a, models, earth);
  EXPECT_EQ(h, (std::vector<char>{0, 1, 0, 1, 0, 1}));
  // Without a bare earth only the shared samples are hidden; alone, nothing is.
  EXPECT_EQ(owt::hidden_model_samples(pts, a, models, owt::BareEarth{}), (std::vector<char>{0, 0, 0, 1, 0, 1}));
  EXPECT_EQ(owt::hidden_model_samples(pts, a, {a}, owt::BareEarth{}), (std::vector<char>(6, 0)));
}
