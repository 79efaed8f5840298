// Tests of the segment stage: generated clean scenes with known labels and planes, bare earth
// (mesh, GeoTIFF, estimate), graph cuts, a remeshed crop of synthetic-inset-42 and the real
// Helsinki crop against its human labels.
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/remesh.hpp>
#include <owt/segment.hpp>

#include "segment/segment_internal.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>

namespace {

using owt::TriangleSoup;
using owt::Vec3;
namespace fs = std::filesystem;

double terrain_z(double x, double y) { return 100 + 0.02 * x + 0.4 * std::sin(x / 9.0) * std::cos(y / 11.0); }

/// An axis-aligned building on the 1 m grid: footprint [x0,x1]x[y0,y1] (integers), eave height
/// above the highest terrain corner, optional gable ridge along y at the footprint's middle x.
struct Bldg {
  int x0, y0, x1, y1;
  double eave, ridge;  ///< ridge = 0: flat roof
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
    double eave = base + b.eave, mid = 0.5 * (b.x0 + b.x1);
    auto roof_z = [&](double x) {
      return b.ridge > 0 ? eave + (b.ridge - b.eave) * (1 - std::fabs(x - mid) / (0.5 * (b.x1 - b.x0))) : eave;
    };
    int pl0 = sc.planes;
    // roof planes: flat = pl0+4; gable: west half pl0+4, east half pl0+5
    sc.planes += b.ridge > 0 ? 6 : 5;
    std::map<std::pair<int, int>, uint32_t> roof_v;
    for (int i = b.x0; i <= b.x1; ++i)
      for (int j = b.y0; j <= b.y1; ++j) {
        roof_v[{i, j}] = uint32_t(s.positions.size());
        s.positions.push_back({double(i), double(j), roof_z(i) + jitter()});
      }
    for (int i = b.x0; i < b.x1; ++i)
      for (int j = b.y0; j < b.y1; ++j) {
        int pl = b.ridge > 0 ? (i + 0.5 < mid ? pl0 + 4 : pl0 + 5) : pl0 + 4;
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
  // A larger scene (~48 k faces: a dozen parallel blocks of 4096) with noise, estimated and given
  // bare earth. No tree: in this larger scene the noisy crown of make_scene comes out as a sixth
  // "building" (docs/segment.md, limits), which is not what this test is about.
  std::vector<Bldg> b = kBuildings;
  b.push_back({70, 10, 100, 40, 9, 14});
  b.push_back({120, 60, 150, 95, 7, 0});
  b.push_back({20, 70, 45, 100, 5, 9});
  Scene sc = make_scene(b, 170, 110, false, 0.01);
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

TEST(Segment, EmptyMeshAndBadParameters) {
  owt::Segmentation S = owt::segment_mesh(TriangleSoup{}, nullptr, {});
  EXPECT_TRUE(S.label.empty());
  EXPECT_FALSE(S.warnings.empty());
  owt::SegmentParams p;
  p.plane_distance = 0;
  EXPECT_THROW(owt::segment_mesh(TriangleSoup{}, nullptr, p), owt::UsageError);
  EXPECT_THROW(owt::parse_refine_method("magic"), owt::UsageError);
  EXPECT_EQ(owt::parse_refine_method("binary"), owt::RefineMethod::binary);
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

/// Agreement of our labels with the SUM human labels of the Helsinki crop after remeshing:
/// human labels transferred to each remeshed face from the nearest source face centroid
/// (1 ground -> 0, 3 building -> 1, 2 vegetation -> 2), area weighted.
TEST(Segment, HelsinkiAgreementWithHumanLabels) {
  const std::string path = kShared + "/helsinki-sum-cc/tiny_test_c.ply";
  if (!fs::exists(path)) GTEST_SKIP() << "no " << path;
  std::vector<std::string> w;
  owt::PlyMesh src = owt::read_ply(path, &w);
  const std::vector<int32_t>* human = nullptr;
  for (const auto& [name, v] : src.face_int_properties) if (name == "label") human = &v;
  ASSERT_NE(human, nullptr);
  owt::RemeshParams rp;
  rp.voxel_size = 0.15;
  TriangleSoup mesh = owt::soup_from_mesh(owt::remesh(src.soup, rp).mesh);
  ASSERT_GT(mesh.num_faces(), 5000u);
  owt::Segmentation S = owt::segment_mesh(mesh, nullptr, {});
  // nearest source centroid through a 1 m hash grid (searching rings until a hit, then one more)
  std::map<std::pair<int, int>, std::vector<uint32_t>> grid;
  std::vector<Vec3> sc(src.soup.num_faces());
  for (std::size_t f = 0; f < sc.size(); ++f) {
    sc[f] = (src.soup.corner(f, 0) + src.soup.corner(f, 1) + src.soup.corner(f, 2)) / 3.0;
    grid[{int(std::floor(sc[f].x)), int(std::floor(sc[f].y))}].push_back(uint32_t(f));
  }
  double agree = 0, total = 0;
  std::array<std::array<double, 3>, 3> conf{};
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
    ASSERT_GE(bf, 0);
    int h = (*human)[bf];
    int truth = h == 1 ? 0 : h == 3 ? 1 : 2;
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
  // Measured 0.765 / 0.765 (voxel 0.15, defaults): vegetation of this coarse mesh is faceted
  // and ends up in the building class; an elevated courtyard (~3 m step) partly too.
  EXPECT_GE(agree / total, 0.70);
  EXPECT_GE(bld_agree / total, 0.70);
}

}  // namespace
