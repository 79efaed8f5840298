// Tests of the segment stage: generated clean scenes with known labels and planes, bare earth
// (mesh, GeoTIFF, estimate), graph cuts, a remeshed crop of synthetic-inset-42, the real
// Helsinki crop against its human labels, and a remeshed scene with trees and a car (clutter).
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/polygon.hpp>
#include <owt/remesh.hpp>
#include <owt/run.hpp>
#include <owt/segment.hpp>

#include "segment/circle_fit.hpp"
#include "segment/segment_internal.hpp"

#include <gtest/gtest.h>

#include "test_support.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <random>
#include <set>

namespace {

using owt::TriangleSoup;
using owt::Vec3;
namespace fs = std::filesystem;

double terrain_z(double x, double y) { return 100 + 0.02 * x + 0.4 * std::sin(x / 9.0) * std::cos(y / 11.0); }

/// An axis-aligned building on the 1 m grid: footprint [x0,x1]x[y0,y1] (integers), eave height
/// above the highest terrain corner, optional gable ridge along y at the footprint's middle x;
/// `gables` > 1 puts that many gables side by side across x (an M-shaped roof: attached
/// buildings meeting at valleys).
struct Bldg {
  int x0, y0, x1, y1;
  double eave, ridge;  ///< ridge = 0: flat roof
  int gables = 1;
};

/// A generated scene: one connected, consistently oriented mesh of terrain + buildings, and a
/// disconnected noisy "tree crown". Per face: true class, true plane id (-1 ground/tree), building.
struct Scene {
  TriangleSoup soup;
  std::vector<int> cls, plane, bldg;
  int planes = 0;
};

Scene make_scene(const std::vector<Bldg>& buildings, int W = 64, int H = 44, bool tree = true, double noise = 0) {
  Scene sc;
  auto& s = sc.soup;
  std::mt19937 rng(7);
  std::normal_distribution<double> nd(0, noise > 0 ? noise : 1);
  auto jitter = [&]() { return noise > 0 ? nd(rng) : 0.0; };
  auto inside = [&](const Bldg& b, double x, double y) { return x > b.x0 && x < b.x1 && y > b.y0 && y < b.y1; };
  auto gid = [&](int i, int j) { return uint32_t(j * (W + 1) + i); };
  for (int j = 0; j <= H; ++j)
    for (int i = 0; i <= W; ++i) s.positions.push_back({double(i), double(j), terrain_z(i, j) + jitter()});
  auto add_tri = [&](uint32_t a, uint32_t b, uint32_t c, Vec3 want, int cls, int pl, int bl) {
    Vec3 n = owt::triangle_area_vector(s.positions[a], s.positions[b], s.positions[c]);
    if (owt::dot(n, want) < 0) std::swap(b, c);
    s.triangles.push_back({a, b, c});
    sc.cls.push_back(cls); sc.plane.push_back(pl); sc.bldg.push_back(bl);
  };
  for (int j = 0; j < H; ++j)
    for (int i = 0; i < W; ++i) {
      bool in = false;
      for (const auto& b : buildings) in = in || inside(b, i + 0.5, j + 0.5);
      if (in) continue;
      add_tri(gid(i, j), gid(i + 1, j), gid(i + 1, j + 1), {0, 0, 1}, 0, -1, -1);
      add_tri(gid(i, j), gid(i + 1, j + 1), gid(i, j + 1), {0, 0, 1}, 0, -1, -1);
    }
  for (std::size_t bi = 0; bi < buildings.size(); ++bi) {
    const Bldg& b = buildings[bi];
    double base = -1e9;
    for (int i = b.x0; i <= b.x1; ++i)
      for (int j = b.y0; j <= b.y1; ++j) base = std::max(base, terrain_z(i, j));
    const double eave = base + b.eave, span = double(b.x1 - b.x0) / b.gables;
    const auto gable_of = [&](double x) { return std::min(b.gables - 1, int((x - b.x0) / span)); };
    auto roof_z = [&](double x) {
      const double mid = b.x0 + span * (gable_of(x) + 0.5);
      return b.ridge > 0 ? eave + (b.ridge - b.eave) * (1 - std::fabs(x - mid) / (0.5 * span)) : eave;
    };
    int pl0 = sc.planes;
    // roof planes: flat = pl0+4; gable k: west half pl0+4+2k, east half pl0+5+2k
    sc.planes += b.ridge > 0 ? 4 + 2 * b.gables : 5;
    std::map<std::pair<int, int>, uint32_t> roof_v;
    for (int i = b.x0; i <= b.x1; ++i)
      for (int j = b.y0; j <= b.y1; ++j) {
        roof_v[{i, j}] = uint32_t(s.positions.size());
        s.positions.push_back({double(i), double(j), roof_z(i) + jitter()});
      }
    for (int i = b.x0; i < b.x1; ++i)
      for (int j = b.y0; j < b.y1; ++j) {
        const int k = gable_of(i + 0.5);
        int pl = b.ridge > 0 ? (i + 0.5 < b.x0 + span * (k + 0.5) ? pl0 + 4 + 2 * k : pl0 + 5 + 2 * k) : pl0 + 4;
        Vec3 up{0, 0, 1};
        add_tri(roof_v[{i, j}], roof_v[{i + 1, j}], roof_v[{i + 1, j + 1}], up, 1, pl, int(bi));
        add_tri(roof_v[{i, j}], roof_v[{i + 1, j + 1}], roof_v[{i, j + 1}], up, 1, pl, int(bi));
      }
    // wall chains: per boundary grid point, terrain vertex -> intermediate rows -> roof vertex
    std::map<std::pair<int, int>, std::vector<uint32_t>> chain;
    auto get_chain = [&](int i, int j) -> const std::vector<uint32_t>& {
      auto it = chain.find({i, j});
      if (it != chain.end()) return it->second;
      std::vector<uint32_t> c{gid(i, j)};
      double zb = s.positions[gid(i, j)].z, zt = s.positions[roof_v[{i, j}]].z;
      int rows = std::max(2, int(std::ceil(zt - zb)));
      for (int r = 1; r < rows; ++r) {
        c.push_back(uint32_t(s.positions.size()));
        s.positions.push_back({double(i), double(j), zb + (zt - zb) * r / rows});
      }
      c.push_back(roof_v[{i, j}]);
      return chain[{i, j}] = c;
    };
    struct Side { int wall; Vec3 out; std::vector<std::pair<int, int>> pts; };
    std::vector<Side> sides(4);
    for (int i = b.x0; i <= b.x1; ++i) { sides[0].pts.push_back({i, b.y0}); sides[2].pts.push_back({i, b.y1}); }
    for (int j = b.y0; j <= b.y1; ++j) { sides[1].pts.push_back({b.x1, j}); sides[3].pts.push_back({b.x0, j}); }
    sides[0].out = {0, -1, 0}; sides[1].out = {1, 0, 0}; sides[2].out = {0, 1, 0}; sides[3].out = {-1, 0, 0};
    for (int w = 0; w < 4; ++w) {
      const auto& pts = sides[w].pts;
      for (std::size_t k = 0; k + 1 < pts.size(); ++k) {
        auto A = get_chain(pts[k].first, pts[k].second);
        auto B = get_chain(pts[k + 1].first, pts[k + 1].second);
        // zip the two chains (different lengths) into triangles
        std::size_t a = 0, c = 0;
        while (a + 1 < A.size() || c + 1 < B.size()) {
          double fa = a + 1 < A.size() ? double(a + 1) / (A.size() - 1) : 2;
          double fb = c + 1 < B.size() ? double(c + 1) / (B.size() - 1) : 2;
          if (fa <= fb) { add_tri(A[a], B[c], A[a + 1], sides[w].out, 1, pl0 + w, int(bi)); ++a; }
          else { add_tri(A[a], B[c], B[c + 1], sides[w].out, 1, pl0 + w, int(bi)); ++c; }
        }
      }
    }
  }
  if (tree) {  // noisy sphere (crown), radius 2.5 +- 0.3, 5 m above the terrain at (58, 36)
    std::mt19937 trng(3);
    std::uniform_real_distribution<double> u(-0.3, 0.3);
    Vec3 c{58, 36, terrain_z(58, 36) + 5};
    int nu = 40, nv = 24;
    uint32_t o = uint32_t(s.positions.size());
    for (int v = 0; v <= nv; ++v)
      for (int k = 0; k < nu; ++k) {
        double th = M_PI * v / nv, ph = 2 * M_PI * k / nu, r = 2.5 + ((v == 0 || v == nv) ? 0 : u(trng));
        s.positions.push_back(c + Vec3{r * std::sin(th) * std::cos(ph), r * std::sin(th) * std::sin(ph), r * std::cos(th)});
      }
    for (int v = 0; v < nv; ++v)
      for (int k = 0; k < nu; ++k) {
        uint32_t a = o + v * nu + k, b = o + v * nu + (k + 1) % nu, cc = o + (v + 1) * nu + k, d = o + (v + 1) * nu + (k + 1) % nu;
        Vec3 mid = (s.positions[a] + s.positions[d]) * 0.5 - c;
        if (v > 0) add_tri(a, b, d, mid, 2, -1, -1);
        if (v + 1 < nv) add_tri(a, d, cc, mid, 2, -1, -1);
      }
  }
  return sc;
}

TriangleSoup terrain_only(int W, int H, double step) {
  TriangleSoup t;
  int nx = int(W / step), ny = int(H / step);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) t.positions.push_back({i * step, j * step, terrain_z(i * step, j * step)});
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      uint32_t a = j * (nx + 1) + i;
      t.triangles.push_back({a, a + 1, a + uint32_t(nx) + 2});
      t.triangles.push_back({a, a + uint32_t(nx) + 2, a + uint32_t(nx) + 1});
    }
  return t;
}

