// Tests of the roof-driven low-poly models (docs/lod.md, "Roof-driven models"): the outline
// regularisation and the footprint partition on known polygons, and whole buildings on
// generated aerial-style surfaces (a height field sampled on a grid, so walls are steep strips
// one grid step wide, as a photogrammetric mesh of an aerial capture has them), run through the
// real segmentation and build_models with the stitching off: a flat roof with a rooftop tank,
// an L-shaped building, a gable roof, two attached buildings of different heights, a building
// cut by the mesh edge (partial), and a building whose walls are mostly missing.
#include <owt/diagnose.hpp>
#include <owt/eval.hpp>
#include <owt/lod.hpp>
#include <owt/polygon.hpp>
#include <owt/segment.hpp>

#include "lod/footprint.hpp"
#include "lod/roof_partition.hpp"
#include "lod/wall_snap.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <iostream>
#include <random>

namespace {

using owt::Vec3;
using owt::lod_detail::P2;
using owt::lod_detail::Ring2;

/// A height field z = h(x, y) on a grid of `step` over [x0, x1] x [y0, y1]; triangles for which
/// `drop` is true are left out (occluded walls).
owt::TriangleSoup height_field(double x0, double y0, double x1, double y1, double step,
                               const std::function<double(double, double)>& h,
                               const std::function<bool(const Vec3&, const Vec3&, const Vec3&)>& drop = {}) {
  owt::TriangleSoup s;
  const int nx = int(std::lround((x1 - x0) / step)) + 1, ny = int(std::lround((y1 - y0) / step)) + 1;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = x0 + i * step, y = y0 + j * step;
      s.positions.push_back({x, y, h(x, y)});
    }
  const auto id = [&](int i, int j) { return uint32_t(j * nx + i); };
  const auto add = [&](uint32_t a, uint32_t b, uint32_t c) {
    if (drop && drop(s.positions[a], s.positions[b], s.positions[c])) return;
    s.triangles.push_back({a, b, c});
  };
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      add(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      add(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return s;
}

struct Block {
  double x0, y0, x1, y1, z;
};
double blocks(const std::vector<Block>& bs, double x, double y) {
  double z = 0;
  for (const Block& b : bs)
    if (x >= b.x0 && x <= b.x1 && y >= b.y0 && y <= b.y1) z = std::max(z, b.z);
  return z;
}

owt::BareEarth flat_earth(double x0, double y0, double x1, double y1) {
  owt::BareEarth be;
  be.x0 = x0;
  be.y0 = y0;
  be.cell = 1;
  be.nx = int(std::ceil(x1 - x0)) + 1;
  be.ny = int(std::ceil(y1 - y0)) + 1;
  be.z.assign(std::size_t(be.nx) * be.ny, 0.0f);
  return be;
}

struct Result {
  owt::Segmentation seg;
  std::vector<owt::BuildingModel> models;
};

Result reconstruct(const owt::TriangleSoup& soup, double x0, double y0, double x1, double y1, bool stitch = false,
                   owt::SegmentParams sp = {}) {
  Result r;
  const owt::BareEarth be = flat_earth(x0, y0, x1, y1);
  sp.threads = 2;
  r.seg = owt::segment_mesh(soup, &be, sp);
  owt::LodParams lp;
  lp.stitch = stitch;
  r.models = owt::build_models(soup, r.seg, lp);
  for (const auto& m : r.models)
    std::cout << "[roof-driven] building " << m.id << ": " << owt::to_string(m.status) << " / "
              << owt::to_string(m.method) << ", " << m.polygons.size() << " polygons, volume " << m.volume
              << " m3; " << m.reason << "\n";
  return r;
}

/// Distances between a model's visible polygons (no ground polygon) and its building's faces.
owt::SymmetricDistance model_distance(const owt::TriangleSoup& soup, const Result& r, const owt::BuildingModel& m) {
  owt::TriangleSoup own, vis;
  own.positions = soup.positions;
  for (std::size_t f = 0; f < soup.num_faces(); ++f)
    if (r.seg.building[f] == m.id) own.triangles.push_back(soup.triangles[f]);
  for (std::size_t p = 0; p < m.polygons.size(); ++p)
    if (m.polygon_types[p] != owt::SurfaceType::ground) owt::triangulate_polygon(m.polygons[p], vis);
  owt::DistanceParams dp;
  dp.samples_per_m2 = 20;
  const owt::SymmetricDistance d = owt::symmetric_distance(vis, own, dp);
  std::cout << "[roof-driven] building " << m.id << " model->surface rms " << d.a_to_b.rms << " p95 "
            << d.a_to_b.p95 << " max " << d.a_to_b.max << "; surface->model rms " << d.b_to_a.rms << " p95 "
            << d.b_to_a.p95 << "\n";
  return d;
}

void expect_valid(const owt::BuildingModel& m) {
  const owt::ManifoldCheck mc = owt::check_manifold(m.solid);
  EXPECT_EQ(mc.boundary_edges, 0u);
  EXPECT_TRUE(mc.manifold());
  EXPECT_EQ(mc.components, 1u);
  EXPECT_EQ(owt::count_self_intersecting_pairs(m.solid, 1), 0u);
  EXPECT_EQ(owt::validate_model(m), "");  // closed, manifold, planar within 1 cm, volume > 0
  EXPECT_GT(m.volume, 0);
  // Outward: the signed volume of the triangulated solid is positive.
  double v = 0;
  const Vec3 o = m.solid.positions[0];
  for (const auto& t : m.solid.triangles)
    v += owt::dot(m.solid.positions[t[0]] - o, owt::cross(m.solid.positions[t[1]] - o, m.solid.positions[t[2]] - o));
  EXPECT_GT(v, 0);
}

/// The checks of a one-building scene: `m` has `status`, was made roof-driven, is a valid
/// solid, has `volume` within the relative `tolerance`, and is within 0.12 m rms of its
/// building's faces: surface -> model always, model -> surface when `all_walls_captured` (a
/// wall the capture lacks is in the model, not in the surface).
void expect_roof_driven_model(const owt::TriangleSoup& soup, const Result& r, const owt::BuildingModel& m,
                              owt::ModelStatus status, double volume, double tolerance,
                              bool all_walls_captured = true) {
  ASSERT_EQ(m.status, status) << m.reason;
  EXPECT_EQ(m.method, owt::ModelMethod::roof_driven);
  expect_valid(m);
  EXPECT_NEAR(m.volume, volume, tolerance * volume);
  const auto d = model_distance(soup, r, m);
  if (all_walls_captured) EXPECT_LT(d.a_to_b.rms, 0.12);
  EXPECT_LT(d.b_to_a.rms, 0.12);
}

/// The largest model (by volume).
const owt::BuildingModel& largest(const Result& r) {
  return *std::max_element(r.models.begin(), r.models.end(),
                           [](const auto& a, const auto& b) { return a.volume < b.volume; });
}

// Grid step 0.2 m; walls are placed half-way between grid lines (x = 0.1 + k*0.2), so the true
// wall is the middle of the steep strip.
constexpr double kStep = 0.2;

}  // namespace

TEST(RoofDriven, RegularizeSnapsNoisyRectangleAndDropsJog) {
  // A 12 x 8 rectangle rotated by 20 degrees, its edges jittered by 5 cm, with a 0.4 m jog.
  const double th = 20 * M_PI / 180;
  const auto rot = [&](double x, double y) { return P2{x * std::cos(th) - y * std::sin(th), x * std::sin(th) + y * std::cos(th)}; };
  Ring2 raw{rot(0, 0), rot(6, 0.05), rot(6.02, 0.4), rot(12, 0.43), rot(11.97, 8), rot(0.03, 7.96)};
  const double theta = owt::lod_detail::dominant_direction({th, th + M_PI / 2}, {12, 8});
  EXPECT_NEAR(theta, th, 1e-9);
  const Ring2 reg = owt::lod_detail::regularize_outline(raw, theta, {});
  ASSERT_EQ(reg.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    const P2 e = reg[(i + 1) % 4] - reg[i];
    const double dev = std::remainder(std::atan2(e.y, e.x) - th, M_PI / 2);
    EXPECT_NEAR(dev, 0, 1e-9);  // snapped
  }
  EXPECT_NEAR(owt::lod_detail::ring_area(reg), 96, 96 * 0.04);
  EXPECT_TRUE(owt::lod_detail::ring_is_simple(reg));
}

TEST(RoofDriven, RegularizeCutsCornersThatLandFarFromTheOutline) {
  // A traced outline (0.25 m raster, shifted to the origin) of a shed in the real Maptaphut 3MX
  // capture, with the parameters and dominant direction the roof-driven path used on it: two of
  // its regularised lines meet 1.7 m from the outline, which put a model corner outside the
  // building's box.
  const Ring2 raw{{19.750, 0.000}, {24.250, 0.250}, {22.250, 1.000}, {22.250, 2.750}, {23.750, 6.750},
                  {16.500, 6.750}, {16.500, 7.250}, {16.000, 7.250}, {15.500, 6.500}, {11.000, 6.500},
                  {9.500, 6.750},  {9.500, 7.250},  {9.000, 7.250},  {8.500, 6.500},  {0.000, 6.750},
                  {0.250, 6.000},  {1.500, 5.500},  {2.750, 5.500}};
  const double theta = 1.2670857545953036;
  owt::lod_detail::RegularizeParams prm;
  prm.inset = 0.125;
  auto farthest = [&](const Ring2& r) {
    double m = 0;
    for (const P2& p : r) m = std::max(m, owt::lod_detail::distance_to_ring(raw, p));
    return m;
  };
  owt::lod_detail::RegularizeParams uncut = prm;
  uncut.max_corner_distance = 1e9;
  const Ring2 before = owt::lod_detail::regularize_outline(raw, theta, uncut);
  ASSERT_GT(farthest(before), 1.5);  // the case the cut is for
  const Ring2 reg = owt::lod_detail::regularize_outline(raw, theta, prm);
  EXPECT_LT(reg.size(), raw.size());  // still regularised, not the raw outline back
  EXPECT_LE(farthest(reg), prm.max_corner_distance);
  EXPECT_TRUE(owt::lod_detail::ring_is_simple(reg));
  EXPECT_NEAR(owt::lod_detail::ring_area(reg), owt::lod_detail::ring_area(raw), 0.25 * owt::lod_detail::ring_area(raw));
}

namespace {
/// Samples of a vertical wall along x = const (or y = const when `along_x`) from `a` to `b` at
/// 0.25 m steps, z from z0 to z1 at 0.5 m steps, each 0.125 m², facing `n`.
void add_wall(std::vector<owt::lod_detail::WallSample>& w, P2 a, P2 b, double z0, double z1, P2 n) {
  const double len = owt::lod_detail::norm2(b - a);
  for (double t = 0.125; t < len; t += 0.25)
    for (double z = z0; z <= z1 + 1e-9; z += 0.5) {
      owt::lod_detail::WallSample s;
      s.c = a + (t / len) * (b - a);
      s.z = z;
      s.area = 0.125;
      s.n = n;
      s.floor = 0;
      w.push_back(s);
    }
}
double edge_offset(const Ring2& r, std::size_t i, P2 probe_dir) {
  // The edge i's line position along probe_dir (both corners agree for axis-aligned edges).
  return 0.5 * (owt::lod_detail::dot2(r[i], probe_dir) + owt::lod_detail::dot2(r[(i + 1) % r.size()], probe_dir));
}
}  // namespace

// A 10 x 10 m building whose traced outline follows eaves 0.8 m outside its walls. The capture
// saw the west, south and east walls (from 0.5 to 5 m, under a 6 m eave), not the north one;
// on the north side there are a stair head's wall above the eave, a neighbour's wall 0.3 m out
// facing into the building, a small patch 0.4 m in, and a wall 2.5 m in: none of them moves
// the north edge. The three seen edges move onto their walls.
TEST(RoofDriven, WallSnapMovesEdgesOntoTheWallsUnderTheEaves) {
  using owt::lod_detail::WallSample;
  const Ring2 fp{{-0.8, -0.8}, {10.8, -0.8}, {10.8, 10.8}, {-0.8, 10.8}};  // edges: south, east, north, west
  std::vector<WallSample> w;
  add_wall(w, {0, 0}, {0, 10}, 0.5, 5, {-1, 0});
  add_wall(w, {0, 0}, {10, 0}, 0.5, 5, {0, -1});
  add_wall(w, {10, 0}, {10, 10}, 0.5, 5, {1, 0});
  add_wall(w, {3, 9.6}, {6, 9.6}, 6.5, 8, {0, 1});      // stair head, above the eave
  add_wall(w, {0, 11.1}, {10, 11.1}, 0.5, 5, {0, -1});  // neighbour facing in
  add_wall(w, {4, 10.4}, {5, 10.4}, 1, 2, {0, 1});      // 0.5 m²: too little
  add_wall(w, {0, 8.3}, {10, 8.3}, 0.5, 5, {0, 1});     // 2.5 m in: too far
  const std::vector<double> eave(4, 6.0);
  owt::lod_detail::WallSnapParams prm;
  int moved = -1;
  const Ring2 r = owt::lod_detail::snap_outline_to_walls(fp, w, eave, prm, &moved);
  ASSERT_EQ(r.size(), 4u);
  EXPECT_EQ(moved, 3);
  EXPECT_NEAR(edge_offset(r, 0, {0, 1}), 0.0, 1e-9);   // south at y = 0
  EXPECT_NEAR(edge_offset(r, 1, {1, 0}), 10.0, 1e-9);  // east at x = 10
  EXPECT_NEAR(edge_offset(r, 2, {0, 1}), 10.8, 1e-9);  // north unmoved
  EXPECT_NEAR(edge_offset(r, 3, {1, 0}), 0.0, 1e-9);   // west at x = 0
  EXPECT_NEAR(owt::lod_detail::ring_area(r), 10.0 * 10.8, 1e-6);
  // Without an eave height for an edge, or with walls under the floor margin only, nothing moves.
  std::vector<double> no_eave(4, NAN);
  EXPECT_EQ(owt::lod_detail::snap_outline_to_walls(fp, w, no_eave, prm, &moved).size(), 4u);
  EXPECT_EQ(moved, 0);
  std::vector<WallSample> low;
  add_wall(low, {0, 0}, {0, 10}, 0.0, 0.2, {-1, 0});
  owt::lod_detail::snap_outline_to_walls(fp, low, eave, prm, &moved);
  EXPECT_EQ(moved, 0);
  // A wall farther out than max_outward is not taken either.
  std::vector<WallSample> out;
  add_wall(out, {0, -1.5}, {10, -1.5}, 0.5, 5, {0, -1});
  owt::lod_detail::snap_outline_to_walls(fp, out, eave, prm, &moved);
  EXPECT_EQ(moved, 0);
}

// An edge whose move would make the ring cross itself keeps its line; the others still move.
TEST(RoofDriven, WallSnapKeepsTheRingSimple) {
  using owt::lod_detail::WallSample;
  // A U shape with a 1 m notch between its arms. Walls seen 0.4 and 0.6 m out of the arms'
  // inner edges would make the arms overlap: the first (longest-first order) moves, the second
  // is refused. The west outer wall, seen 0.4 m in, moves.
  const Ring2 fp{{0, 0}, {9, 0}, {9, 8}, {5, 8}, {5, 2}, {4, 2}, {4, 8}, {0, 8}};
  std::vector<WallSample> w;
  add_wall(w, {4.4, 2.5}, {4.4, 7.5}, 0.5, 5, {-1, 0});  // east arm's inner wall, facing west
  add_wall(w, {4.6, 2.5}, {4.6, 7.5}, 0.5, 5, {1, 0});   // west arm's inner wall, facing east
  add_wall(w, {0.4, 0}, {0.4, 8}, 0.5, 5, {-1, 0});      // west outer wall
  const std::vector<double> eave(fp.size(), 6.0);
  owt::lod_detail::WallSnapParams prm;
  prm.max_outward = 1.0;
  int moved = 0;
  const Ring2 r = owt::lod_detail::snap_outline_to_walls(fp, w, eave, prm, &moved);
  ASSERT_EQ(r.size(), fp.size());
  EXPECT_TRUE(owt::lod_detail::ring_is_simple(r));
  EXPECT_EQ(moved, 2);
  EXPECT_NEAR(edge_offset(r, 7, {1, 0}), 0.4, 1e-9);  // west outer edge moved in
  const bool east_arm = std::abs(edge_offset(r, 3, {1, 0}) - 4.4) < 1e-9, west_arm = std::abs(edge_offset(r, 5, {1, 0}) - 4.6) < 1e-9;
  EXPECT_NE(east_arm, west_arm);
}

// A long edge whose neighbour is a short connecting edge 14 degrees off its line (a cut corner):
// moving the long edge 0.8 m in would slide their corner 3.3 m along the connector, so the
// corner moves straight across the long edge and the connector turns about its far end.
TEST(RoofDriven, WallSnapTurnsAShortConnectorInsteadOfSlidingAlongIt) {
  using owt::lod_detail::WallSample;
  const double c14 = std::cos(14 * M_PI / 180), s14 = std::sin(14 * M_PI / 180);
  const P2 far{20 + 3.7 * c14, 3.7 * s14};
  const Ring2 fp{{0, 0}, {20, 0}, far, {far.x, 10}, {0, 10}};
  std::vector<WallSample> w;
  add_wall(w, {1, 0.8}, {19, 0.8}, 0.5, 5, {0, -1});
  const std::vector<double> eave(fp.size(), 6.0);
  int moved = 0;
  const Ring2 r = owt::lod_detail::snap_outline_to_walls(fp, w, eave, owt::lod_detail::WallSnapParams{}, &moved);
  ASSERT_EQ(r.size(), fp.size());
  EXPECT_EQ(moved, 1);
  EXPECT_NEAR(r[0].x, 0, 1e-9);
  EXPECT_NEAR(r[0].y, 0.8, 1e-9);
  EXPECT_NEAR(r[1].x, 20, 1e-9);
  EXPECT_NEAR(r[1].y, 0.8, 1e-9);
  EXPECT_NEAR(r[2].x, far.x, 1e-9);  // the connector's far end stays
  EXPECT_NEAR(r[2].y, far.y, 1e-9);
  EXPECT_TRUE(owt::lod_detail::ring_is_simple(r));
}

TEST(RoofDriven, TraceOutlineOfAnLShape) {
  owt::lod_detail::Grid g;
  g.cell = 0.25;
  g.nx = 60;
  g.ny = 60;
  std::vector<uint8_t> occ(g.size(), 0);
  for (int j = 4; j < 44; ++j)
    for (int i = 4; i < 44; ++i)
      if (i < 24 || j < 20) occ[std::size_t(j) * g.nx + i] = 1;
  const Ring2 r = owt::lod_detail::trace_outline(g, occ, 1, 0.1);
  ASSERT_EQ(r.size(), 6u);
  EXPECT_NEAR(owt::lod_detail::ring_area(r), 0.0625 * (40 * 16 + 20 * 24), 1e-9);
}

TEST(RoofDriven, PartitionSplitsSquareByLine) {
  const Ring2 sq{{0, 0}, {10, 0}, {10, 10}, {0, 10}};
  // the diagonal x - y = 0 and a line outside the square
  const double s = std::sqrt(0.5);
  const auto part = owt::lod_detail::partition_footprint(sq, {{s, -s, 0}, {1, 0, -20}});
  ASSERT_EQ(part.cells.size(), 2u);
  double area = 0;
  for (const auto& c : part.cells) {
    Ring2 r;
    for (int v : c) r.push_back(part.vertices[v]);
    EXPECT_NEAR(owt::lod_detail::ring_area(r), 50, 1e-9);
    area += owt::lod_detail::ring_area(r);
  }
  EXPECT_NEAR(area, 100, 1e-9);
  // the two cells share the diagonal; the four outer edges each have one outside side
  int inner = 0, outer = 0;
  for (const auto& e : part.edges) (e.left >= 0 && e.right >= 0 ? inner : outer)++;
  EXPECT_EQ(inner, 1);
  EXPECT_EQ(outer, 4);
  // attached neighbour: the square minus an overlapping one
  const Ring2 cut = owt::lod_detail::subtract_rings(sq, {{{8, -1}, {20, -1}, {20, 11}, {8, 11}}});
  EXPECT_NEAR(owt::lod_detail::ring_area(cut), 80, 1e-9);
}

// Flat roof 12 x 10 m at 6 m with a 2.4 x 2.4 m tank 2 m high on it: the tank (5.8 m² >
// roof_part_min_area) stays a block of its own.
TEST(RoofDriven, FlatRoofWithRooftopTank) {
  const std::vector<Block> bs{{0.1, 0.1, 12.1, 10.1, 6}, {4.1, 3.1, 6.5, 5.5, 8}};
  const auto soup = height_field(-8, -8, 20, 18, kStep, [&](double x, double y) { return blocks(bs, x, y); });
  const Result r = reconstruct(soup, -8, -8, 20, 18);
  ASSERT_EQ(r.models.size(), 1u);
  const auto& m = r.models[0];
  ASSERT_NO_FATAL_FAILURE(expect_roof_driven_model(soup, r, m, owt::ModelStatus::ok, 12 * 10 * 6 + 2.4 * 2.4 * 2, 0.04));
  // tank top as its own roof polygon at 8 m
  int tank_tops = 0;
  for (std::size_t p = 0; p < m.polygons.size(); ++p) {
    if (m.polygon_types[p] != owt::SurfaceType::roof) continue;
    double z = 0;
    for (const Vec3& q : m.polygons[p]) z += q.z / double(m.polygons[p].size());
    if (std::abs(z - 8) < 0.1) ++tank_tops;
  }
  EXPECT_EQ(tank_tops, 1);
  // 4 outer walls + ground + tank top + 4 tank walls + the roof around the tank (2-4 pieces)
  EXPECT_GE(m.polygons.size(), 12u);
  EXPECT_LE(m.polygons.size(), 16u);
}

TEST(RoofDriven, LShapedFlatRoof) {
  const std::vector<Block> bs{{0.1, 0.1, 14.1, 6.1, 7}, {0.1, 0.1, 6.1, 12.1, 7}};
  const auto soup = height_field(-8, -8, 22, 20, kStep, [&](double x, double y) { return blocks(bs, x, y); });
  const Result r = reconstruct(soup, -8, -8, 22, 20);
  ASSERT_EQ(r.models.size(), 1u);
  const auto& m = r.models[0];
  ASSERT_NO_FATAL_FAILURE(expect_roof_driven_model(soup, r, m, owt::ModelStatus::ok, (14 * 6 + 6 * 6) * 7.0, 0.04));
  EXPECT_EQ(m.polygons.size(), 8u);  // roof, 6 walls, ground
}

TEST(RoofDriven, GableRoof) {
  // 12 x 8.4 m, eaves 4 m, ridge 7 m along x at y = 4.3.
  const double y0 = 0.1, y1 = 8.5, ym = 4.3;
  const auto h = [&](double x, double y) {
    if (x < 0.1 || x > 12.1 || y < y0 || y > y1) return 0.0;
    return 4 + 3 * (1 - std::abs(y - ym) / (ym - y0));
  };
  const auto soup = height_field(-8, -8, 20, 16, kStep, h);
  const Result r = reconstruct(soup, -8, -8, 20, 16);
  ASSERT_EQ(r.models.size(), 1u);
  const auto& m = r.models[0];
  ASSERT_NO_FATAL_FAILURE(
      expect_roof_driven_model(soup, r, m, owt::ModelStatus::ok, 12 * 8.4 * 4 + 0.5 * 8.4 * 3 * 12, 0.04));
  EXPECT_EQ(m.polygons.size(), 7u);  // 2 roofs, 2 long walls, 2 gable pentagons, ground
}

namespace {
void expect_attached(const owt::TriangleSoup& soup, const Result& r) {
  ASSERT_GE(r.models.size(), 1u);
  double volume = 0;
  for (const auto& m : r.models) {
    ASSERT_EQ(m.status, owt::ModelStatus::ok) << m.reason;
    expect_valid(m);
    volume += m.volume;
    const auto d = model_distance(soup, r, m);
    EXPECT_LT(d.b_to_a.rms, 0.12);
    // the shared wall of two models is hidden: no surface there
    if (r.models.size() == 1) EXPECT_LT(d.a_to_b.rms, 0.12);
  }
  const double v = 10 * 8 * 6 + 8 * 8 * 9;
  EXPECT_NEAR(volume, v, 0.04 * v);
  // No two footprints (ground polygons) overlap: test points on a 5 cm grid.
  std::vector<Ring2> fps;
  for (const auto& m : r.models)
    for (std::size_t p = 0; p < m.polygons.size(); ++p)
      if (m.polygon_types[p] == owt::SurfaceType::ground) {
        Ring2 q;
        for (const Vec3& c : m.polygons[p]) q.push_back({c.x, c.y});
        fps.push_back(q);
      }
  ASSERT_EQ(fps.size(), r.models.size());
  double overlap = 0;
  for (double x = -1; x < 20; x += 0.05)
    for (double y = -1; y < 10; y += 0.05) {
      int in = 0;
      for (const auto& f : fps) in += owt::lod_detail::point_in_ring(f, {x, y});
      if (in > 1) overlap += 0.0025;
    }
  EXPECT_LT(overlap, 0.01) << "m² of overlapping footprints";
  // Either two models or one with a step wall: the two heights are both there.
  bool low = false, high = false;
  for (const auto& m : r.models)
    for (std::size_t p = 0; p < m.polygons.size(); ++p)
      if (m.polygon_types[p] == owt::SurfaceType::roof) {
        low |= std::abs(m.polygons[p][0].z - 6) < 0.1;
        high |= std::abs(m.polygons[p][0].z - 9) < 0.1;
      }
  EXPECT_TRUE(low && high);
}
}  // namespace

// Two buildings sharing the wall x = 10.1: 6 m and 9 m high. The segmentation splits them at
// the step (two roof units, SegmentParams::split_min_roof_area): two models whose footprints do
// not overlap, the step wall with the tall one. With the split off they are one instance, one
// model with a step wall.
TEST(RoofDriven, AttachedBuildingsDoNotOverlap) {
  const std::vector<Block> bs{{0.1, 0.1, 10.1, 8.1, 6}, {10.1, 0.1, 18.1, 8.1, 9}};
  const auto soup = height_field(-8, -8, 26, 16, kStep, [&](double x, double y) { return blocks(bs, x, y); });
  const Result r = reconstruct(soup, -8, -8, 26, 16);
  ASSERT_EQ(r.seg.buildings, 2u);
  expect_attached(soup, r);
  // The step wall (x = 10.1, z 6-9) is the tall building's.
  int32_t low = -1, high = -1;
  std::size_t step_faces = 0;
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    const Vec3 a = soup.corner(f, 0), b = soup.corner(f, 1), c = soup.corner(f, 2);
    const Vec3 m = (a + b + c) / 3.0;
    if (std::abs(m.x - 5) < 0.5 && std::abs(m.y - 4) < 0.5 && std::abs(m.z - 6) < 0.01) low = r.seg.building[f];
    if (std::abs(m.x - 15) < 0.5 && std::abs(m.y - 4) < 0.5 && std::abs(m.z - 9) < 0.01) high = r.seg.building[f];
  }
  ASSERT_GE(low, 0);
  ASSERT_GE(high, 0);
  ASSERT_NE(low, high);
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    const Vec3 a = soup.corner(f, 0), b = soup.corner(f, 1), c = soup.corner(f, 2);
    const Vec3 m = (a + b + c) / 3.0;
    if (std::abs(m.x - 10.1) > 0.1 || m.y < 1 || m.y > 7 || m.z < 6.5 || m.z > 8.5) continue;
    ++step_faces;
    EXPECT_EQ(r.seg.building[f], high) << "step wall face " << f;
  }
  EXPECT_GT(step_faces, 10u);
  owt::SegmentParams whole;
  whole.split_min_roof_area = 0;
  const Result one = reconstruct(soup, -8, -8, 26, 16, false, whole);
  ASSERT_EQ(one.seg.buildings, 1u);
  expect_attached(soup, one);
}

