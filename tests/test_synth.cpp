// Tests of the synthetic inset generator (src/synth): layout, determinism, truth solids, areas,
// planted defects and textures, checked against the files it writes.
#include <gtest/gtest.h>

#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/synth.hpp>

#include "synth/synth_internal.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <numeric>
#include <set>
#include <sstream>
#include <unistd.h>

namespace fs = std::filesystem;
using owt::Vec3;
using json = nlohmann::json;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

/// Minimal OBJ reader for the generator's own output (v, vt, f with v or v/vt, polygons).
struct Obj {
  std::vector<Vec3> v;
  std::vector<owt::Vec2f> vt;
  std::vector<std::vector<int>> f, ft;  // 0-based
};

Obj load_obj(const fs::path& p) {
  Obj o;
  std::istringstream in(slurp(p));
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      Vec3 q;
      ls >> q.x >> q.y >> q.z;
      o.v.push_back(q);
    } else if (tag == "vt") {
      owt::Vec2f t;
      ls >> t.u >> t.v;
      o.vt.push_back(t);
    } else if (tag == "f") {
      std::vector<int> f, ft;
      std::string c;
      while (ls >> c) {
        auto s = c.find('/');
        f.push_back(std::stoi(c.substr(0, s)) - 1);
        if (s != std::string::npos) ft.push_back(std::stoi(c.substr(s + 1)) - 1);
      }
      o.f.push_back(f);
      o.ft.push_back(ft);
    }
  }
  return o;
}

double tri_area(const Vec3& a, const Vec3& b, const Vec3& c) { return owt::triangle_area(a, b, c); }

/// Area of planar polygon faces (vector area, right for concave polygons too).
double obj_area(const Obj& o) {
  double a = 0;
  for (const auto& f : o.f) {
    Vec3 n{0, 0, 0};
    for (std::size_t k = 1; k + 1 < f.size(); ++k) n += owt::triangle_area_vector(o.v[f[0]], o.v[f[k]], o.v[f[k + 1]]);
    a += 0.5 * owt::norm(n);
  }
  return a;
}

fs::path temp_root() {
  fs::path p = fs::temp_directory_path() / ("owt_test_synth_" + std::to_string(::getpid()));
  fs::create_directories(p);
  return p;
}

std::map<std::string, std::string> all_files(const fs::path& dir) {
  std::map<std::string, std::string> m;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file()) m[fs::relative(e.path(), dir).string()] = slurp(e.path());
  return m;
}

int fans_at(const std::vector<std::vector<int>>& faces, const std::vector<int>& inc, int v) {
  // edge-connected fans among the faces `inc` around v
  std::vector<int> parent(inc.size());
  std::iota(parent.begin(), parent.end(), 0);
  std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
  for (std::size_t a = 0; a < inc.size(); ++a)
    for (std::size_t b = a + 1; b < inc.size(); ++b)
      for (int w : faces[inc[a]])
        if (w != v && std::count(faces[inc[b]].begin(), faces[inc[b]].end(), w)) parent[find(int(a))] = find(int(b));
  std::set<int> roots;
  for (std::size_t a = 0; a < inc.size(); ++a) roots.insert(find(int(a)));
  return int(roots.size());
}

class SynthTiny : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = temp_root();
    dir_ = root_ / "tiny-1";
    owt::SynthParams p;
    p.seed = 1;
    p.preset = "tiny";
    summary_ = owt::write_synth_inset(dir_.string(), p);
    truth_ = json::parse(slurp(dir_ / "truth/truth.json"));
    labels_ = json::parse(slurp(dir_ / "truth/labels.json"));
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static fs::path tile_obj(const std::string& name) { return dir_ / "production/Data" / name / (name + ".obj"); }
  static const json& colour_of(int surface) {
    if (surface == 0) return truth_["terrain"]["color"];
    return truth_["buildings"][surface / 1000 - 1]["faces"][surface % 1000]["color"];
  }
  static inline fs::path root_, dir_;
  static inline owt::SynthSummary summary_;
  static inline json truth_, labels_;
};