const std::vector<Bldg> kBuildings = {{10, 10, 30, 25, 8, 0}, {40, 12, 52, 30, 6, 10}};

/// Checks labels, instances and planes of a segmentation against the scene truth.
void check_scene(const Scene& sc, const owt::Segmentation& S, double min_acc, double min_purity) {
  const auto& s = sc.soup;
  ASSERT_EQ(S.label.size(), s.num_faces());
  double agree = 0, total = 0;
  for (std::size_t f = 0; f < s.num_faces(); ++f) {
    double a = owt::triangle_area(s.corner(f, 0), s.corner(f, 1), s.corner(f, 2));
    total += a;
    if (S.label[f] == sc.cls[f]) agree += a;
  }
  EXPECT_GE(agree / total, min_acc);
  // every true building is exactly one instance, distinct buildings distinct instances
  std::map<int, std::map<int, double>> inst;
  for (std::size_t f = 0; f < s.num_faces(); ++f)
    if (sc.bldg[f] >= 0) inst[sc.bldg[f]][S.building[f]] += 1;
  std::set<int> used;
  for (auto& [b, m] : inst) {
    int best = -1; double bc = 0, tot = 0;
    for (auto& [id, c] : m) { tot += c; if (c > bc) { bc = c; best = id; } }
    EXPECT_GE(best, 0) << "building " << b;
    EXPECT_GE(bc / tot, min_purity) << "building " << b;
    EXPECT_TRUE(used.insert(best).second) << "two buildings share instance " << best;
  }
  EXPECT_EQ(S.buildings, inst.size());
  if (S.buildings != inst.size())
    for (const auto& p : S.planes)
      std::printf("plane n=(%.2f %.2f %.2f) area %.1f z %.1f..%.1f building %d\n", p.n.x, p.n.y, p.n.z, p.area, p.zmin,
                  p.zmax, p.building);
  // every true plane: its dominant segment covers >= min_purity of it and is that pure
  std::map<int, std::map<int, double>> by_plane;
  std::map<int, double> seg_area;
  for (std::size_t f = 0; f < s.num_faces(); ++f) {
    double a = owt::triangle_area(s.corner(f, 0), s.corner(f, 1), s.corner(f, 2));
    if (S.segment[f] >= 0) seg_area[S.segment[f]] += a;
    if (sc.plane[f] >= 0) by_plane[sc.plane[f]][S.segment[f]] += a;
  }
  EXPECT_EQ(int(by_plane.size()), sc.planes);
  std::set<int> segs;
  for (auto& [p, m] : by_plane) {
    int best = -1; double ba = 0, tot = 0;
    for (auto& [id, a] : m) { tot += a; if (id >= 0 && a > ba) { ba = a; best = id; } }
    ASSERT_GE(best, 0) << "plane " << p;
    EXPECT_GE(ba / tot, min_purity) << "plane " << p;
    EXPECT_GE(ba / seg_area[best], min_purity) << "plane " << p;
    EXPECT_TRUE(segs.insert(best).second) << "plane " << p << " shares segment " << best;
  }
  EXPECT_EQ(S.planes.size(), std::size_t(sc.planes));
}

TEST(Segment, CleanSceneWithGivenBareEarth) {
  Scene sc = make_scene(kBuildings);
  owt::BareEarth be = owt::bare_earth_from_mesh(terrain_only(64, 44, 1.0), 0.5);
  owt::Segmentation S = owt::segment_mesh(sc.soup, &be, {});
  EXPECT_FALSE(S.bare_earth_estimated);
  check_scene(sc, S, 0.995, 0.97);
  // plane types: 8 walls, 3 roofs, horizontal flat roof normal up
  EXPECT_EQ(S.walls, 8u);
  EXPECT_EQ(S.roofs, 3u);
  for (const auto& p : S.planes) {
    if (p.type == owt::PlaneType::wall) EXPECT_LT(std::fabs(p.n.z), 0.01);
    else EXPECT_GT(p.n.z, 0.3);
  }
}

TEST(Segment, CleanSceneEstimatedBareEarthAndRefinements) {
  Scene sc = make_scene(kBuildings, 64, 44, true, 0.01);
  for (auto m : {owt::RefineMethod::alpha_expansion, owt::RefineMethod::binary, owt::RefineMethod::none}) {
    owt::SegmentParams p;
    p.refine = m;
    owt::Segmentation S = owt::segment_mesh(sc.soup, nullptr, p);
    EXPECT_TRUE(S.bare_earth_estimated);
    check_scene(sc, S, 0.99, 0.95);
  }
}

TEST(Segment, SameResultOnOneAndTwoThreads) {
  // A larger scene (~48 k faces: a dozen parallel blocks of 4096) with noise and the noisy tree
  // crown, estimated and given bare earth. (Before the clutter rule the crown came out as a sixth
  // "building" here; check_scene requires exactly the five.)
  std::vector<Bldg> b = kBuildings;
  b.push_back({70, 10, 100, 40, 9, 14});
  b.push_back({120, 60, 150, 95, 7, 0});
  b.push_back({20, 70, 45, 100, 5, 9});
  Scene sc = make_scene(b, 170, 110, true, 0.01);
  ASSERT_GT(sc.soup.num_faces(), 40000u);
  owt::BareEarth be = owt::bare_earth_from_mesh(terrain_only(170, 110, 1.0), 0.5);
  const owt::BareEarth* const givens[] = {nullptr, &be};
  for (const owt::BareEarth* given : givens)
    for (auto m : {owt::RefineMethod::binary, owt::RefineMethod::alpha_expansion}) {
      owt::SegmentParams p;
      p.refine = m;
      p.threads = 1;
      owt::Segmentation a = owt::segment_mesh(sc.soup, given, p);
      p.threads = 2;
      owt::Segmentation c = owt::segment_mesh(sc.soup, given, p);
      EXPECT_EQ(a.label, c.label);
      EXPECT_EQ(a.segment, c.segment);
      EXPECT_EQ(a.building, c.building);
      EXPECT_EQ(a.maxflow, c.maxflow);
      ASSERT_EQ(a.planes.size(), c.planes.size());
      for (std::size_t i = 0; i < a.planes.size(); ++i) {
        EXPECT_EQ(a.planes[i].n.x, c.planes[i].n.x);
        EXPECT_EQ(a.planes[i].d, c.planes[i].d);
        EXPECT_EQ(a.planes[i].area, c.planes[i].area);
      }
      EXPECT_EQ(a.buildings, 5u);
      EXPECT_EQ(a.bare_earth.z, c.bare_earth.z);
      check_scene(sc, a, 0.99, 0.95);
    }
}

TEST(Segment, EstimatedBareEarthMatchesTerrain) {
  Scene sc = make_scene(kBuildings, 64, 44, false);
  owt::BareEarth be = owt::estimate_bare_earth(sc.soup, {});
  double ss = 0, mx = 0;
  int n = 0;
  for (double x = 1; x <= 63; x += 0.5)
    for (double y = 1; y <= 43; y += 0.5) {
      double d = be.height(x, y) - terrain_z(x, y);
      ss += d * d; mx = std::max(mx, std::fabs(d)); ++n;
    }
  EXPECT_LT(std::sqrt(ss / n), 0.15);
  EXPECT_LT(mx, 0.8);
}

TEST(Segment, BareEarthFromMeshIsExactOnPlanes) {
  TriangleSoup t = terrain_only(10, 10, 1.0);
  for (auto& p : t.positions) p.z = 5 + 0.1 * p.x - 0.2 * p.y;
  owt::BareEarth be = owt::bare_earth_from_mesh(t, 0.25);
  EXPECT_NEAR(be.height(3.3, 7.1), 5 + 0.33 - 1.42, 1e-5);
  EXPECT_NEAR(be.height(-5, 2), 5 + 0 - 0.4, 1e-5);  // clamped to the border
  EXPECT_TRUE(std::isnan(owt::BareEarth{}.height(0, 0)));
}