// The mesh ends at x = 8 through a 12 m long building: partial, modelled for what is there.
TEST(RoofDriven, BuildingCutByMeshEdgeIsPartial) {
  const std::vector<Block> bs{{0.1, 0.1, 12.1, 8.1, 6}};
  const auto soup = height_field(-8, -8, 8, 16, kStep, [&](double x, double y) { return blocks(bs, x, y); });
  const Result r = reconstruct(soup, -8, -8, 8, 16);
  ASSERT_EQ(r.models.size(), 1u);
  const auto& m = r.models[0];
  // The cut face closing the model at the mesh edge is no captured wall.
  ASSERT_NO_FATAL_FAILURE(expect_roof_driven_model(soup, r, m, owt::ModelStatus::partial, 7.9 * 8 * 6, 0.05, false));
  EXPECT_LE(m.polygons.size(), 6u);
  // With the stitching first the status is partial as well.
  const Result s = reconstruct(soup, -8, -8, 8, 16, true);
  ASSERT_EQ(s.models.size(), 1u);
  EXPECT_EQ(s.models[0].status, owt::ModelStatus::partial) << s.models[0].reason;
}

// Aerial occlusion: the roof and only the south wall were captured.
TEST(RoofDriven, WallsMostlyMissing) {
  const std::vector<Block> bs{{0.1, 0.1, 12.1, 9.1, 6}};
  const auto drop = [](const Vec3& a, const Vec3& b, const Vec3& c) {
    const double dz = std::max({a.z, b.z, c.z}) - std::min({a.z, b.z, c.z});
    const double yc = (a.y + b.y + c.y) / 3;
    return dz > 1 && yc > 0.5;  // every wall strip except the one at y = 0.1
  };
  const auto soup = height_field(-8, -8, 20, 17, kStep, [&](double x, double y) { return blocks(bs, x, y); }, drop);
  const Result r = reconstruct(soup, -8, -8, 20, 17);
  ASSERT_GE(r.models.size(), 1u);
  const auto& m = largest(r);
  ASSERT_NO_FATAL_FAILURE(expect_roof_driven_model(soup, r, m, owt::ModelStatus::ok, 12 * 9 * 6, 0.05, false));
  EXPECT_EQ(m.polygons.size(), 6u);
}