TEST_F(SynthTiny, ProductionLayoutAndMetadata) {
  std::string meta = slurp(dir_ / "production/metadata.xml");
  EXPECT_NE(meta.find("<ModelMetadata version=\"1\">"), std::string::npos);
  EXPECT_NE(meta.find("<SRS>EPSG:326"), std::string::npos);
  EXPECT_NE(meta.find("<SRSOrigin>"), std::string::npos);
  ASSERT_EQ(summary_.tiles, 4);
  ASSERT_EQ(truth_["production"]["tiles"].size(), 4u);
  for (const auto& t : truth_["production"]["tiles"]) {
    std::string name = t["name"];
    EXPECT_EQ(name.rfind("Tile_+00", 0), 0u);
    fs::path d = dir_ / "production/Data" / name;
    ASSERT_TRUE(fs::exists(d / (name + ".obj")));
    std::string mtl = slurp(d / (name + ".mtl"));
    EXPECT_NE(mtl.find("map_Kd " + name + "_0.jpg"), std::string::npos);
    owt::Image img = owt::read_image((d / (name + "_0.jpg")).string());
    EXPECT_LE(img.width, 1024);
    EXPECT_LE(img.height, 1024);
    EXPECT_GT(img.width, 100);
    std::string obj = slurp(d / (name + ".obj"));
    EXPECT_EQ(obj.rfind("mtllib " + name + ".mtl\n", 0), 0u);
    EXPECT_NE(obj.find("usemtl " + name + "_0\n"), std::string::npos);
  }
  EXPECT_EQ(truth_["format"], "owtbuild-eval-truth/1");
  for (const char* k : {"srs", "srs_origin", "domain", "tiling", "classes", "terrain", "buildings", "defects", "production"})
    EXPECT_TRUE(truth_.contains(k)) << k;
  EXPECT_TRUE(fs::exists(dir_ / "bare_earth.obj"));
  EXPECT_TRUE(fs::exists(dir_ / "truth/terrain.obj"));
  EXPECT_TRUE(fs::exists(dir_ / "truth/terrain_visible.obj"));
}

TEST_F(SynthTiny, FaceCountsWithinPresetBounds) {
  std::size_t total = 0;
  for (const auto& t : truth_["production"]["tiles"]) {
    Obj o = load_obj(tile_obj(t["name"]));
    EXPECT_EQ(o.f.size(), t["triangles"].get<std::size_t>());
    EXPECT_EQ(labels_["tiles"][&t - &truth_["production"]["tiles"][0]]["class"].size(), o.f.size());
    for (const auto& f : o.f) ASSERT_EQ(f.size(), 3u);
    total += o.f.size();
  }
  EXPECT_EQ(total, summary_.faces);
  EXPECT_EQ(truth_["production"]["total_triangles"].get<std::size_t>(), total);
  EXPECT_GT(total, 4000u);
  EXPECT_LT(total, 20000u);
  EXPECT_GE(summary_.buildings, 1);
}

TEST_F(SynthTiny, TruthSolidsClosedAndOutward) {
  ASSERT_FALSE(truth_["buildings"].empty());
  for (const auto& b : truth_["buildings"]) {
    Obj o = load_obj(dir_ / "truth" / b["mesh"].get<std::string>());
    ASSERT_EQ(o.f.size(), b["faces"].size());
    std::map<std::pair<int, int>, int> directed;
    double vol = 0;
    for (const auto& f : o.f) {
      for (std::size_t k = 0; k < f.size(); ++k) directed[{f[k], f[(k + 1) % f.size()]}]++;
      for (std::size_t k = 1; k + 1 < f.size(); ++k)
        vol += owt::dot(o.v[f[0]], owt::cross(o.v[f[k]], o.v[f[k + 1]])) / 6.0;
    }
    for (const auto& [e, n] : directed) {
      EXPECT_EQ(n, 1);
      EXPECT_EQ(directed.count({e.second, e.first}), 1u) << "edge used once";
    }
    EXPECT_GT(vol, 0);
    double h = b["height"], base = b["base_z"];
    EXPECT_GE(h, 2.8);
    EXPECT_LE(h, 15.0);
    double floor_area = 0;
    for (const auto& f : b["faces"]) {
      const auto& pl = f["plane"];
      Vec3 n{pl[0], pl[1], pl[2]};
      EXPECT_NEAR(owt::norm(n), 1.0, 1e-9);
      for (const auto& q : f["polygon"]) EXPECT_NEAR(owt::dot(n, Vec3{q[0], q[1], q[2]}) + pl[3].get<double>(), 0, 1e-6);
      if (f["type"] == "floor") {
        floor_area += f["area"].get<double>();
        EXPECT_LT(n.z, -0.999);
        for (const auto& q : f["polygon"]) EXPECT_NEAR(q[2].get<double>(), base, 1e-6);
      }
    }
    EXPECT_GT(vol, floor_area * 2.8);
    EXPECT_LE(vol, floor_area * h * (1 + 1e-5));
  }
}

