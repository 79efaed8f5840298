// Real data against a hand-made reference (owt/reference.hpp): the matching on footprints with
// known answers, the reader's refusals, and the Chongqing capture against data/real/chongqing.
#include <owt/distance.hpp>
#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/remesh.hpp>
#include <owt/segment.hpp>
#include <owt/simplify.hpp>
#include <owt/reference.hpp>
#include <owt/run.hpp>

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <iostream>
#include <string>
#include <vector>

#include "test_support.hpp"

namespace {

using owt::ReferenceBuilding;
using owt::ReferenceMatch;
using owt::TriangleSoup;
using owt::Vec3;

// The library run of a real capture cropped to `aoi` at a 0.1 m voxel on 2 threads, as
// docs/real-data.md runs the samples, into `out`.
owt::RunParams real_crop_run(const std::string& input, const std::string& out, const std::array<double, 4>& aoi) {
  owt::RunParams p;
  p.input = input;
  p.output_dir = out;
  p.ingest.aoi = aoi;
  p.remesh.voxel_size = 0.1;
  p.threads = 2;
  return p;
}

// A real sample in ../shared/data and its hand-made reference in data/real/.
struct RealSample {
  std::string scene, reference;
};
RealSample chongqing() {
  return {std::string(OWT_SHARED_DATA_DIR) + "/real-chongqing-3dtiles/Scene",
          std::string(OWT_DATA_DIR) + "/real/chongqing/reference.geojson"};
}
RealSample maptaphut() {
  return {std::string(OWT_SHARED_DATA_DIR) + "/real-maptaphut-3mx/Scene/Production_1.3mx",
          std::string(OWT_DATA_DIR) + "/real/maptaphut/reference.geojson"};
}

// real_crop_run of `sample` cropped to `aoi` into `out`, scored against its reference.
nlohmann::json crop_against_reference(const RealSample& sample, const std::string& out, const std::array<double, 4>& aoi) {
  owt::run_pipeline(real_crop_run(sample.scene, out, aoi));
  return owt::evaluate_against_reference(out, sample.reference);
}

// The reference buildings of an evaluation, by their id.
std::map<std::string, nlohmann::json> buildings_by_id(const nlohmann::json& evaluation) {
  std::map<std::string, nlohmann::json> by_id;
  for (const auto& b : evaluation["buildings"]) by_id[b["id"].get<std::string>()] = b;
  return by_id;
}

// A flat square roof [x0, x1] x [y0, y1] at height z as two triangles of instance b.
void add_roof(TriangleSoup& s, std::vector<int32_t>& building, int b, double x0, double y0, double x1, double y1,
              double z = 5) {
  const uint32_t o = uint32_t(s.positions.size());
  s.positions.push_back({x0, y0, z});
  s.positions.push_back({x1, y0, z});
  s.positions.push_back({x1, y1, z});
  s.positions.push_back({x0, y1, z});
  s.triangles.push_back({o, o + 1, o + 2});
  s.triangles.push_back({o, o + 2, o + 3});
  building.push_back(b);
  building.push_back(b);
}

ReferenceBuilding square(const std::string& id, double x0, double y0, double x1, double y1) {
  ReferenceBuilding r;
  r.id = id;
  r.footprint = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  return r;
}

}  // namespace