TEST(RoofDriven, PlanesSteeperThanAnyRoofAreNotRoofPlanes) {
  // A flat-roofed block (12 x 9 x 6 m) with a battered wall against its east side: a 68-degree
  // slope (|n.z| 0.37, a "roof" for the segmentation) from the roof edge down to 2 m, 1.6 m
  // further east, then a vertical drop. As a roof plane such a slope runs far outside the
  // building's height range across the footprint (Chongqing's retaining walls made prisms that
  // way); it is no roof plane, and the block keeps a flat roof.
  const std::vector<Block> bs{{0.1, 0.1, 12.1, 9.1, 6}};
  const auto h = [&](double x, double y) {
    double z = blocks(bs, x, y);
    if (y >= 0.1 && y <= 9.1 && x > 12.1 && x <= 13.7) z = std::max(z, 6 - 2.5 * (x - 12.1));
    return z;
  };
  const auto soup = height_field(-8, -8, 22, 17, kStep, h);
  const owt::BareEarth be = flat_earth(-8, -8, 22, 17);
  owt::SegmentParams sp;
  sp.threads = 2;
  const owt::Segmentation seg = owt::segment_mesh(soup, &be, sp);
  bool steep_roof_segment = false;
  for (const owt::Plane& pl : seg.planes)
    if (pl.type == owt::PlaneType::roof && std::abs(pl.n.z) < std::cos(60 * M_PI / 180)) steep_roof_segment = true;
  ASSERT_TRUE(steep_roof_segment) << "the scene must give the segmentation a steep roof segment";
  const auto steepest_roof_deg = [](const owt::BuildingModel& m) {
    double worst = 0;
    for (std::size_t p = 0; p < m.polygons.size(); ++p) {
      if (m.polygon_types[p] != owt::SurfaceType::roof) continue;
      owt::Vec3 n{0, 0, 0};
      const auto& q = m.polygons[p];
      for (std::size_t i = 0; i < q.size(); ++i) n += owt::cross(q[i], q[(i + 1) % q.size()]);
      worst = std::max(worst, std::acos(std::min(1.0, std::abs(owt::normalized(n).z))) * 180 / M_PI);
    }
    return worst;
  };
  owt::LodParams lp;
  lp.stitch = false;
  const auto models = owt::build_models(soup, seg, lp);
  ASSERT_FALSE(models.empty());
  const auto& m = *std::max_element(models.begin(), models.end(), [](const auto& a, const auto& b) { return a.volume < b.volume; });
  ASSERT_EQ(m.status, owt::ModelStatus::ok) << m.reason;
  EXPECT_EQ(m.method, owt::ModelMethod::roof_driven);
  expect_valid(m);
  EXPECT_LE(steepest_roof_deg(m), lp.roof_max_slope_deg);
  // The block is all there (the slope's footprint may add to it, never take from it).
  EXPECT_GE(m.volume, 0.95 * 12 * 9 * 6);
  // With the limit lifted, the slope is a roof plane of the model again.
  lp.roof_max_slope_deg = 85;
  bool steep_used = false;
  for (const auto& mm : owt::build_models(soup, seg, lp)) {
    if (mm.method == owt::ModelMethod::roof_driven && steepest_roof_deg(mm) > 60) steep_used = true;
  }
  EXPECT_TRUE(steep_used);
}