TEST_F(SynthTiny, TruthFaceAreasMatchMeshes) {
  double footprints = 0;
  for (const auto& b : truth_["buildings"]) {
    Obj o = load_obj(dir_ / "truth" / b["mesh"].get<std::string>());
    double sum = 0;
    for (std::size_t k = 0; k < o.f.size(); ++k) {
      double a = 0;
      const auto& f = o.f[k];
      Vec3 nsum{0, 0, 0};
      for (std::size_t i = 1; i + 1 < f.size(); ++i) nsum += owt::triangle_area_vector(o.v[f[0]], o.v[f[i]], o.v[f[i + 1]]);
      a = 0.5 * owt::norm(nsum);
      EXPECT_NEAR(a, b["faces"][k]["area"].get<double>(), 1e-4 * (1 + a));
      sum += b["faces"][k]["area"].get<double>();
      if (b["faces"][k]["type"] == "floor") footprints += a;
    }
    EXPECT_NEAR(sum, obj_area(o), 1e-3);
  }
  // The visible terrain plus footprints covers the whole terrain.
  double terrain = obj_area(load_obj(dir_ / "truth/terrain.obj"));
  double visible = obj_area(load_obj(dir_ / "truth/terrain_visible.obj"));
  EXPECT_NEAR(visible + footprints, terrain, 0.003 * terrain);
  // Production surfaces (faces with centroid in the tile core, so overlaps count once) carry
  // the true areas: ground ~ visible terrain, each building face ~ its truth area.
  double T = truth_["tiling"]["tile_size"];
  std::map<int, double> area_by_surface;
  for (std::size_t t = 0; t < labels_["tiles"].size(); ++t) {
    const auto& lt = labels_["tiles"][t];
    Obj o = load_obj(tile_obj(lt["name"]));
    std::string name = lt["name"];
    int ix = std::stoi(name.substr(5, 4)), iy = std::stoi(name.substr(10, 4));
    for (std::size_t f = 0; f < o.f.size(); ++f) {
      int s = lt["surface"][f];
      if (s < 0) continue;
      Vec3 c = (o.v[o.f[f][0]] + o.v[o.f[f][1]] + o.v[o.f[f][2]]) / 3.0;
      if (c.x < ix * T || c.x >= (ix + 1) * T || c.y < iy * T || c.y >= (iy + 1) * T) continue;
      area_by_surface[s] += tri_area(o.v[o.f[f][0]], o.v[o.f[f][1]], o.v[o.f[f][2]]);
    }
  }
  EXPECT_NEAR(area_by_surface[0], visible, 0.01 * visible);
  for (const auto& b : truth_["buildings"])
    for (const auto& f : b["faces"]) {
      if (f["type"] == "floor") {
        EXPECT_EQ(area_by_surface.count(b["id"].get<int>() * 1000 + f["id"].get<int>()), 0u);
        continue;
      }
      double a = f["area"];
      EXPECT_NEAR(area_by_surface[b["id"].get<int>() * 1000 + f["id"].get<int>()], a, 0.05 * a + 0.6)
          << "building " << b["id"] << " face " << f["id"];
    }
}

TEST_F(SynthTiny, OverlapsCarryIndependentTriangulations) {
  const auto& tiles = truth_["production"]["tiles"];
  Obj a = load_obj(tile_obj("Tile_+000_+000")), b = load_obj(tile_obj("Tile_+001_+000"));
  double T = truth_["tiling"]["tile_size"], ov = truth_["tiling"]["overlap"];
  ASSERT_GT(ov, 0.5);
  (void)tiles;
  auto in_strip = [&](const Vec3& p) { return p.x > T - ov + 0.1 && p.x < T + ov - 0.1; };
  std::size_t fa = 0, fb = 0;
  for (const auto& f : a.f)
    if (in_strip((a.v[f[0]] + a.v[f[1]] + a.v[f[2]]) / 3.0)) ++fa;
  for (const auto& f : b.f)
    if (in_strip((b.v[f[0]] + b.v[f[1]] + b.v[f[2]]) / 3.0)) ++fb;
  EXPECT_GT(fa, 50u);
  EXPECT_GT(fb, 50u);
  // different sampling: few vertices of b's strip coincide with a vertex of a
  std::set<std::tuple<long, long>> av;
  for (const auto& p : a.v) av.insert({std::lround(p.x * 100), std::lround(p.y * 100)});
  std::size_t strip = 0, same = 0;
  for (const auto& p : b.v)
    if (in_strip(p)) {
      ++strip;
      same += av.count({std::lround(p.x * 100), std::lround(p.y * 100)});
    }
  EXPECT_GT(strip, 30u);
  EXPECT_LT(double(same), 0.2 * double(strip));
}