// Five reference squares of 10 x 10 m and six instances: one found, two merged into one
// instance, one split between two, one touched by a 20 % sliver only (missed), and an instance
// where the reference has nothing. A vertical wall face adds no footprint.
TEST(Reference, FootprintMatchingOnKnownScenes) {
  TriangleSoup s;
  std::vector<int32_t> b;
  add_roof(s, b, 0, 0, 0, 10, 10);
  {  // a wall of instance 0 along x = 10: projects to a line
    const uint32_t o = uint32_t(s.positions.size());
    s.positions.push_back({10, 0, 0});
    s.positions.push_back({10, 10, 0});
    s.positions.push_back({10, 10, 5});
    s.triangles.push_back({o, o + 1, o + 2});
    b.push_back(0);
  }
  add_roof(s, b, 1, 20, 0, 42, 10);
  add_roof(s, b, 2, 50, 0, 54.5, 10);  // 45 % each: neither finds it alone
  add_roof(s, b, 3, 55.5, 0, 60, 10);
  add_roof(s, b, 4, 70, 0, 72, 10);
  add_roof(s, b, 5, 100, 0, 110, 10);
  s.triangles.push_back({0, 1, 2});  // a ground face (no instance)
  b.push_back(-1);
  const std::vector<ReferenceBuilding> ref = {square("found", 0, 0, 10, 10), square("left", 20, 0, 30, 10),
                                              square("right", 32, 0, 42, 10), square("split", 50, 0, 60, 10),
                                              square("missed", 70, 0, 80, 10)};
  owt::ReferenceMatchParams p;
  const auto cells = owt::instance_footprints(s, b, p.cell);
  ASSERT_EQ(cells.size(), 6u);
  EXPECT_NEAR(double(cells[0].size()) * p.cell * p.cell, 100.0, 1.0);  // the wall adds nothing
  const owt::ReferenceComparison c = owt::compare_with_reference(ref, cells, p);
  ASSERT_EQ(c.buildings.size(), 5u);
  EXPECT_EQ(c.buildings[0].match, ReferenceMatch::found);
  EXPECT_EQ(c.buildings[0].instance, 0);
  EXPECT_NEAR(c.buildings[0].area, 100.0, 1.0);
  EXPECT_NEAR(c.buildings[0].best_share, 1.0, 0.01);
  EXPECT_EQ(c.buildings[1].match, ReferenceMatch::merged);
  EXPECT_EQ(c.buildings[2].match, ReferenceMatch::merged);
  EXPECT_EQ(c.buildings[1].instance, 1);
  EXPECT_EQ(c.buildings[3].match, ReferenceMatch::split);
  EXPECT_EQ(c.buildings[3].instances, (std::vector<int>{2, 3}));
  EXPECT_EQ(c.buildings[4].match, ReferenceMatch::missed);
  EXPECT_EQ(c.buildings[4].instances, (std::vector<int>{4}));
  EXPECT_NEAR(c.buildings[4].best_share, 0.2, 0.03);
  ASSERT_EQ(c.instances.size(), 6u);
  for (int i = 0; i < 5; ++i) EXPECT_TRUE(c.instances[std::size_t(i)].in_reference) << i;
  EXPECT_FALSE(c.instances[5].in_reference);
  EXPECT_NEAR(c.instances[1].inside_share, 200.0 / 220.0, 0.02);  // the 2 m gap between "left" and "right"

  owt::ReferenceMatchParams bad;
  bad.found_share = 0;
  EXPECT_THROW(owt::compare_with_reference(ref, cells, bad), owt::UsageError);
}

TEST(Reference, BadReferenceFilesAreRefusedNamingTheFile) {
  owt_test::TempDir dir;
  const std::string poly = R"({"type":"Polygon","coordinates":[[[0,0],[1,0],[1,1],[0,0]]]})";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"not json", "the reference is {"},
      {"no features", R"({"type":"FeatureCollection","features":[]})"},
      {"not a collection", R"({"type":"Feature"})"},
      {"a numeric type", R"({"type":5,"features":[]})"},
      {"a numeric geometry type",
       R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"a"},"geometry":{"type":1,"coordinates":[]}}]})"},
      {"no id", R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{},"geometry":)" + poly + "}]}"},
      {"two ids",
       R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"a"},"geometry":)" + poly +
           R"(},{"type":"Feature","properties":{"id":"a"},"geometry":)" + poly + "}]}"},
      {"two points",
       R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"a"},"geometry":{"type":"Polygon","coordinates":[[[0,0],[1,0],[0,0]]]}}]})"},
      {"a point geometry",
       R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"a"},"geometry":{"type":"Point","coordinates":[0,0]}}]})"},
      {"a string coordinate",
       R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"a"},"geometry":{"type":"Polygon","coordinates":[[[0,0],["x",0],[1,1]]]}}]})"},
      {"whole not a bool",
       R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"a","whole":"yes"},"geometry":)" + poly + "}]}"}};
  for (const auto& [what, text] : cases) {
    const std::string path = dir.write(what + ".geojson", text);
    try {
      owt::read_reference(path);
      ADD_FAILURE() << what << ": accepted";
    } catch (const owt::InputError& e) {
      EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << what << ": " << e.what();
    }
  }
  const std::string good = dir.write(
      "good.geojson",
      R"({"type":"FeatureCollection","features":[{"type":"Feature","properties":{"id":"a","roof":"flat","whole":false},"geometry":)" +
          poly + "}]}");
  const auto ref = owt::read_reference(good);
  ASSERT_EQ(ref.size(), 1u);
  EXPECT_EQ(ref[0].footprint.size(), 3u);  // the closing point dropped
  EXPECT_FALSE(ref[0].whole);
  EXPECT_EQ(ref[0].roof, "flat");
}