/// Writes a little-endian float TIFF with ModelPixelScale / ModelTiepoint / GDAL_NODATA.
void write_geotiff(const std::string& path, int w, int h, const std::vector<float>& px, double sx, double ox,
                   double oy, const char* nodata) {
  std::string out = "II*";
  out.push_back(0);
  auto u16 = [&](std::string& s, uint32_t v) { s.push_back(char(v & 255)); s.push_back(char(v >> 8)); };
  auto u32 = [&](std::string& s, uint32_t v) { u16(s, v & 0xffff); u16(s, v >> 16); };
  u32(out, 8);
  struct E { uint16_t tag, type; uint32_t count; std::string val; };
  auto d = [](std::initializer_list<double> v) { std::string s; for (double x : v) s.append((const char*)&x, 8); return s; };
  auto s16 = [&](uint32_t v) { std::string s; u16(s, v); u16(s, 0); return s; };
  auto s32 = [&](uint32_t v) { std::string s; u32(s, v); return s; };
  std::string data((const char*)px.data(), px.size() * 4);
  std::vector<E> es = {{256, 3, 1, s16(w)}, {257, 3, 1, s16(h)}, {258, 3, 1, s16(32)}, {259, 3, 1, s16(1)},
                       {262, 3, 1, s16(1)}, {273, 4, 1, ""}, {277, 3, 1, s16(1)}, {278, 3, 1, s16(h)},
                       {279, 4, 1, s32(uint32_t(data.size()))}, {339, 3, 1, s16(3)},
                       {33550, 12, 3, d({sx, sx, 0})}, {33922, 12, 6, d({0, 0, 0, ox, oy, 0})},
                       {42113, 2, uint32_t(std::strlen(nodata) + 1), std::string(nodata) + '\0'}};
  uint32_t extra = 8 + 2 + 12 * uint32_t(es.size()) + 4;
  std::string blobs;
  std::string ifd;
  u16(ifd, uint32_t(es.size()));
  uint32_t data_off = extra;
  for (auto& e : es) if (e.val.size() > 4) data_off += uint32_t(e.val.size());
  for (auto& e : es) {
    u16(ifd, e.tag); u16(ifd, e.type); u32(ifd, e.count);
    if (e.tag == 273) u32(ifd, data_off);
    else if (e.val.size() <= 4) { std::string v = e.val; v.resize(4, '\0'); ifd += v; }
    else { u32(ifd, extra + uint32_t(blobs.size())); blobs += e.val; }
  }
  u32(ifd, 0);
  std::ofstream(path, std::ios::binary) << out << ifd << blobs << data;
}

TEST(Segment, ReadsGeoTiffDem) {
  fs::path dir = fs::temp_directory_path() / "owt_test_segment_dem";
  fs::create_directories(dir);
  int w = 5, h = 4;
  std::vector<float> px(w * h);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) px[j * w + i] = float(10 * i + j);  // row 0 = north
  px[2 * w + 2] = -9999;
  std::string path = (dir / "dem.tif").string();
  write_geotiff(path, w, h, px, 2.0, 100, 200, "-9999");
  owt::BareEarth be = owt::read_bare_earth(path);
  ASSERT_EQ(be.nx, 5);
  ASSERT_EQ(be.ny, 4);
  EXPECT_DOUBLE_EQ(be.cell, 2.0);
  // pixel (i, j) centre = (100 + 2 i + 1, 200 - 2 j - 1)
  EXPECT_NEAR(be.height(101, 199), 0, 1e-6);
  EXPECT_NEAR(be.height(109, 199), 40, 1e-6);
  EXPECT_NEAR(be.height(101, 193), 3, 1e-6);
  EXPECT_NEAR(be.height(103, 196), 0.5 * (11 + 12), 1e-5);
  double filled = be.height(105, 195);  // the nodata pixel, filled from its neighbours
  EXPECT_GT(filled, 11);
  EXPECT_LT(filled, 32);
  std::ofstream(dir / "bad.tif") << "not a tiff";
  EXPECT_THROW(owt::read_bare_earth((dir / "bad.tif").string()), owt::InputError);
  EXPECT_THROW(owt::read_bare_earth((dir / "dem.xyz").string()), owt::InputError);
  fs::remove_all(dir);
}

TEST(Segment, BinaryMinCutIsOptimalOnAChain) {
  // chain of 5 nodes: ends pinned to 0 and 1, unit edges except a cheap one between 2 and 3
  std::vector<double> c0 = {0, 0.1, 0.1, 0.1, 1e30}, c1 = {1e30, 0.2, 0.2, 0.2, 0};
  std::vector<owt::segment_detail::CutEdge> e = {{0, 1, 1}, {1, 2, 1}, {2, 3, 0.05}, {3, 4, 1}};
  double flow = 0;
  auto lab = owt::segment_detail::binary_min_cut(c0, c1, e, &flow);
  EXPECT_EQ(lab, (std::vector<uint8_t>{0, 0, 0, 1, 1}));
  EXPECT_NEAR(flow, 0.1 + 0.1 + 0.2 + 0.05, 1e-9);  // data costs of nodes 1-3 + the cheap edge
}

TEST(Segment, AlphaExpansionSmoothsNoisyLabels) {
  // 1D chain of 30 nodes, three true blocks, one node in each block with a wrong preference
  const int n = 30;
  std::vector<std::vector<double>> cost(3, std::vector<double>(n, 1.0));
  std::vector<std::size_t> lab(n);
  for (int i = 0; i < n; ++i) {
    int t = i / 10;
    int pref = (i % 10 == 5) ? (t + 1) % 3 : t;
    cost[pref][i] = 0;
    lab[i] = pref;
  }
  std::vector<owt::segment_detail::CutEdge> e;
  for (int i = 0; i + 1 < n; ++i) e.push_back({i, i + 1, 0.8});
  owt::segment_detail::alpha_expansion(e, cost, lab);
  for (int i = 0; i < n; ++i) EXPECT_EQ(lab[i], std::size_t(i / 10)) << i;
}

TEST(Segment, WritesSegmentedPly) {
  Scene sc = make_scene({{10, 10, 20, 20, 5, 0}}, 30, 30, false);
  owt::SegmentParams p;
  owt::Segmentation S = owt::segment_mesh(sc.soup, nullptr, p);
  fs::path dir = fs::temp_directory_path() / "owt_test_segment_ply";
  fs::create_directories(dir);
  std::string path = (dir / "segmented.ply").string();
  owt::write_segmented_ply(path, sc.soup, S);
  std::vector<std::string> w;
  owt::PlyMesh m = owt::read_ply(path, &w);
  ASSERT_EQ(m.soup.num_faces(), sc.soup.num_faces());
  std::map<std::string, std::vector<int32_t>> props(m.face_int_properties.begin(), m.face_int_properties.end());
  EXPECT_EQ(props["label"], S.label);
  EXPECT_EQ(props["segment"], S.segment);
  EXPECT_EQ(props["building"], S.building);
  for (std::size_t f = 0; f < S.label.size(); ++f)
    if (S.label[f] == 0) { EXPECT_EQ(S.segment[f], -1); EXPECT_EQ(S.building[f], -1); }
  EXPECT_EQ(S.buildings, 1u);
  owt::Segmentation bad = S;
  bad.label.pop_back();
  EXPECT_THROW(owt::write_segmented_ply(path, sc.soup, bad), owt::UsageError);
  fs::remove_all(dir);
}

/// Appends a vertical one-sided sheet along x at y, from x0 to x1, from just below the terrain to
/// `height` above it, as a grid of 0.5 m (a tree crown's side, a rock face or a retaining wall
/// seen as one wall-like surface with nothing on top). Returns the index of its first face.
std::size_t add_wall_sheet(TriangleSoup& s, double y, double x0, double x1, double height) {
  const std::size_t first = s.triangles.size();
  const int nu = int(std::ceil((x1 - x0) / 0.5)), nv = int(std::ceil((height + 0.1) / 0.5));
  const uint32_t o = uint32_t(s.positions.size());
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) {
      const double x = x0 + (x1 - x0) * i / nu;
      s.positions.push_back({x, y, terrain_z(x, y) - 0.1 + (height + 0.1) * j / nv});
    }
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const uint32_t a = o + uint32_t(j * (nu + 1) + i), b = a + 1, c = a + uint32_t(nu) + 1, d = c + 1;
      s.triangles.push_back({a, b, d});  // normal towards -y
      s.triangles.push_back({a, d, c});
    }
  return first;
}