TEST_F(SynthTiny, FlippedFacesDetectableAgainstTruth) {
  std::size_t total = 0, faces = 0;
  for (std::size_t t = 0; t < labels_["tiles"].size(); ++t) {
    const auto& lt = labels_["tiles"][t];
    Obj o = load_obj(tile_obj(lt["name"]));
    std::set<std::size_t> detected;
    for (std::size_t f = 0; f < o.f.size(); ++f) {
      int s = lt["surface"][f];
      if (s < 0) continue;
      ++faces;
      Vec3 n = owt::triangle_area_vector(o.v[o.f[f][0]], o.v[o.f[f][1]], o.v[o.f[f][2]]);
      Vec3 truth_n{0, 0, 1};
      if (s > 0) {
        const auto& pl = truth_["buildings"][s / 1000 - 1]["faces"][s % 1000]["plane"];
        truth_n = {pl[0], pl[1], pl[2]};
      }
      if (owt::dot(n, truth_n) < 0) detected.insert(f);
    }
    std::set<std::size_t> planted(lt["flipped"].begin(), lt["flipped"].end());
    EXPECT_EQ(detected, planted) << lt["name"];
    EXPECT_EQ(planted.size(), truth_["production"]["tiles"][t]["flipped"].get<std::size_t>());
    total += planted.size();
  }
  EXPECT_EQ(total, summary_.flipped);
  EXPECT_NEAR(double(total) / double(faces), 0.01, 0.002);
}

TEST_F(SynthTiny, BowtiesAndHolesAsPlanted) {
  std::size_t bowties = 0;
  for (std::size_t t = 0; t < labels_["tiles"].size(); ++t) {
    const auto& lt = labels_["tiles"][t];
    const auto& tt = truth_["production"]["tiles"][t];
    Obj o = load_obj(tile_obj(lt["name"]));
    std::vector<std::vector<int>> faces;
    for (std::size_t f = 0; f < o.f.size(); ++f)
      if (lt["surface"][f].get<int>() >= 0) faces.push_back(o.f[f]);
    std::vector<std::vector<int>> inc(o.v.size());
    for (std::size_t f = 0; f < faces.size(); ++f)
      for (int v : faces[f]) inc[v].push_back(int(f));
    std::size_t nonmanifold = 0;
    for (std::size_t v = 0; v < o.v.size(); ++v)
      if (!inc[v].empty() && fans_at(faces, inc[v], int(v)) > 1) ++nonmanifold;
    EXPECT_EQ(nonmanifold, tt["bowties"].get<std::size_t>()) << lt["name"];
    bowties += nonmanifold;
    // boundary edges away from the tile border form one cluster per hole and per bowtie
    std::map<std::pair<int, int>, int> und;
    for (const auto& f : faces)
      for (int k = 0; k < 3; ++k) und[std::minmax(f[k], f[(k + 1) % 3])]++;
    const auto& ex = tt["extent"];
    auto inner = [&](const Vec3& p) {
      return p.x > ex[0].get<double>() + 1.5 && p.x < ex[2].get<double>() - 1.5 && p.y > ex[1].get<double>() + 1.5 &&
             p.y < ex[3].get<double>() - 1.5;
    };
    std::map<int, int> parent;
    std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
    for (const auto& [e, n] : und) {
      if (n != 1 || !inner(o.v[e.first]) || !inner(o.v[e.second])) continue;
      if (!parent.count(e.first)) parent[e.first] = e.first;
      if (!parent.count(e.second)) parent[e.second] = e.second;
      parent[find(e.first)] = find(e.second);
    }
    std::set<int> clusters;
    for (auto& [v, p] : parent) clusters.insert(find(v));
    EXPECT_EQ(clusters.size(), tt["holes"].get<std::size_t>() + tt["bowties"].get<std::size_t>()) << lt["name"];
    EXPECT_GT(tt["hole_faces"].get<std::size_t>(), 0u);
  }
  EXPECT_EQ(bowties, summary_.bowties);
  EXPECT_GE(summary_.bowties, 4u);
}

TEST_F(SynthTiny, FloatersAndSinkersAreExtraComponents) {
  std::vector<json> blobs;
  for (const auto& b : truth_["defects"]["floaters"]) blobs.push_back(b);
  for (const auto& b : truth_["defects"]["sinkers"]) blobs.push_back(b);
  ASSERT_EQ(blobs.size(), summary_.floaters + summary_.sinkers);
  ASSERT_GE(summary_.floaters, 2u);
  ASSERT_GE(summary_.sinkers, 1u);
  std::size_t found = 0;
  for (const auto& lt : labels_["tiles"]) {
    Obj o = load_obj(tile_obj(lt["name"]));
    std::vector<int> parent(o.v.size());
    std::iota(parent.begin(), parent.end(), 0);
    std::function<int(int)> find = [&](int x) { return parent[x] == x ? x : parent[x] = find(parent[x]); };
    std::vector<int> vclass(o.v.size(), -1);
    for (std::size_t f = 0; f < o.f.size(); ++f) {
      int cls = lt["class"][f];
      for (int v : o.f[f]) {
        if (vclass[v] >= 0) EXPECT_EQ(vclass[v] == 3, cls == 3) << "defect shares a vertex with the surface";
        vclass[v] = cls;
        parent[find(v)] = find(o.f[f][0]);
      }
    }
    std::map<int, std::vector<Vec3>> comps;
    for (std::size_t v = 0; v < o.v.size(); ++v)
      if (vclass[v] == 3) comps[find(int(v))].push_back(o.v[v]);
    std::size_t expected = 0;
    for (const auto& b : blobs)
      if (b["tile"] == lt["name"]) ++expected;
    EXPECT_EQ(comps.size(), expected) << lt["name"];
    for (const auto& [r, pts] : comps) {
      Vec3 c{0, 0, 0};
      for (const auto& p : pts) c += p / double(pts.size());
      bool matched = false;
      for (const auto& b : blobs) {
        Vec3 bc{b["center"][0], b["center"][1], b["center"][2]};
        if (b["tile"] == lt["name"] && owt::norm(bc - c) < 0.5 * b["radius"].get<double>() + 0.15) matched = true;
      }
      EXPECT_TRUE(matched);
      ++found;
    }
  }
  EXPECT_EQ(found, blobs.size());
}