// The Chongqing capture (Cesium 3D Tiles) cropped to the hand-made reference's buildings E, F
// and G (data/real/chongqing/reference.geojson, drawn on a top view of the capture), through the
// library run at a 0.1 m voxel. Measured: F found (one instance covering 55 % of it: its east
// side is under tree crowns), ok, roof-driven, source faces -> model RMS 0.07 m; E (a small shed
// in a walled yard) and G (a 3 x 6 m blue roof) missed; no instance outside the reference.
TEST(Reference, ChongqingCropAgainstTheHandMadeReference) {
  const RealSample sample = chongqing();
  if (!std::filesystem::exists(sample.scene)) GTEST_SKIP() << "shared data not present: " << sample.scene;
  owt_test::TempDir dir;
  const nlohmann::json j = crop_against_reference(sample, (dir.path / "out").string(), {50, 25, 86, 58});
  const nlohmann::json& s = j["summary"];
  EXPECT_EQ(s["reference_buildings"], 3);  // E, F, G lie in the crop; the other six are outside it
  EXPECT_EQ(s["outside_the_run"].size(), 6u);
  EXPECT_TRUE(s["instances_not_in_reference"].empty()) << s.dump();
  bool seen_f = false;
  for (const auto& b : j["buildings"]) {
    if (b["id"] != "F") continue;
    seen_f = true;
    EXPECT_EQ(b["match"], "found") << b.dump();
    EXPECT_EQ(b.value("status", std::string()), "ok") << b.dump();
    ASSERT_TRUE(b.contains("source_to_model")) << b.dump();
    EXPECT_LE(b["source_to_model"]["rms"].get<double>(), 0.15);
  }
  EXPECT_TRUE(seen_f);
}

// A 25 × 25 m crop of the Maptaphut 3MX capture (0.5–1 m facets) remeshed at the default voxel:
// with PlaneFit::nearest_points the dense remesh lies on the capture's facets, with the centroid
// fit centimetres off them (docs/remesh.md, "Plane fit"), and the simplification keeps that
// difference as faces.
TEST(Reference, MaptaphutRemeshFollowsTheCaptureWithNearestPointPlanes) {
  const RealSample sample = maptaphut();
  if (!std::filesystem::exists(sample.scene)) GTEST_SKIP() << "shared data not present: " << sample.scene;
  owt::IngestParams ip;
  ip.aoi = std::array<double, 4>{-150, 230, -125, 255};
  ip.check_textures = false;
  const TriangleSoup capture = owt::read_input(sample.scene, ip).soup;
  ASSERT_GT(capture.num_faces(), 3000u);
  struct Result {
    owt::DistanceStats to_capture;
    std::size_t simplified_faces = 0;
  };
  auto run = [&](owt::PlaneFit fit) {
    owt::RemeshParams rp;
    rp.plane_fit = fit;
    rp.halfedge_mesh = false;
    rp.threads = 2;
    const owt::RemeshResult r = owt::remesh(capture, rp);
    std::vector<Vec3> inner;  // samples away from the crop's edge
    for (const Vec3& p : owt::sample_surface(r.soup, 40000, 1))
      if (p.x > -147 && p.x < -128 && p.y > 233 && p.y < 252) inner.push_back(p);
    EXPECT_GT(inner.size(), 20000u);
    Result out;
    out.to_capture = owt::distance_stats(owt::nearest_distances(capture, inner));
    owt::SimplifyParams sp;
    sp.threads = 2;
    out.simplified_faces = owt::simplify(r.soup, sp).faces_after;
    std::cout << "[reference] Maptaphut crop, " << owt::to_string(fit) << ": " << r.faces << " dense faces, to the capture median "
              << out.to_capture.median << " p90 " << out.to_capture.p90 << " m; " << out.simplified_faces
              << " simplified faces\n";
    return out;
  };
  const Result nearest = run(owt::PlaneFit::nearest_points);
  const Result centroids = run(owt::PlaneFit::centroids);
  EXPECT_LE(nearest.to_capture.median, 0.001);  // measured 0.1 mm
  EXPECT_LE(nearest.to_capture.p90, 0.006);     // measured 2.6 mm
  EXPECT_GT(centroids.to_capture.p90, 3 * nearest.to_capture.p90);
  EXPECT_LT(double(nearest.simplified_faces), 0.6 * double(centroids.simplified_faces));
}