TEST(Segment, WallWithoutRoofIsABuildingOnlyAtTheCaptureEdge) {
  // Two houses, a 20 x 4 m wall-like sheet inside the capture, and one 0.2 m from its north edge
  // (the terrain's rim at y = 44: a building cut by the crop that shows only a wall).
  Scene sc = make_scene(kBuildings, 64, 44, false);
  const std::size_t inner = add_wall_sheet(sc.soup, 37.0, 5.0, 25.0, 4.0);
  const std::size_t edge = add_wall_sheet(sc.soup, 43.8, 30.0, 50.0, 4.0);
  const std::size_t end = sc.soup.triangles.size();
  owt::BareEarth be = owt::bare_earth_from_mesh(terrain_only(64, 44, 1.0), 0.5);
  auto instances_of = [&](const owt::Segmentation& S, std::size_t f0, std::size_t f1) {
    std::set<int> ids;
    for (std::size_t f = f0; f < f1; ++f) ids.insert(S.building[f]);
    return ids;
  };
  owt::SegmentParams off;
  off.building_min_roof_area = 0;
  const owt::Segmentation without = owt::segment_mesh(sc.soup, &be, off);
  EXPECT_EQ(without.buildings, 4u);  // the inner sheet is a building without the roof rule
  EXPECT_EQ(instances_of(without, inner, edge).count(-1), 0u);
  const owt::Segmentation S = owt::segment_mesh(sc.soup, &be, {});
  EXPECT_EQ(S.buildings, 3u);
  EXPECT_EQ(instances_of(S, inner, edge), std::set<int>{-1});  // inner sheet: no building
  const std::set<int> at_edge = instances_of(S, edge, end);
  EXPECT_EQ(at_edge.count(-1), 0u);
  EXPECT_EQ(at_edge.size(), 1u);
  // The houses are unchanged by the rule.
  for (std::size_t f = 0; f < inner; ++f) EXPECT_EQ(S.building[f] >= 0, without.building[f] >= 0) << f;
  owt::SegmentParams bad;
  bad.building_min_roof_area = -1;
  EXPECT_THROW(owt::segment_mesh(TriangleSoup{}, nullptr, bad), owt::UsageError);
}

/// A storage tank: a vertical cylinder wall (radius r, height h, from 0.1 m under the terrain)
/// with a flat roof disc sharing its rim, outward faces. Returns its first face.
std::size_t add_tank(TriangleSoup& s, double cx, double cy, double r, double h) {
  const std::size_t first = s.triangles.size();
  const int nu = 96, nv = 24;
  const double top = terrain_z(cx, cy) + h;
  const uint32_t o = uint32_t(s.positions.size());
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i < nu; ++i) {
      const double a = 2 * M_PI * i / nu, x = cx + r * std::cos(a), y = cy + r * std::sin(a);
      const double z0 = terrain_z(x, y) - 0.1;
      s.positions.push_back({x, y, z0 + (top - z0) * j / nv});
    }
  auto at = [&](int i, int j) { return o + uint32_t(j * nu + (i % nu)); };
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      s.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      s.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  const uint32_t c = uint32_t(s.positions.size());
  s.positions.push_back({cx, cy, top});
  for (int i = 0; i < nu; ++i) s.triangles.push_back({c, at(i, nv), at(i + 1, nv)});
  return first;
}

TEST(Segment, AStorageTankIsNotABuilding) {
  // The two houses and a tank of radius 9 m and height 12 m (the Maptaphut tanks' size).
  Scene sc = make_scene(kBuildings, 90, 44, false);
  const std::size_t tank = add_tank(sc.soup, 74, 22, 9, 12);
  const std::size_t end = sc.soup.triangles.size();
  owt::BareEarth be = owt::bare_earth_from_mesh(terrain_only(90, 44, 1.0), 0.5);
  owt::SegmentParams off;
  off.tank_max_radius = 0;
  const owt::Segmentation without = owt::segment_mesh(sc.soup, &be, off);
  ASSERT_EQ(without.buildings, 3u);  // the tank passes every other instance rule
  std::size_t tank_faces_in_a_building = 0;
  for (std::size_t f = tank; f < end; ++f) tank_faces_in_a_building += without.building[f] >= 0;
  EXPECT_GT(tank_faces_in_a_building, (end - tank) / 2);
  const owt::Segmentation S = owt::segment_mesh(sc.soup, &be, {});
  EXPECT_EQ(S.buildings, 2u);
  EXPECT_EQ(S.tanks, 1u);
  for (std::size_t f = tank; f < end; ++f) EXPECT_EQ(S.building[f], -1) << f;
  // The houses are unchanged by the rule.
  for (std::size_t f = 0; f < tank; ++f) EXPECT_EQ(S.building[f] >= 0, without.building[f] >= 0) << f;
  owt::SegmentParams bad;
  bad.tank_min_inliers = 1.5;
  EXPECT_THROW(owt::segment_mesh(TriangleSoup{}, nullptr, bad), owt::UsageError);
}

TEST(Segment, AttachedBuildingsMeetingAtAValleyAreSplit) {
  // Two gables side by side (an M roof: 24 x 16 m, one building shape, two attached
  // buildings meeting at a valley), beside a single gable and a flat-roofed house.
  const std::vector<Bldg> houses{{6, 10, 30, 26, 4, 7, 2}, {38, 8, 50, 20, 4, 0}, {38, 26, 54, 38, 3, 6}};
  Scene sc = make_scene(houses, 64, 44, false);
  owt::BareEarth be = owt::bare_earth_from_mesh(terrain_only(64, 44, 1.0), 0.5);
  owt::SegmentParams off;
  off.split_min_roof_area = 0;
  const owt::Segmentation whole = owt::segment_mesh(sc.soup, &be, off);
  ASSERT_EQ(whole.buildings, 3u);
  EXPECT_EQ(whole.split_instances, 0u);
  const owt::Segmentation S = owt::segment_mesh(sc.soup, &be, {});
  ASSERT_EQ(S.buildings, 4u);
  EXPECT_EQ(S.split_instances, 2u);
  // The M roof's west and east gables are two instances, each roof face in the one of its gable;
  // the single gable and the flat house stay one instance each.
  std::map<int, std::set<int32_t>> instances;  // true building (-1, -2: the M roof's halves) -> instances
  for (std::size_t f = 0; f < sc.soup.num_faces(); ++f) {
    if (sc.bldg[f] < 0 || S.building[f] < 0) continue;
    int key = sc.bldg[f];
    if (key == 0) {
      if (sc.cls[f] != 1 || sc.plane[f] < 4) continue;  // the roof faces: planes 4, 5 west; 6, 7 east
      key = sc.plane[f] <= 5 ? -1 : -2;
    }
    instances[key].insert(S.building[f]);
  }
  ASSERT_EQ(instances.size(), 4u);
  for (const auto& [key, ids] : instances) EXPECT_EQ(ids.size(), 1u) << key;
  EXPECT_NE(*instances[-1].begin(), *instances[-2].begin());
  EXPECT_NE(*instances[1].begin(), *instances[2].begin());
  owt::SegmentParams bad;
  bad.split_min_roof_area = -1;
  EXPECT_THROW(owt::segment_mesh(TriangleSoup{}, nullptr, bad), owt::UsageError);
}

TEST(Segment, AnInstanceThatShowsPlantGreenIsVegetation) {
  Scene sc = make_scene(kBuildings, 64, 44, false);
  owt::BareEarth be = owt::bare_earth_from_mesh(terrain_only(64, 44, 1.0), 0.5);
  const owt::Segmentation without = owt::segment_mesh(sc.soup, &be, {});
  ASSERT_EQ(without.buildings, 2u);
  // The source shows green over 40 % of the second house's faces (every other face, by area
  // about half), nowhere else.
  std::vector<uint8_t> veg(sc.soup.num_faces(), 0);
  std::size_t marked = 0;
  for (std::size_t f = 0; f < veg.size(); ++f)
    if (sc.bldg[f] == 1 && (f % 5) < 2) veg[f] = 1, ++marked;
  ASSERT_GT(marked, 0u);
  const owt::Segmentation S = owt::segment_mesh(sc.soup, &be, {}, nullptr, &veg);
  EXPECT_EQ(S.buildings, 1u);
  EXPECT_EQ(S.vegetation, 1u);
  for (std::size_t f = 0; f < veg.size(); ++f) {
    if (sc.bldg[f] == 1) EXPECT_EQ(S.building[f], -1) << f;
    if (sc.bldg[f] == 0) EXPECT_EQ(S.building[f] >= 0, without.building[f] >= 0) << f;
  }
  // Under the share (a few green faces: moss, a roof garden's edge) the house stays.
  std::vector<uint8_t> few(sc.soup.num_faces(), 0);
  for (std::size_t f = 0; f < few.size(); ++f)
    if (sc.bldg[f] == 1 && (f % 10) == 0) few[f] = 1;
  EXPECT_EQ(owt::segment_mesh(sc.soup, &be, {}, nullptr, &few).buildings, 2u);
  // The rule off, and a mask of the wrong size.
  owt::SegmentParams off;
  off.vegetation_max_share = 1;
  EXPECT_EQ(owt::segment_mesh(sc.soup, &be, off, nullptr, &veg).buildings, 2u);
  std::vector<uint8_t> short_mask(3, 0);
  EXPECT_THROW(owt::segment_mesh(sc.soup, &be, {}, nullptr, &short_mask), owt::UsageError);
}