/// Least-squares affine map (u, v) -> target (3 coefficients) from accumulated normal equations.
struct Affine {
  double m[3][3] = {}, r[2][3] = {};
  void add(double u, double v, double s, double t) {
    double x[3] = {u, v, 1};
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) m[i][j] += x[i] * x[j];
      r[0][i] += x[i] * s;
      r[1][i] += x[i] * t;
    }
  }
  static double det(const double a[3][3]) {
    return a[0][0] * (a[1][1] * a[2][2] - a[1][2] * a[2][1]) - a[0][1] * (a[1][0] * a[2][2] - a[1][2] * a[2][0]) +
           a[0][2] * (a[1][0] * a[2][1] - a[1][1] * a[2][0]);
  }
  std::array<double, 2> eval(double u, double v) const {
    double d = det(m), out[2];
    for (int k = 0; k < 2; ++k) {
      double c[3];
      for (int col = 0; col < 3; ++col) {
        double a[3][3];
        for (int i = 0; i < 3; ++i)
          for (int j = 0; j < 3; ++j) a[i][j] = j == col ? r[k][i] : m[i][j];
        c[col] = det(a) / d;
      }
      out[k] = c[0] * u + c[1] * v + c[2];
    }
    return {out[0], out[1]};
  }
};

TEST_F(SynthTiny, AtlasTexelsEqualTrueColour) {
  // Each chart is a planar (affine) map of its surface; fit it from the vertices (their noise
  // averages out), then compare texels inside faces with the true colour at the mapped point.
  owt::synth::Rng rng(7);
  std::vector<double> err_ground, err_building, err_shifted;
  for (const auto& lt : labels_["tiles"]) {
    std::string name = lt["name"];
    Obj o = load_obj(tile_obj(name));
    owt::Image img = owt::read_image((dir_ / "production/Data" / name / (name + "_0.jpg")).string());
    ASSERT_EQ(img.channels, 3);
    auto frame = [&](int s, Vec3& org, Vec3& U, Vec3& V) {
      const auto& fr = truth_["buildings"][s / 1000 - 1]["faces"][s % 1000]["frame"];
      org = {fr["origin"][0], fr["origin"][1], fr["origin"][2]};
      U = {fr["u"][0], fr["u"][1], fr["u"][2]};
      V = {fr["v"][0], fr["v"][1], fr["v"][2]};
    };
    std::map<int, Affine> fit;
    std::map<int, int> count;
    for (std::size_t f = 0; f < o.f.size(); ++f) {
      int s = lt["surface"][f];
      if (s < 0) continue;
      ASSERT_EQ(o.ft[f].size(), 3u);
      for (int k = 0; k < 3; ++k) {
        const Vec3& p = o.v[o.f[f][k]];
        const auto& t = o.vt[o.ft[f][k]];
        if (s == 0) {
          fit[s].add(t.u, t.v, p.x, p.y);
        } else {
          Vec3 org, U, V;
          frame(s, org, U, V);
          fit[s].add(t.u, t.v, owt::dot(p - org, U), owt::dot(p - org, V));
        }
        count[s]++;
      }
    }
    for (int k = 0; k < 1500; ++k) {
      std::size_t f = rng.next() % o.f.size();
      int s = lt["surface"][f];
      if (s < 0 || count[s] < 30) continue;
      const auto& FT = o.ft[f];
      double a = rng.uniform(), b = rng.uniform();
      if (a + b > 1) a = 1 - a, b = 1 - b;
      double u = o.vt[FT[0]].u + a * (o.vt[FT[1]].u - o.vt[FT[0]].u) + b * (o.vt[FT[2]].u - o.vt[FT[0]].u);
      double v = o.vt[FT[0]].v + a * (o.vt[FT[1]].v - o.vt[FT[0]].v) + b * (o.vt[FT[2]].v - o.vt[FT[0]].v);
      int tx = std::clamp(int(u * img.width), 0, img.width - 1), ty = std::clamp(int((1 - v) * img.height), 0, img.height - 1);
      // the texel centre, mapped back to the surface
      double uc = (tx + 0.5) / img.width, vc = 1 - (ty + 0.5) / img.height;
      auto m = fit[s].eval(uc, vc);
      Vec3 P;
      if (s == 0) {
        P = {m[0], m[1], 0};  // the ground colour depends on x, y only
      } else {
        Vec3 org, U, V;
        frame(s, org, U, V);
        P = org + U * m[0] + V * m[1];
      }
      auto c = owt::synth_true_colour(colour_of(s), P);
      const uint8_t* q = img.at(tx, ty);
      double e = (std::fabs(q[0] / 255.0 - c[0]) + std::fabs(q[1] / 255.0 - c[1]) + std::fabs(q[2] / 255.0 - c[2])) / 3;
      (s == 0 ? err_ground : err_building).push_back(e);
      if (s > 0 && tx + 5 < img.width) {  // control: the texel 5 to the right
        const uint8_t* q5 = img.at(tx + 5, ty);
        err_shifted.push_back((std::fabs(q5[0] / 255.0 - c[0]) + std::fabs(q5[1] / 255.0 - c[1]) + std::fabs(q5[2] / 255.0 - c[2])) / 3);
      }
    }
  }
  ASSERT_GT(err_ground.size(), 1000u);
  ASSERT_GT(err_building.size(), 200u);
  for (auto* v : {&err_ground, &err_building}) {
    std::sort(v->begin(), v->end());
    double median = (*v)[v->size() / 2], p80 = (*v)[v->size() * 8 / 10], p95 = (*v)[v->size() * 95 / 100];
    std::printf("texture error (%s): median %.4f p80 %.4f p95 %.4f n %zu\n", v == &err_ground ? "ground" : "building",
                median, p80, p95, v->size());
    // JPEG (4:2:0 chroma) blurs the 2 cm mortar joints of the bricks; grass is smooth.
    bool ground = v == &err_ground;
    EXPECT_LT(median, ground ? 0.01 : 0.03);
    EXPECT_LT(p80, ground ? 0.02 : 0.1);
    EXPECT_LT(p95, ground ? 0.04 : 0.2);
  }
  std::sort(err_shifted.begin(), err_shifted.end());
  double shifted_mean = std::accumulate(err_shifted.begin(), err_shifted.end(), 0.0) / double(err_shifted.size());
  double mean = std::accumulate(err_building.begin(), err_building.end(), 0.0) / double(err_building.size());
  std::printf("building texture error: mean %.4f, 5 texels off: mean %.4f\n", mean, shifted_mean);
  EXPECT_GT(shifted_mean, 1.5 * mean);
}