// The Maptaphut north-west block through the library run at a 0.1 m voxel, against the
// hand-made reference: the blue hall (a curved vault with annexes) and the two adjoining white
// halls get roof-driven models. Both failed to a prism while two partition vertices at one
// place gave two corners there (a roof polygon with a zero-length edge that did not
// triangulate; a wall edge used by three polygons): corners are now welded by position. The
// white halls, one instance through their shared eave, are split at the valley between their
// gables (SegmentParams::split_min_roof_area): each is found on its own.
TEST(Reference, MaptaphutBlockHallsGetRoofDrivenModels) {
  const RealSample sample = maptaphut();
  if (!std::filesystem::exists(sample.scene)) GTEST_SKIP() << "shared data not present: " << sample.scene;
  owt_test::TempDir dir;
  std::map<std::string, nlohmann::json> by_id =
      buildings_by_id(crop_against_reference(sample, (dir.path / "out").string(), {-168, 205, -100, 278}));
  for (const char* id : {"blue-hall", "white-hall-north", "white-hall-south"}) {
    ASSERT_TRUE(by_id.count(id)) << id;
    const nlohmann::json& b = by_id[id];
    EXPECT_NE(b["match"], "missed") << b.dump();
    EXPECT_EQ(b.value("status", std::string()), "ok") << b.dump();
    ASSERT_TRUE(b.contains("source_to_model")) << b.dump();
    EXPECT_LE(b["source_to_model"]["rms"].get<double>(), 0.5) << b.dump();
  }
  EXPECT_EQ(by_id["white-hall-north"]["match"], "found") << by_id["white-hall-north"].dump();
  EXPECT_EQ(by_id["white-hall-south"]["match"], "found") << by_id["white-hall-south"].dump();
  EXPECT_NE(by_id["white-hall-north"]["instance"], by_id["white-hall-south"]["instance"]);
  // The sheds of 20-45 m²: their flat roofs bend at the rounded eaves, which the curvature
  // clutter test took for tree patches until small flat roofs were exempt
  // (SegmentParams::clutter_flat_roof_share); the red shed against the south hall is split
  // from it at the step between their roofs.
  for (const char* id : {"blue-shed-east", "blue-shed-west", "red-shed-southwest", "red-shed-south"}) {
    ASSERT_TRUE(by_id.count(id)) << id;
    const nlohmann::json& b = by_id[id];
    EXPECT_EQ(b["match"], "found") << b.dump();
    EXPECT_EQ(b.value("status", std::string()), "ok") << b.dump();
  }
  std::size_t whole = 0, whole_ok = 0;
  for (const auto& [id, b] : by_id) {
    if (!b.value("whole", false)) continue;
    ++whole;
    whole_ok += b["match"] == "found" && b.value("status", std::string()) == "ok";
  }
  EXPECT_EQ(whole, 10u);
  EXPECT_GE(whole_ok, 7u);
}