TEST(CircleFit, CylinderWallsRectanglesAndStraightWalls) {
  using owt::segment_detail::fit_circle;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0, 0.05);
  // A 140-degree arc of radius 8 with 5 cm noise and a fifth of the weight off the circle.
  std::vector<std::array<double, 3>> arc;
  for (int i = 0; i < 400; ++i) {
    const double a = (-70 + 140.0 * i / 399) * M_PI / 180, r = 8 + noise(rng);
    arc.push_back({10 + r * std::cos(a), -5 + r * std::sin(a), 1});
  }
  for (int i = 0; i < 100; ++i) arc.push_back({10 + 0.03 * i, -5 + 0.02 * i, 1});
  const auto c = fit_circle(arc, 0.3, 0.03);
  ASSERT_TRUE(c.ok);
  EXPECT_NEAR(c.radius, 8, 0.05);
  EXPECT_NEAR(c.cx, 10, 0.1);
  EXPECT_NEAR(c.cy, -5, 0.1);
  EXPECT_LT(c.rms, 0.07);
  EXPECT_NEAR(c.inlier_share, 0.8, 0.02);
  EXPECT_GE(c.arc_deg, 140);
  EXPECT_LE(c.arc_deg, 160);
  // The walls of a 20 x 10 m rectangle: far from any circle.
  std::vector<std::array<double, 3>> rect;
  for (int i = 0; i < 200; ++i) {
    const double t = i / 199.0;
    rect.push_back({20 * t, 0, 1});
    rect.push_back({20 * t, 10, 1});
    rect.push_back({0, 10 * t, 1});
    rect.push_back({20, 10 * t, 1});
  }
  const auto r = fit_circle(rect, 0.3, 0.03);
  EXPECT_TRUE(!r.ok || r.inlier_share < 0.6 || r.rms > 0.03 * r.radius);
  // One straight wall: a huge radius over a short arc.
  std::vector<std::array<double, 3>> line;
  for (int i = 0; i < 100; ++i) line.push_back({0.3 * i, 2 + noise(rng), 1});
  const auto l = fit_circle(line, 0.3, 0.03);
  EXPECT_TRUE(!l.ok || l.radius > 40 || l.arc_deg < 75);
  // Degenerate input.
  EXPECT_FALSE(fit_circle({{0, 0, 1}, {1, 1, 1}}, 0.3, 0.03).ok);
  EXPECT_FALSE(fit_circle({}, 0.3, 0.03).ok);
}

TEST(Segment, EmptyMeshAndBadParameters) {
  owt::Segmentation S = owt::segment_mesh(TriangleSoup{}, nullptr, {});
  EXPECT_TRUE(S.label.empty());
  EXPECT_FALSE(S.warnings.empty());
  owt::SegmentParams p;
  p.plane_distance = 0;
  EXPECT_THROW(owt::segment_mesh(TriangleSoup{}, nullptr, p), owt::UsageError);
  p = {};
  p.clutter_max_radius = -1;
  EXPECT_THROW(owt::segment_mesh(TriangleSoup{}, nullptr, p), owt::UsageError);
  EXPECT_THROW(owt::parse_refine_method("magic"), owt::UsageError);
  EXPECT_EQ(owt::parse_refine_method("binary"), owt::RefineMethod::binary);
}

TEST(Segment, EachBadParameterIsNamedInTheError) {
  using P = owt::SegmentParams;
  const double nan = std::nan("");
  // Every field out of range in turn: the UsageError names that field, the rule and the value.
  const std::vector<std::pair<std::string, std::function<void(P&)>>> bad = {
      {"plane_distance", [](P& p) { p.plane_distance = 0; }},
      {"plane_distance", [](P& p) { p.plane_distance = INFINITY; }},
      {"plane_angle_deg", [](P& p) { p.plane_angle_deg = 0; }},
      {"plane_angle_deg", [](P& p) { p.plane_angle_deg = 90; }},
      {"ground_height_sigma", [nan](P& p) { p.ground_height_sigma = nan; }},
      {"min_plane_area", [](P& p) { p.min_plane_area = -1; }},
      {"wall_max_nz", [](P& p) { p.wall_max_nz = 0; }},
      {"wall_max_nz", [](P& p) { p.wall_max_nz = 1; }},
      {"wall_min_height", [](P& p) { p.wall_min_height = -0.5; }},
      {"ground_smoothness", [](P& p) { p.ground_smoothness = -1; }},
      {"refine_smoothness", [nan](P& p) { p.refine_smoothness = nan; }},
      {"convex_eta", [](P& p) { p.convex_eta = 0; }},
      {"convex_eta", [](P& p) { p.convex_eta = 1.5; }},
      {"absorb_area", [](P& p) { p.absorb_area = -2; }},
      {"absorb_distance", [](P& p) { p.absorb_distance = -0.1; }},
      {"merge_angle_deg", [](P& p) { p.merge_angle_deg = -6; }},
      {"merge_distance", [](P& p) { p.merge_distance = -0.2; }},
      {"clutter_max_radius", [](P& p) { p.clutter_max_radius = -1; }},
      {"clutter_max_area", [](P& p) { p.clutter_max_area = -30; }},
      {"building_gap", [](P& p) { p.building_gap = -1; }},
      {"refine_band", [](P& p) { p.refine_band = -1; }},
      {"building_min_area", [](P& p) { p.building_min_area = -10; }},
      {"ground_seed_height", [](P& p) { p.ground_seed_height = 0; }},
      {"threads", [](P& p) { p.threads = -2; }},
      {"building_min_roof_area", [](P& p) { p.building_min_roof_area = -4; }},
      {"capture_edge_margin", [](P& p) { p.capture_edge_margin = -0.5; }},
  };
  owt_test::expect_each_bad_field_named<P>("segment", bad, [](const P& p) { owt::segment_mesh(TriangleSoup{}, nullptr, p); });
  P p;
  p.plane_distance = 0;
  try {
    owt::segment_mesh(TriangleSoup{}, nullptr, p);
    ADD_FAILURE() << "plane_distance 0 accepted";
  } catch (const owt::UsageError& e) {
    EXPECT_STREQ(e.what(), "segment: plane_distance must be finite and > 0 (got 0)");
  }
  // The ends of the ranges that are allowed stay allowed.
  p = {};
  p.convex_eta = 1;
  p.min_plane_area = 0;
  p.refine_band = 0;
  p.threads = 0;
  p.capture_edge_margin = 0;
  p.building_min_roof_area = 0;
  EXPECT_NO_THROW(owt::segment_mesh(TriangleSoup{}, nullptr, p));
}

const std::string kShared = OWT_SHARED_DATA_DIR;

double face_area(const TriangleSoup& s, std::size_t f) { return owt::triangle_area(s.corner(f, 0), s.corner(f, 1), s.corner(f, 2)); }

TEST(Segment, RemeshedInsetCropMeetsTargets) {
  const std::string dir = kShared + "/synthetic-inset-42";
  if (!fs::exists(dir + "/truth/truth.json")) GTEST_SKIP() << "no " << dir;
  owt::IngestParams ip;
  ip.aoi = std::array<double, 4>{12, 40, 42, 71};  // building 1 with a margin of ground
  ip.check_textures = false;
  owt::RemeshParams rp;
  rp.voxel_size = 0.2;
  TriangleSoup mesh = owt::soup_from_mesh(owt::remesh(owt::read_input(dir + "/production", ip).soup, rp).mesh);
  ASSERT_GT(mesh.num_faces(), 10000u);
  owt::BareEarth be = owt::read_bare_earth(dir + "/bare_earth.obj");
  owt::Truth truth = owt::read_truth(dir);
  truth.buildings.erase(std::remove_if(truth.buildings.begin(), truth.buildings.end(), [](const owt::TrueBuilding& b) { return b.id != 1; }),
                        truth.buildings.end());
  ASSERT_EQ(truth.buildings.size(), 1u);
  TriangleSoup tb = owt::true_building_surfaces(truth), tt = owt::load_true_terrain(truth);
  for (bool given : {true}) {
    owt::Segmentation S = owt::segment_mesh(mesh, given ? &be : nullptr, {});
    auto g = owt::ground_segmentation(mesh, S.label, tb, tt);
    auto pl = owt::plane_segmentation(mesh, S.segment, truth);
    std::printf("inset crop (%s bare earth): %zu faces, IoU building %.4f ground %.4f, planes recall %.3f precision %.3f, %zu buildings\n",
                given ? "given" : "estimated", mesh.num_faces(), g.iou_building, g.iou_ground, pl.recall, pl.precision, S.buildings);
    EXPECT_GE(g.iou_building, 0.97);
    EXPECT_GE(g.iou_ground, 0.97);
    EXPECT_GE(pl.recall, 0.95);
    EXPECT_GE(pl.precision, 0.90);
    if (pl.precision < 0.9) {
      std::map<int, double> sa;
      for (std::size_t f = 0; f < mesh.num_faces(); ++f) if (S.segment[f] >= 0) sa[S.segment[f]] += face_area(mesh, f);
      for (auto [id, a] : sa) std::printf("  seg %d area %.1f n %.2f %.2f %.2f z %.1f..%.1f\n", id, a, S.planes[id].n.x, S.planes[id].n.y, S.planes[id].n.z, S.planes[id].zmin, S.planes[id].zmax);
    }
    EXPECT_EQ(S.buildings, 1u);
    // the true building's faces lie in exactly one instance
    std::set<int> ids;
    for (std::size_t f = 0; f < mesh.num_faces(); ++f) if (S.label[f] == 1) ids.insert(S.building[f]);
    EXPECT_EQ(ids.size(), 1u);
  }
  // the estimated bare earth agrees with the provided one on the crop
  owt::BareEarth est = owt::estimate_bare_earth(mesh, {});
  double ss = 0;
  int n = 0;
  for (double x = 14; x <= 40; x += 0.5)
    for (double y = 42; y <= 69; y += 0.5) { double d = est.height(x, y) - be.height(x, y); ss += d * d; ++n; }
  std::printf("estimated vs provided bare earth on the crop: RMS %.3f m\n", std::sqrt(ss / n));
  EXPECT_LT(std::sqrt(ss / n), 0.25);
}