TEST_F(SynthTiny, TerrainBuildingsAndBareEarthConsistent) {
  owt::synth::Scene sc = owt::synth::make_scene(1, owt::synth::get_preset("tiny"));
  ASSERT_EQ(sc.buildings.size(), truth_["buildings"].size());
  for (const auto& b : sc.buildings)
    for (const auto& p : b.footprint) EXPECT_NEAR(sc.terrain.height(p[0], p[1]), b.base_z, 1e-9);
  // bare earth: the true ground plus a few cm of noise
  Obj be = load_obj(dir_ / "bare_earth.obj");
  double ss = 0, mx = 0;
  for (const auto& p : be.v) {
    double dz = p.z - sc.terrain.height(p.x, p.y);
    ss += dz * dz;
    mx = std::max(mx, std::fabs(dz));
  }
  double rms = std::sqrt(ss / double(be.v.size()));
  EXPECT_GT(rms, 0.01);
  EXPECT_LT(rms, 0.05);
  EXPECT_LT(mx, 0.1);
  // production ground vertices: vertex noise of about 1 cm
  const auto& lt = labels_["tiles"][0];
  Obj o = load_obj(tile_obj(lt["name"]));
  std::set<int> ground;
  for (std::size_t f = 0; f < o.f.size(); ++f)
    if (lt["class"][f] == 0)
      for (int v : o.f[f]) ground.insert(v);
  ss = 0;
  for (int v : ground) {
    double dz = o.v[v].z - sc.terrain.height(o.v[v].x, o.v[v].y);
    ss += dz * dz;
  }
  rms = std::sqrt(ss / double(ground.size()));
  EXPECT_GT(rms, 0.005);
  EXPECT_LT(rms, 0.02);
}