// The courtyard of the Chongqing capture: four gabled wings (A at the capture's north edge, B
// across the north end, C and D west and east) whose roofs meet at valleys and whose walls
// touch. Without the attached-building split they were one instance (one model of 120
// polygons, "merged" against the reference); split at the valleys and steps between their roof
// units, each wing is found on its own and gets a roof-driven model.
TEST(Reference, ChongqingCourtyardWingsAreSeparateBuildings) {
  const RealSample sample = chongqing();
  if (!std::filesystem::exists(sample.scene)) GTEST_SKIP() << "shared data not present: " << sample.scene;
  owt_test::TempDir dir;
  const std::string out = (dir.path / "out").string();
  const nlohmann::json j = crop_against_reference(sample, out, {28, 52, 75, 106});
  std::map<std::string, nlohmann::json> by_id = buildings_by_id(j);
  std::set<int> instances;
  for (const char* id : {"A", "B", "C", "D"}) {
    ASSERT_TRUE(by_id.count(id)) << id << " " << j.dump();
    const nlohmann::json& b = by_id[id];
    EXPECT_EQ(b["match"], "found") << b.dump();
    if (b["match"] != "found") continue;
    instances.insert(b["instance"].get<int>());
    // In the crop some wings' instances reach its edge (the slopes and retaining walls they
    // stand on): `partial` is then right; in the whole capture B, C and D are `ok`.
    const std::string status = b.value("status", std::string());
    EXPECT_TRUE(status == "ok" || status == "partial") << b.dump();
    EXPECT_EQ(b.value("method", std::string()), "roof_driven") << b.dump();
    EXPECT_LE(b["source_to_model"]["rms"].get<double>(), 0.7) << b.dump();
  }
  EXPECT_EQ(instances.size(), 4u);
  // D's roof overhangs its walls by 0.5-0.9 m: its footprint edges move in to the walls the
  // capture saw (LodParams::wall_snap). Measured in this crop: model -> source median 0.20 m
  // (0.33 m with the walls at the eave line).
  ASSERT_TRUE(by_id["D"].contains("model_to_source")) << by_id["D"].dump();
  EXPECT_LE(by_id["D"]["model_to_source"]["median"].get<double>(), 0.25) << by_id["D"].dump();
  // A's ridge runs at the height of a 0.4 m jog of its outline; the jog's line must not drop
  // the ridge from the partition (one roof plane over both slopes: p90 0.46 m). Measured 0.08 m.
  EXPECT_LE(by_id["A"]["source_to_model"]["p90"].get<double>(), 0.2) << by_id["A"].dump();
  // No model overlaps its neighbour: the downward (ground) faces of the models, rasterised on a
  // 0.2 m grid, cover no cell twice (beyond a cell's worth of rounding along shared walls).
  constexpr double kCell = 0.2;
  std::map<std::pair<int, int>, int> cover;
  std::size_t models = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::path(out) / "buildings")) {
    const auto obj = entry.path() / "model.obj";
    if (!std::filesystem::exists(obj)) continue;
    ++models;
    owt::ObjParseOptions no_textures;
    no_textures.check_textures = false;
    const TriangleSoup m = owt::read_obj(obj.string(), nullptr, no_textures);
    std::set<std::pair<int, int>> cells;
    for (std::size_t f = 0; f < m.num_faces(); ++f) {
      const Vec3 a = m.corner(f, 0), b = m.corner(f, 1), c = m.corner(f, 2);
      if (owt::normalized(owt::triangle_area_vector(a, b, c)).z > -0.9) continue;
      const auto side = [](const Vec3& u, const Vec3& v, double x, double y) {
        return (v.x - u.x) * (y - u.y) - (v.y - u.y) * (x - u.x);
      };
      for (int i = int(std::floor(std::min({a.x, b.x, c.x}) / kCell)); i * kCell <= std::max({a.x, b.x, c.x}); ++i)
        for (int j = int(std::floor(std::min({a.y, b.y, c.y}) / kCell)); j * kCell <= std::max({a.y, b.y, c.y}); ++j) {
          const double x = (i + 0.5) * kCell, y = (j + 0.5) * kCell;
          const double s0 = side(a, b, x, y), s1 = side(b, c, x, y), s2 = side(c, a, x, y);
          if ((s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0)) cells.insert({i, j});
        }
    }
    for (const auto& q : cells) ++cover[q];
  }
  EXPECT_GE(models, 4u);
  EXPECT_GT(double(cover.size()) * kCell * kCell, 400.0);  // the wings' footprints alone are ~530 m²
  double overlap = 0;
  for (const auto& [q, n] : cover) overlap += n > 1 ? kCell * kCell : 0;
  EXPECT_LT(overlap, 1.0) << "m² covered by two models";
  std::cout << "[reference] courtyard crop: " << models << " models, " << double(cover.size()) * kCell * kCell
            << " m² of footprint, " << overlap << " m² under two\n";
}