/// The Helsinki crop's human label (1 ground -> 0, 3 building -> 1, 2 vegetation -> 2) of each
/// face of `mesh`: the label of the nearest source face centroid (a 1 m hash grid, searching
/// rings until a hit, then two more).
std::vector<int> human_classes(const owt::PlyMesh& src, const TriangleSoup& mesh) {
  const std::vector<int32_t>* human = nullptr;
  for (const auto& [name, v] : src.face_int_properties) if (name == "label") human = &v;
  if (!human) throw std::runtime_error("the Helsinki crop has no face property 'label'");
  std::map<std::pair<int, int>, std::vector<uint32_t>> grid;
  std::vector<Vec3> sc(src.soup.num_faces());
  for (std::size_t f = 0; f < sc.size(); ++f) {
    sc[f] = (src.soup.corner(f, 0) + src.soup.corner(f, 1) + src.soup.corner(f, 2)) / 3.0;
    grid[{int(std::floor(sc[f].x)), int(std::floor(sc[f].y))}].push_back(uint32_t(f));
  }
  std::vector<int> out(mesh.num_faces(), -1);
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    Vec3 c = (mesh.corner(f, 0) + mesh.corner(f, 1) + mesh.corner(f, 2)) / 3.0;
    int gx = int(std::floor(c.x)), gy = int(std::floor(c.y));
    double best = INFINITY;
    int bf = -1;
    for (int r = 0; r < 40 && (bf < 0 || r <= 2); ++r)
      for (int i = gx - r; i <= gx + r; ++i)
        for (int j = gy - r; j <= gy + r; ++j) {
          if (std::max(std::abs(i - gx), std::abs(j - gy)) != r) continue;
          auto it = grid.find({i, j});
          if (it == grid.end()) continue;
          for (uint32_t k : it->second) {
            double d = owt::squared_norm(sc[k] - c);
            if (d < best) { best = d; bf = int(k); }
          }
        }
    if (bf < 0) continue;
    const int h = (*human)[std::size_t(bf)];
    out[f] = h == 1 ? 0 : h == 3 ? 1 : 2;
  }
  return out;
}

/// Agreement of our labels with the SUM human labels of the Helsinki crop after remeshing:
/// human labels transferred to each remeshed face from the nearest source face centroid
/// (1 ground -> 0, 3 building -> 1, 2 vegetation -> 2), area weighted.
TEST(Segment, HelsinkiAgreementWithHumanLabels) {
  const std::string path = kShared + "/helsinki-sum-cc/tiny_test_c.ply";
  if (!fs::exists(path)) GTEST_SKIP() << "no " << path;
  std::vector<std::string> w;
  owt::PlyMesh src = owt::read_ply(path, &w);
  owt::RemeshParams rp;
  rp.voxel_size = 0.15;
  TriangleSoup mesh = owt::soup_from_mesh(owt::remesh(src.soup, rp).mesh);
  ASSERT_GT(mesh.num_faces(), 5000u);
  owt::Segmentation S = owt::segment_mesh(mesh, nullptr, {});
  const std::vector<int> human = human_classes(src, mesh);
  double agree = 0, total = 0;
  std::array<std::array<double, 3>, 3> conf{};
  for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
    ASSERT_GE(human[f], 0);
    const int truth = human[f];
    double a = face_area(mesh, f);
    total += a;
    conf[truth][std::clamp(S.label[f], 0, 2)] += a;
    if (truth == S.label[f]) agree += a;
  }
  double bld_agree = 0;
  for (int t = 0; t < 3; ++t) for (int p = 0; p < 3; ++p) if ((t == 1) == (p == 1)) bld_agree += conf[t][p];
  std::printf("Helsinki: %zu faces, 3-class agreement %.3f, building-vs-rest agreement %.3f\n", mesh.num_faces(),
              agree / total, bld_agree / total);
  for (int t = 0; t < 3; ++t) std::printf("  human %d: %.1f %.1f %.1f m2\n", t, conf[t][0], conf[t][1], conf[t][2]);
  // Measured 0.826 / 0.871 (voxel 0.15, defaults; 0.771 / 0.773 before the clutter rule, when
  // the vegetation came out as building): the curved vegetation patches are now label 2; an
  // elevated courtyard (~3 m step) is still partly building.
  EXPECT_GE(agree / total, 0.80);
  EXPECT_GE(bld_agree / total, 0.84);
  EXPECT_GE(conf[2][2], 0.8 * (conf[2][0] + conf[2][1] + conf[2][2]));  // vegetation -> other
}

// The whole run at the defaults on the Helsinki crop: its buildings are corners of larger ones
// that the crop cuts, so every model is `partial`, and every instance stands mostly on faces the
// human labels call building (no tree or ground patch becomes a building). Measured
// (2026-12-22): 2 instances, 97 % and 99 % of their area on human building faces.
TEST(Segment, HelsinkiRunModelsOnlyCutBuildingsAndAsPartial) {
  const std::string path = kShared + "/helsinki-sum-cc/tiny_test_c.ply";
  if (!fs::exists(path)) GTEST_SKIP() << "no " << path;
  owt_test::TempDir dir;
  owt::RunParams p;
  p.input = path;
  p.output_dir = (dir.path / "out").string();
  p.threads = 2;
  const owt::RunOutcome run = owt::run_pipeline(p);
  EXPECT_GE(run.buildings, 1u);
  EXPECT_EQ(run.partial, run.buildings);
  std::vector<std::string> w;
  const owt::PlyMesh src = owt::read_ply(path, &w);
  const owt::PlyMesh seg = owt::read_ply(p.output_dir + "/segmented.ply", &w);
  const std::vector<int32_t>* building = nullptr;
  for (const auto& [name, v] : seg.face_int_properties) if (name == "building") building = &v;
  ASSERT_NE(building, nullptr);
  const std::vector<int> human = human_classes(src, seg.soup);
  std::map<int, std::array<double, 3>> by_instance;  // instance -> area per human class
  for (std::size_t f = 0; f < seg.soup.num_faces(); ++f)
    if ((*building)[f] >= 0 && human[f] >= 0) by_instance[(*building)[f]][std::size_t(human[f])] += face_area(seg.soup, f);
  EXPECT_EQ(by_instance.size(), run.buildings);
  for (const auto& [id, a] : by_instance) {
    const double total = a[0] + a[1] + a[2];
    std::printf("Helsinki run: instance %d on human ground %.1f, building %.1f, vegetation %.1f m2\n", id, a[0], a[1], a[2]);
    EXPECT_GE(a[1], 0.5 * total) << "instance " << id;
  }
}

// ---------------------------------------------------------------------------------------------
// Clutter scene (issue 4: "non-planar clutter (trees, cars, blobs) gets label 2"): ground, three
// buildings and five trees (trunk + lumpy crown, 3-10 m high; one 0.3 m from a wall, one
// overhanging a roof edge) and a car (4.5 x 1.8 x 1.5 m), as an overlapping soup remeshed by
// owt::remesh like the real pipeline. Truth per remeshed face: the object whose (approximate)
// signed distance is smallest at the face centroid (the surface of a union is where the union's
// distance min_i d_i vanishes, and its argmin is the object the surface belongs to).

double clutter_terrain(double x, double y) { return 50 + 0.03 * x - 0.02 * y + 0.3 * std::sin(x / 7.0) * std::cos(y / 9.0); }