TEST(SynthDeterminism, SameSeedSameBytesOtherSeedDiffers) {
  fs::path root = temp_root() / "det";
  owt::SynthParams p;
  p.seed = 5;
  p.preset = "tiny";
  p.threads = 1;
  owt::write_synth_inset((root / "a").string(), p);
  p.threads = 2;
  owt::write_synth_inset((root / "b").string(), p);
  p.seed = 6;
  owt::write_synth_inset((root / "c").string(), p);
  auto a = all_files(root / "a"), b = all_files(root / "b"), c = all_files(root / "c");
  ASSERT_GT(a.size(), 15u);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [k, v] : a) {
    ASSERT_TRUE(b.count(k)) << k;
    EXPECT_TRUE(v == b[k]) << k << " differs between identical runs";
  }
  EXPECT_NE(a["truth/truth.json"], c["truth/truth.json"]);
  EXPECT_NE(a["production/Data/Tile_+000_+000/Tile_+000_+000.obj"], c["production/Data/Tile_+000_+000/Tile_+000_+000.obj"]);
  fs::remove_all(root);
}

TEST(SynthParamsTest, UnknownPresetWritesNothing) {
  fs::path dir = temp_root() / "bad";
  owt::SynthParams p;
  p.preset = "huge";
  EXPECT_THROW(owt::write_synth_inset(dir.string(), p), owt::UsageError);
  EXPECT_FALSE(fs::exists(dir));
}

TEST(SynthColour, JsonRoundTripAndUnknownFunction) {
  owt::synth::Scene sc = owt::synth::make_scene(3, owt::synth::get_preset("tiny"));
  ASSERT_FALSE(sc.buildings.empty());
  owt::synth::Rng rng(3);
  for (const auto& f : sc.buildings[0].faces) {
    json j = f.colour.to_json();
    for (int k = 0; k < 20; ++k) {
      Vec3 p = f.origin + f.u * rng.uniform(0, 5) + f.v * rng.uniform(0, 3);
      auto a = f.colour.eval(p);
      auto b = owt::synth_true_colour(json::parse(j.dump()), p);
      for (int c = 0; c < 3; ++c) EXPECT_NEAR(a[c], b[c], 1e-6);
    }
  }
  EXPECT_THROW(owt::synth_true_colour(json{{"fn", "wall"}, {"params", json::object()}}, Vec3{0, 0, 0}), owt::UsageError);
}

/// Squared-error accumulator of the "perfect bake" ceiling (8-bit scale, RGB).
struct Psnr {
  double se = 0;
  std::size_t n = 0;
  void add(const std::array<double, 3>& a, const std::array<double, 3>& b) {
    for (int k = 0; k < 3; ++k) se += (255 * (a[k] - b[k])) * (255 * (a[k] - b[k]));
    n += 3;
  }
  void add(const Psnr& o) {
    se += o.se;
    n += o.n;
  }
  double db() const { return n && se > 0 ? 10 * std::log10(255.0 * 255.0 * double(n) / se) : 99.0; }
};

/// PSNR of a perfect bake of one surface (a map (s, t) -> 3D point of a planar surface frame,
/// inside `poly` in (s, t)): texels of size `texel` on a grid of random phase, each the true
/// colour at its centre rounded to 8 bits, looked up bilinearly at `samples` uniform points
/// (the only texels needed are the 4 around each sample, so no image is built).
Psnr perfect_bake(const owt::synth::ColourFn& fn, const std::function<Vec3(double, double)>& at,
                  const std::vector<owt::synth::P2>& poly, double texel, std::size_t samples, owt::synth::Rng& rng) {
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
  for (const auto& q : poly) x0 = std::min(x0, q[0]), y0 = std::min(y0, q[1]), x1 = std::max(x1, q[0]), y1 = std::max(y1, q[1]);
  const double ps = rng.uniform(0, texel), pt = rng.uniform(0, texel);
  auto texel_colour = [&](int64_t i, int64_t j) {
    auto c = fn.eval(at(ps + (double(i) + 0.5) * texel, pt + (double(j) + 0.5) * texel));
    for (double& v : c) v = std::lround(std::clamp(v, 0.0, 1.0) * 255.0) / 255.0;
    return c;
  };
  Psnr out;
  for (std::size_t k = 0; k < samples * 20 && out.n < 3 * samples; ++k) {
    const double s = rng.uniform(x0, x1), t = rng.uniform(y0, y1);
    if (!owt::synth::point_in_polygon(poly, s, t)) continue;
    const double fx = (s - ps) / texel - 0.5, fy = (t - pt) / texel - 0.5;
    const int64_t i = int64_t(std::floor(fx)), j = int64_t(std::floor(fy));
    const double ax = fx - double(i), ay = fy - double(j);
    const auto c00 = texel_colour(i, j), c10 = texel_colour(i + 1, j), c01 = texel_colour(i, j + 1), c11 = texel_colour(i + 1, j + 1);
    std::array<double, 3> c;
    for (int q = 0; q < 3; ++q)
      c[q] = (1 - ay) * ((1 - ax) * c00[q] + ax * c10[q]) + ay * ((1 - ax) * c01[q] + ax * c11[q]);
    out.add(c, fn.eval(at(s, t)));
  }
  return out;
}