// The tree crowns at the west edge of the Chongqing capture (around (-3, 88) and (0, 94) in its
// local frame): their sides and sloped tops pass every geometric instance rule, and the run
// made a building of them (a prism) until the vegetation rule, which reads the photo colour
// under the faces: measured 42-96 % plant green there, against 0-4 % on the capture's buildings.
TEST(Reference, ChongqingTreeCrownsAreVegetationNotBuildings) {
  const std::string scene = chongqing().scene;
  if (!std::filesystem::exists(scene)) GTEST_SKIP() << "shared data not present: " << scene;
  owt_test::TempDir dir;
  auto crop = [&](double share, const std::string& name) {
    owt::RunParams p = real_crop_run(scene, (dir.path / name).string(), {-12, 75, 15, 105});
    p.segment.vegetation_max_share = share;
    return owt::run_pipeline(p);
  };
  const owt::RunOutcome without = crop(1.0, "without");
  EXPECT_GE(without.buildings, 1u);
  const owt::RunOutcome with = crop(owt::SegmentParams{}.vegetation_max_share, "with");
  EXPECT_EQ(with.buildings, 0u);
  bool counted = false;
  for (const auto& st : with.report.stages)
    if (st.name == "segment") counted = st.counts.value("vegetation", 0) == int(without.buildings);
  EXPECT_TRUE(counted);
}

// The white halls of the Maptaphut north-west block (3MX), remeshed at 0.1 m and simplified as
// `run` does, against the hand-made reference (data/real/maptaphut/reference.geojson). On the
// simplified surface the halls' roofs and walls are separate segmented pieces: the underside of
// their eaves is small curved patches that the clutter test drops. Bridged across at most
// SegmentParams::building_gap (1 m) of such surface they are found (as one instance: the two
// halls adjoin); with the gap 0 they were missed (the block's run before the bridge).
TEST(Reference, MaptaphutHallsAreFoundAcrossTheirEaveGaps) {
  const auto [scene, reference] = maptaphut();
  if (!std::filesystem::exists(scene)) GTEST_SKIP() << "shared data not present: " << scene;
  owt::IngestParams ip;
  ip.aoi = std::array<double, 4>{-168, 205, -100, 278};  // the block, as docs/real-data.md runs it
  ip.threads = 2;
  owt::RemeshParams rp;
  rp.voxel_size = 0.1;
  rp.threads = 2;
  owt::SimplifyParams smp;
  smp.voxel_size = rp.voxel_size;
  smp.threads = 2;
  const TriangleSoup mesh =
      owt::soup_from_mesh(owt::simplify(owt::remesh(owt::read_input(scene, ip).soup, rp).mesh, smp).mesh);
  const std::vector<ReferenceBuilding> ref = owt::read_reference(reference);
  const auto share_of = [&](const owt::ReferenceComparison& c, const std::string& id) {
    for (std::size_t r = 0; r < ref.size(); ++r)
      if (ref[r].id == id) return c.buildings[r];
    ADD_FAILURE() << "no " << id << " in the reference";
    return owt::ReferenceBuildingMatch{};
  };
  for (double gap : {1.0, 0.0}) {
    owt::SegmentParams sp;
    sp.threads = 2;
    sp.building_gap = gap;
    const owt::Segmentation seg = owt::segment_mesh(mesh, nullptr, sp);
    const owt::ReferenceComparison c =
        owt::compare_with_reference(ref, owt::instance_footprints(mesh, seg.building, 0.25));
    for (const char* id : {"white-hall-north", "white-hall-south"}) {
      const owt::ReferenceBuildingMatch m = share_of(c, id);
      if (gap > 0) {
        EXPECT_GE(m.best_share, 0.8) << id;
        EXPECT_TRUE(m.match == ReferenceMatch::found || m.match == ReferenceMatch::merged) << id;
      } else {  // measured: missed (share 0); printed, not asserted: a better simplification may close the gap
        std::cout << "[reference] " << id << " without the bridge: " << owt::to_string(m.match) << ", share "
                  << m.best_share << "\n";
      }
    }
  }
}