/// A convex building: footprint [x0,x1]x[y0,y1], eave (and ridge along y at mid x) above `base`.
struct CBldg {
  double x0, y0, x1, y1, eave, ridge;  ///< ridge 0: flat
  double base = 0;
  double roof(double x) const {
    double mid = 0.5 * (x0 + x1);
    return base + (ridge > 0 ? eave + (ridge - eave) * (1 - std::fabs(x - mid) / (0.5 * (x1 - x0))) : eave);
  }
  /// Signed distance of a convex polyhedron as the largest plane distance (exact inside, a
  /// lower bound outside: enough to find the nearest object at the surface).
  double sdf(const Vec3& p) const {
    double d = std::max({x0 - p.x, p.x - x1, y0 - p.y, p.y - y1, base - 3 - p.z});
    if (ridge <= 0) return std::max(d, p.z - (base + eave));
    double mid = 0.5 * (x0 + x1), hw = 0.5 * (x1 - x0), s = (ridge - eave) / hw, c = 1 / std::sqrt(1 + s * s);
    double zr = base + ridge;
    // roof halves: z <= zr - s |x - mid|
    return std::max(d, (p.z - zr + s * std::fabs(p.x - mid)) * c);
  }
};

/// A tree: trunk (radius 0.35 m) up to the crown centre; a lumpy ellipsoidal crown whose radius
/// is modulated by a few directional waves (amplitude a few tens of cm: lumps of 1-2 m).
struct CTree {
  double x, y, top, radius, rz;  ///< top above the terrain; horizontal / vertical crown radius
  double noise = 0.05;           ///< vertex noise (m) of the crown: leaves, photogrammetric noise
  double base = 0;
  std::array<Vec3, 6> dirs{};
  std::array<double, 6> freq{}, phase{};
  Vec3 centre() const { return {x, y, base + top - rz}; }
  double lump(const Vec3& u) const {
    double s = 1;
    for (int k = 0; k < 6; ++k) s += 0.06 * std::cos(freq[k] * owt::dot(u, dirs[k]) + phase[k]);
    return s;
  }
  double crown_sdf(const Vec3& p) const {
    Vec3 q = p - centre();
    Vec3 e{q.x / radius, q.y / radius, q.z / rz};
    double l = owt::norm(e);
    if (l < 1e-9) return -std::min(radius, rz);
    return (l - lump(e / l)) * std::min(radius, rz);
  }
  double trunk_sdf(const Vec3& p) const {
    return std::max(std::hypot(p.x - x, p.y - y) - 0.35, p.z - centre().z);
  }
};

struct ClutterScene {
  std::vector<CBldg> bldgs;
  std::vector<CTree> trees;
  std::vector<CBldg> car;  ///< one box, 1.0 m high at its ends, 1.5 m in the middle
  TriangleSoup soup;
  /// truth per face of a mesh: class (0 ground, 1 building, 2 tree, 3 car) and building id
  void classify(const TriangleSoup& m, std::vector<int>& cls, std::vector<int>& bid) const {
    cls.assign(m.num_faces(), 0);
    bid.assign(m.num_faces(), -1);
    for (std::size_t f = 0; f < m.num_faces(); ++f) {
      Vec3 p = (m.corner(f, 0) + m.corner(f, 1) + m.corner(f, 2)) / 3.0;
      double best = p.z - clutter_terrain(p.x, p.y);
      for (std::size_t b = 0; b < bldgs.size(); ++b) {
        double d = bldgs[b].sdf(p);
        if (d < best) { best = d; cls[f] = 1; bid[f] = int(b); }
      }
      for (std::size_t t = 0; t < trees.size(); ++t) {
        double d = std::min(trees[t].crown_sdf(p), trees[t].trunk_sdf(p));
        if (d < best) { best = d; cls[f] = 2; bid[f] = -2 - int(t); }
      }
      for (const auto& c : car) {
        double d = c.sdf(p);
        if (d < best) { best = d; cls[f] = 3; bid[f] = -1; }
      }
    }
  }
};

/// Appends a parametric grid surface P(u, v), u, v in [0, 1], of nu x nv quads (two triangles
/// each), skipping quads whose centre `skip`s (photogrammetry-like small triangles).
template <class P, class Skip>
void add_grid(TriangleSoup& s, int nu, int nv, P&& pos, Skip&& skip) {
  uint32_t o = uint32_t(s.positions.size());
  for (int j = 0; j <= nv; ++j)
    for (int i = 0; i <= nu; ++i) s.positions.push_back(pos(double(i) / nu, double(j) / nv));
  for (int j = 0; j < nv; ++j)
    for (int i = 0; i < nu; ++i) {
      if (skip(pos((i + 0.5) / nu, (j + 0.5) / nv))) continue;
      uint32_t a = o + uint32_t(j * (nu + 1) + i), b = a + 1, c = a + uint32_t(nu) + 1, d = c + 1;
      s.triangles.push_back({a, b, d});
      s.triangles.push_back({a, d, c});
    }
}
auto no_skip = [](const Vec3&) { return false; };
int steps(double len, double h = 0.2) { return std::max(1, int(std::ceil(len / h))); }

/// Walls (from just below the terrain up to the roof line) and roof of a building or car box.
void add_box_soup(TriangleSoup& s, const CBldg& b) {
  auto wall = [&](double xa, double ya, double xb, double yb) {
    double top = std::max(b.roof(xa), b.roof(xb)) - b.base + 1, len = std::hypot(xb - xa, yb - ya);
    int nu = 2 * steps(0.5 * len);
    add_grid(s, nu, steps(top), [&](double u, double v) {
      double x = xa + u * (xb - xa), y = ya + u * (yb - ya), z0 = clutter_terrain(x, y) - 0.05;
      return Vec3{x, y, z0 + v * (b.roof(x) - z0)};
    }, no_skip);
  };
  wall(b.x0, b.y0, b.x1, b.y0);
  wall(b.x1, b.y0, b.x1, b.y1);
  wall(b.x1, b.y1, b.x0, b.y1);
  wall(b.x0, b.y1, b.x0, b.y0);
  add_grid(s, 2 * steps(0.5 * (b.x1 - b.x0)), steps(b.y1 - b.y0), [&](double u, double v) {
    double x = b.x0 + u * (b.x1 - b.x0);
    return Vec3{x, b.y0 + v * (b.y1 - b.y0), b.roof(x)};
  }, no_skip);
}

void add_tree_soup(TriangleSoup& s, const CTree& t, std::mt19937& rng) {
  std::normal_distribution<double> nd(0, t.noise);
  Vec3 c = t.centre();
  const int nu = 2 * steps(M_PI * t.radius), nv = steps(M_PI * t.rz);
  std::vector<double> noise((nu + 1) * (nv + 1));
  for (auto& e : noise) e = nd(rng);
  for (int j = 0; j <= nv; ++j) noise[j * (nu + 1) + nu] = noise[j * (nu + 1)];  // closed seam
  add_grid(s, nu, nv, [&](double a, double b) {
    double th = M_PI * b, ph = 2 * M_PI * a;
    Vec3 u{std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th)};
    int i = int(std::lround(a * nu)), j = int(std::lround(b * nv));
    double r = t.lump(u) + ((j == 0 || j == nv) ? 0 : noise[j * (nu + 1) + i] / std::min(t.radius, t.rz));
    return c + Vec3{r * u.x * t.radius, r * u.y * t.radius, r * u.z * t.rz};
  }, no_skip);
  // trunk: radius 0.35 m from just below the terrain into the crown
  add_grid(s, 8, steps(c.z - t.base), [&](double a, double b) {
    return Vec3{t.x + 0.35 * std::cos(2 * M_PI * a), t.y + 0.35 * std::sin(2 * M_PI * a), t.base - 0.1 + b * (c.z - t.base + 0.1)};
  }, no_skip);
}