struct Ceiling {
  Psnr ground, wall, roof, building;
};

/// The perfect-bake ceiling of a scene: every wall and roof (samples ∝ area, floors are never
/// seen) and a 24 m square of ground around the domain centre (roads included when they cross it).
Ceiling scene_ceiling(const owt::synth::Scene& sc, double texel, double samples_per_m2, uint64_t seed) {
  owt::synth::Rng rng(seed);
  Ceiling c;
  for (const auto& b : sc.buildings)
    for (const auto& f : b.faces) {
      if (f.type == owt::synth::FaceType::floor) continue;
      std::vector<owt::synth::P2> poly;
      for (int v : f.loop) poly.push_back({owt::dot(b.verts[v] - f.origin, f.u), owt::dot(b.verts[v] - f.origin, f.v)});
      auto at = [&](double s, double t) { return f.origin + f.u * s + f.v * t; };
      const Psnr p = perfect_bake(f.colour, at, poly, texel, std::size_t(f.area * samples_per_m2) + 10, rng);
      (f.type == owt::synth::FaceType::wall ? c.wall : c.roof).add(p);
      c.building.add(p);
    }
  const double cx = 0.5 * sc.size_x, cy = 0.5 * sc.size_y;
  std::vector<owt::synth::P2> square{{cx - 12, cy - 12}, {cx + 12, cy - 12}, {cx + 12, cy + 12}, {cx - 12, cy + 12}};
  c.ground = perfect_bake(sc.ground_colour, [](double x, double y) { return Vec3{x, y, 0}; }, square, texel,
                          std::size_t(576 * samples_per_m2), rng);
  return c;
}

TEST(SynthQuality, PerfectBakeCeilingIsMeasurable) {
  // Issue 6: "a perfect bake of the true model at 2 cm texels scores 27-34 dB on these sharp
  // brick-and-window patterns". The synth patterns are calibrated to that (docs/synth.md).
  Psnr all;
  for (uint64_t seed : {1, 2, 3, 4}) {
    const auto sc = owt::synth::make_scene(seed, owt::synth::get_preset("easy"));
    const Ceiling c2 = scene_ceiling(sc, 0.02, 20, seed), c5 = scene_ceiling(sc, 0.05, 20, seed);
    std::printf("seed %llu perfect bake PSNR at 2 cm: walls %.1f roofs %.1f building %.1f ground %.1f dB; at 5 cm: building %.1f ground %.1f dB\n",
                static_cast<unsigned long long>(seed), c2.wall.db(), c2.roof.db(), c2.building.db(), c2.ground.db(),
                c5.building.db(), c5.ground.db());
    EXPECT_GE(c2.building.db(), 27.0) << seed;
    EXPECT_LE(c2.building.db(), 34.0) << seed;
    EXPECT_GE(c2.wall.db(), 25.0) << seed;
    EXPECT_GE(c2.roof.db(), 25.0) << seed;
    EXPECT_GE(c2.ground.db(), 27.0) << seed;
    // sharp, not blurred: coarser texels lose clearly
    EXPECT_LT(c5.building.db(), c2.building.db() - 3.0) << seed;
    all.add(c2.building);
  }
  std::printf("perfect bake PSNR at 2 cm over 4 easy scenes: %.1f dB\n", all.db());
}

TEST(SynthPresets, FaceBudgetsOfLargerPresets) {
  // white box: triangulate (without textures) a few tiles of each larger preset
  for (const char* name : {"easy", "hard", "bench"}) {
    auto preset = owt::synth::get_preset(name);
    auto sc = owt::synth::make_scene(11, preset);
    EXPECT_GE(int(sc.buildings.size()), preset.min_buildings);
    // one corner tile and one inner tile, extrapolated
    auto a = owt::synth::build_tile(sc, 0, 0);
    auto b = owt::synth::build_tile(sc, 1, 1);
    double est = 0.5 * double(a.tris.size() + b.tris.size()) * sc.num_tiles();
    if (std::string(name) == "bench") {
      EXPECT_GT(est, 7e5) << name;
      EXPECT_LT(est, 1.6e6) << name;
    } else {
      EXPECT_GT(est, 8e4) << name;
      EXPECT_LT(est, 2.6e5) << name;
    }
    for (const auto& bd : sc.buildings) {
      EXPECT_GE(bd.height, 2.8);
      EXPECT_LE(bd.height, 15.0 + 1e-9);
    }
  }
}

}  // namespace