ClutterScene make_clutter_scene() {
  ClutterScene sc;
  auto base_of = [](double x0, double y0, double x1, double y1) {
    double z = -1e9;
    for (double x = x0; x <= x1; x += 0.5)
      for (double y = y0; y <= y1; y += 0.5) z = std::max(z, clutter_terrain(x, y));
    return z;
  };
  sc.bldgs = {{6, 6, 20, 18, 7, 0}, {28, 8, 40, 22, 5, 9}, {8, 26, 16, 34, 4, 0}};
  for (auto& b : sc.bldgs) b.base = base_of(b.x0, b.y0, b.x1, b.y1);
  // x, y, top, horizontal radius, vertical radius
  sc.trees = {{45, 33, 10, 3.5, 3.2},   // free-standing, 10 m
              {22.3, 9, 6, 2.0, 1.8},   // 0.3 m from the east wall of building 0
              {26.5, 15, 8.5, 3.0, 2.5}, // overhangs the west eave of building 1 (x = 28, eave 5 m)
              {4, 22, 3.5, 1.5, 1.2, 0.15},  // small, 3.5 m, rough
              {24, 36, 6, 2.5, 2.2, 0.15}};  // medium, 6 m, rough
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> ang(0, 2 * M_PI), fr(3, 6), cz(-1, 1);
  for (auto& t : sc.trees) {
    t.base = clutter_terrain(t.x, t.y);
    for (int k = 0; k < 6; ++k) {
      double z = cz(rng), a = ang(rng), r = std::sqrt(1 - z * z);
      t.dirs[k] = {r * std::cos(a), r * std::sin(a), z};
      t.freq[k] = fr(rng);
      t.phase[k] = ang(rng);
    }
  }
  // car: 4.5 x 1.8 m, 1.0 m high at its ends rising to 1.5 m in the middle
  CBldg car{30, 30, 34.5, 31.8, 1.0, 1.5};
  car.base = base_of(car.x0, car.y0, car.x1, car.y1);
  sc.car = {car};
  auto& s = sc.soup;
  // ground at 0.25 m, cut out (raggedly, by quad centre) under the buildings and the car
  add_grid(s, 200, 168, [](double u, double v) { return Vec3{50 * u, 42 * v, clutter_terrain(50 * u, 42 * v)}; },
           [&](const Vec3& p) {
             for (const auto& b : sc.bldgs) if (p.x > b.x0 && p.x < b.x1 && p.y > b.y0 && p.y < b.y1) return true;
             const auto& c = sc.car[0];
             return p.x > c.x0 && p.x < c.x1 && p.y > c.y0 && p.y < c.y1;
           });
  for (const auto& b : sc.bldgs) add_box_soup(s, b);
  add_box_soup(s, sc.car[0]);
  for (const auto& t : sc.trees) add_tree_soup(s, t, rng);
  return sc;
}

TEST(Segment, ClutterSceneTreesAndCarAreNotBuildings) {
  ClutterScene sc = make_clutter_scene();
  owt::RemeshParams rp;
  rp.voxel_size = 0.2;
  TriangleSoup mesh = owt::soup_from_mesh(owt::remesh(sc.soup, rp).mesh);
  ASSERT_GT(mesh.num_faces(), 50000u);
  std::vector<int> cls, bid;
  sc.classify(mesh, cls, bid);

  TriangleSoup terrain = terrain_only(50, 42, 1.0);
  for (auto& p : terrain.positions) p.z = clutter_terrain(p.x, p.y);
  owt::BareEarth be = owt::bare_earth_from_mesh(terrain, 0.5);
  {  // without the clutter rule the scene is hard: crowns come out as (parts of) buildings
    owt::SegmentParams off;
    off.clutter_max_radius = 0;
    owt::Segmentation S = owt::segment_mesh(mesh, &be, off);
    double tree = 0, tree_bld = 0, inter = 0, uni = 0;
    for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
      const double a = face_area(mesh, f);
      if (cls[f] == 2) { tree += a; if (S.label[f] == 1) tree_bld += a; }
      if (cls[f] == 1 && S.label[f] == 1) inter += a;
      if (cls[f] == 1 || S.label[f] == 1) uni += a;
    }
    std::printf("clutter scene without the clutter rule: %zu buildings, building IoU %.4f, tree label 1 %.3f\n",
                S.buildings, inter / uni, tree_bld / tree);
    EXPECT_GT(tree_bld / tree, 0.5);
  }
  for (bool given : {true, false}) {
    owt::Segmentation S = owt::segment_mesh(mesh, given ? &be : nullptr, {});
    EXPECT_GT(S.clutter_segments, 10u);
    std::array<std::array<double, 3>, 4> conf{};
    double inter = 0, uni = 0;
    for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
      double a = face_area(mesh, f);
      conf[cls[f]][std::clamp(S.label[f], 0, 2)] += a;
      bool tb = cls[f] == 1, pb = S.label[f] == 1;
      if (tb && pb) inter += a;
      if (tb || pb) uni += a;
    }
    double tree_area = conf[2][0] + conf[2][1] + conf[2][2], car_area = conf[3][0] + conf[3][1] + conf[3][2];
    std::printf("clutter scene (%s bare earth): %zu faces, %zu buildings, building IoU %.4f, tree label 2 %.3f (1: %.3f), "
                "car label 2 %.3f (0: %.3f, 1: %.3f)\n", given ? "given" : "estimated", mesh.num_faces(), S.buildings,
                inter / uni, conf[2][2] / tree_area, conf[2][1] / tree_area, conf[3][2] / car_area, conf[3][0] / car_area,
                conf[3][1] / car_area);
    for (int t = 0; t < 4; ++t) std::printf("  true %d: %.1f %.1f %.1f m2\n", t, conf[t][0], conf[t][1], conf[t][2]);
    // instances: each true building one instance (its dominant one, distinct), no other instance
    std::map<int, std::map<int, double>> inst;  // true building -> instance -> area
    std::map<int, std::array<double, 4>> by_inst;  // instance -> area per true class
    for (std::size_t f = 0; f < mesh.num_faces(); ++f) {
      double a = face_area(mesh, f);
      if (bid[f] >= 0 && cls[f] == 1) inst[bid[f]][S.building[f]] += a;
      if (S.building[f] >= 0) by_inst[S.building[f]][cls[f]] += a;
    }
    std::set<int> used;
    for (auto& [b, m] : inst) {
      int best = -1; double ba = 0;
      for (auto& [id, a] : m) if (id >= 0 && a > ba) { ba = a; best = id; }
      EXPECT_GE(best, 0) << "building " << b;
      EXPECT_TRUE(used.insert(best).second) << "two buildings share instance " << best;
    }
    std::map<int, std::array<double, 3>> per_tree;
    for (std::size_t f = 0; f < mesh.num_faces(); ++f)
      if (bid[f] <= -2) per_tree[-2 - bid[f]][std::clamp(S.label[f], 0, 2)] += face_area(mesh, f);
    for (auto& [t, a] : per_tree) std::printf("  tree %d: label 0 %.1f, 1 %.1f, 2 %.1f m2\n", t, a[0], a[1], a[2]);
    for (auto& [id, a] : by_inst) {
      std::printf("  instance %d: ground %.1f building %.1f tree %.1f car %.1f m2\n", id, a[0], a[1], a[2], a[3]);
      EXPECT_GT(a[1], 4 * (a[2] + a[3])) << "instance " << id << " is mostly clutter";
    }
    EXPECT_EQ(S.buildings, sc.bldgs.size());
    EXPECT_GE(inter / uni, 0.97);
    EXPECT_GE(conf[2][2] / tree_area, 0.90);
    EXPECT_LT(conf[2][1] / tree_area, 0.05);
    EXPECT_GE(conf[3][2] / car_area, 0.90);
  }
}

}  // namespace

// A concrete pit (10 x 10 m, 4 m deep, with a 0.3 m rim) beside a 4 m house, on flat ground, with
// a bare earth that follows the pit's floor (as an estimate from the surface does): the pit's
// walls and rim pass the height rule over that bare earth, but its top is not
// building_min_height over the ground around it, so it is no building; the house is.
TEST(Segment, APitIsNotABuildingThoughItsWallsAreTall) {
  const double step = 0.25;
  const auto height = [](double x, double y, bool earth) {
    if (x > 5 && x < 15 && y > 5 && y < 15) return earth ? 0.0 : 4.0;  // the house
    const bool pit = x > 25 && x < 35 && y > 5 && y < 15;
    if (!pit) return 0.0;
    if (earth) return -4.0;
    return x > 26 && x < 34 && y > 6 && y < 14 ? -4.0 : 0.3;  // floor, rim
  };
  const auto field = [&](bool earth) {
    TriangleSoup s;
    const int nx = 161, ny = 81;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) s.positions.push_back({i * step, j * step, height(i * step, j * step, earth)});
    for (int j = 0; j + 1 < ny; ++j)
      for (int i = 0; i + 1 < nx; ++i) {
        const uint32_t a = uint32_t(j * nx + i), b = a + 1, c = a + uint32_t(nx) + 1, d = a + uint32_t(nx);
        s.triangles.push_back({a, b, c});
        s.triangles.push_back({a, c, d});
      }
    return s;
  };
  const TriangleSoup soup = field(false);
  const owt::BareEarth be = owt::bare_earth_from_mesh(field(true), 0.5);
  const owt::Segmentation S = owt::segment_mesh(soup, &be, {});
  EXPECT_EQ(S.buildings, 1u);
  EXPECT_GE(S.sunken, 1u);  // the pit passed every other rule
  std::size_t pit_in_building = 0, house_in_building = 0, house = 0;
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    const Vec3 c = (soup.corner(f, 0) + soup.corner(f, 1) + soup.corner(f, 2)) / 3.0;
    if (c.x > 25 && c.x < 35 && c.y > 5 && c.y < 15) pit_in_building += S.building[f] >= 0;
    if (c.x > 5.5 && c.x < 14.5 && c.y > 5.5 && c.y < 14.5) {
      ++house;
      house_in_building += S.building[f] >= 0;
    }
  }
  EXPECT_EQ(pit_in_building, 0u);
  EXPECT_GT(house_in_building, house / 2);
}
