// End-to-end stage checks on real and bundled data: the remesh targets of issue 3 on the
// bundled sample inset (measured with eval against its truth and with diagnose), the real
// Helsinki crop remeshed to one manifold component, and `owtbuild run` writing its outputs.
#include <owt/diagnose.hpp>
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/mesh.hpp>
#include <owt/remesh.hpp>
#include <owt/error.hpp>
#include <owt/run.hpp>
#include <owt/texture.hpp>

#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace {
const std::string kSample = std::string(OWT_DATA_DIR) + "/samples/tiny-1";
const std::string kHelsinki = std::string(OWT_SHARED_DATA_DIR) + "/helsinki-sum-cc/tiny_test_c.ply";

// The sample remeshed once at the default voxel size, shared by the tests below.
const owt::TriangleSoup& sample_remeshed() {
  static const owt::TriangleSoup soup = [] {
    owt::Ingested in = owt::read_input(kSample + "/production");
    owt::RemeshParams p;  // defaults: 0.05 m voxel, plane-vote sign
    return owt::soup_from_mesh(owt::remesh(in.soup, p).mesh);
  }();
  return soup;
}
}  // namespace

TEST(PipelineRemesh, SampleInsetIsOneCleanManifoldSheet) {
  const owt::TriangleSoup& r = sample_remeshed();
  ASSERT_GT(r.num_faces(), 1000u);
  owt::MeshDiagnostics d = owt::inspect(r);
  EXPECT_EQ(d.components, 1u);
  EXPECT_EQ(d.nonmanifold_edges, 0u);
  EXPECT_EQ(d.nonmanifold_vertices, 0u);
  EXPECT_EQ(d.inconsistent_edges, 0u);
  EXPECT_EQ(d.self_intersecting_pairs, 0u);
  EXPECT_EQ(d.duplicate_faces, 0u);
}

TEST(PipelineRemesh, SampleInsetMeetsDistanceAndSingleSidednessTargets) {
  const double voxel = 0.05;
  const owt::TriangleSoup& r = sample_remeshed();
  // Truth: visible terrain + walls and roofs; cropped to the truth domain like `owtbuild eval`.
  fs::path tmp = fs::temp_directory_path() / ("owt_pipeline_" + std::to_string(::getpid()) + ".ply");
  owt::write_ply(tmp.string(), r);
  owt::EvalParams ep;
  ep.truth_dir = kSample;
  ep.what = "remesh";
  nlohmann::json j = owt::evaluate(tmp.string(), ep);
  fs::remove(tmp);
  const double ratio = j["area"]["ratio"].get<double>();
  EXPECT_GE(ratio, 0.95);
  EXPECT_LE(ratio, 1.10);  // a double-sided shell would score about 2
  EXPECT_LE(j["distance"]["both"]["rms"].get<double>(), 0.5 * voxel) << j["distance"].dump();
  EXPECT_LE(j["distance"]["both"]["p95"].get<double>(), voxel) << j["distance"].dump();
}

TEST(PipelineRemesh, HelsinkiCropBecomesOneManifoldComponent) {
  if (!fs::exists(kHelsinki)) GTEST_SKIP() << "shared data not present";
  owt::Ingested in = owt::read_input(kHelsinki);
  owt::RemeshResult res = owt::remesh(in.soup, owt::RemeshParams{});
  owt::TriangleSoup r = owt::soup_from_mesh(res.mesh);
  owt::MeshDiagnostics d = owt::inspect(r);
  EXPECT_EQ(d.components, 1u);
  EXPECT_EQ(d.nonmanifold_edges, 0u);
  EXPECT_EQ(d.nonmanifold_vertices, 0u);
  EXPECT_EQ(d.self_intersecting_pairs, 0u);
  // Single-sided: never more than the source area (the crop is one open sheet already). Known
  // limit (docs/status.md): about 16% of the source area, mostly ground pieces cut off from the
  // main sheet, is lost today (ratio measured 0.84); the lower bound guards against regressions.
  const double ratio = d.area_m2 / in.soup.area();
  EXPECT_GT(ratio, 0.80) << d.area_m2;
  EXPECT_LT(ratio, 1.10) << d.area_m2;
  // And it stays on the source surface.
  owt::DistanceParams dp;
  dp.samples_per_m2 = 20;
  owt::SymmetricDistance sd = owt::symmetric_distance(r, in.soup, dp);
  EXPECT_LT(sd.a_to_b.rms, 0.05);
}

TEST(PipelineCli, RunWritesRemeshedPlyAndReport) {
  fs::path out = fs::temp_directory_path() / ("owt_run_" + std::to_string(::getpid()));
  fs::remove_all(out);
  std::string cmd = std::string(OWT_BINARY) + " run " + kSample + "/production -o " + out.string() +
                    " --voxel 0.1 --texel 0.05 --bare-earth " + kSample + "/bare_earth.obj --quiet";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  owt::PlyMesh m = owt::read_ply((out / "remeshed.ply").string(), nullptr);
  EXPECT_GT(m.soup.num_faces(), 1000u);
  EXPECT_TRUE(owt::check_manifold(m.soup).manifold());
  std::ifstream rf(out / "report.json");
  nlohmann::json rep = nlohmann::json::parse(rf);
  std::vector<std::string> names;
  for (auto& s : rep["stages"]) {
    names.push_back(s["name"]);
    EXPECT_GE(s["seconds"].get<double>(), 0.0);
    EXPECT_GT(s["peak_memory_mb"].get<double>(), 0.0);
  }
  EXPECT_EQ(names, (std::vector<std::string>{"ingest", "diagnose", "remesh", "segment", "texture", "write", "plane_atlas", "lod"}));
  // segmented.ply: the same mesh with the three int face properties of the contract.
  owt::PlyMesh seg = owt::read_ply((out / "segmented.ply").string(), nullptr);
  ASSERT_EQ(seg.soup.num_faces(), m.soup.num_faces());
  std::vector<std::string> props;
  for (auto& p : seg.face_int_properties) props.push_back(p.first);
  EXPECT_EQ(props, (std::vector<std::string>{"label", "segment", "building"}));
  std::size_t building_faces = 0;
  for (int32_t l : seg.face_int_properties[0].second) building_faces += l == 1;
  EXPECT_GT(building_faces, 0u);
  EXPECT_GE(rep["stages"][3]["counts"]["buildings"].get<int>(), 1);
  // Textured outputs and one artist atlas per building.
  EXPECT_TRUE(fs::exists(out / "textured.obj"));
  EXPECT_TRUE(fs::exists(out / "textured.glb"));
  EXPECT_GE(rep["stages"][4]["counts"]["coverage"].get<double>(), 0.95);
  EXPECT_TRUE(fs::exists(out / "buildings/0/planes.png"));
  std::ifstream pj(out / "buildings/0/planes.json");
  nlohmann::json planes = nlohmann::json::parse(pj);
  EXPECT_GE(planes["planes"].size(), 4u);
  // The low-poly model of the sample's one building: a valid closed solid near the remeshed
  // surface, in OBJ and GLB, and in the CityJSON file.
  ASSERT_EQ(rep["buildings"].size(), 1u);
  EXPECT_EQ(rep["buildings"][0]["status"], "ok") << rep["buildings"][0].dump();
  EXPECT_LT(rep["buildings"][0]["distance_to_remeshed"]["rms"].get<double>(), 0.1);
  owt::TriangleSoup model = owt::read_obj((out / "buildings/0/model.obj").string(), nullptr);
  owt::MeshDiagnostics md = owt::inspect(model);
  EXPECT_TRUE(md.closed);
  EXPECT_EQ(md.self_intersecting_pairs, 0u);
  EXPECT_TRUE(fs::exists(out / "buildings/0/model.glb"));
  std::ifstream cj(out / "buildings.city.json");
  nlohmann::json city = nlohmann::json::parse(cj);
  EXPECT_EQ(city["version"], "2.0");
  EXPECT_EQ(city["CityObjects"].size(), 1u);
  // Issue-6 measures against the sample's truth: RMS <= 0.10 m, Hausdorff <= 0.35 m, polygons
  // <= 1.3 x true. Texture PSNR is far from the 25 dB target today (measured 17.2 dB at these
  // 5 cm texels): the bound below only guards against regressions (docs/status.md).
  owt::EvalParams ep;
  ep.truth_dir = kSample;
  ep.what = "lod";
  nlohmann::json ev = owt::evaluate(out.string(), ep);
  ASSERT_EQ(ev["buildings"].size(), 1u);
  const nlohmann::json& b = ev["buildings"][0];
  EXPECT_LE(b["distance"]["both"]["rms"].get<double>(), 0.10) << b.dump();
  EXPECT_LE(b["hausdorff"].get<double>(), 0.35) << b.dump();
  EXPECT_LE(b["polygons"].get<double>(), 1.3 * b["true_polygons"].get<double>()) << b.dump();
  ASSERT_TRUE(b.contains("texture") && b["texture"].is_object()) << b.dump();
  EXPECT_GE(b["texture"]["psnr_db"].get<double>(), 15.0) << b.dump();
  EXPECT_GE(b["texture"]["coverage"].get<double>(), 0.7) << b.dump();
  EXPECT_EQ(rep["stages"][2]["counts"]["faces"].get<std::size_t>(), m.soup.num_faces());
  EXPECT_EQ(rep["georeference"]["srs"], "EPSG:32633");
  for (auto& e : fs::directory_iterator(out))  // no staging left behind
    EXPECT_EQ(e.path().filename().string().find(".staging"), std::string::npos) << e.path();
  fs::remove_all(out);
}

// Issue 5 target on a synth inset: the remeshed sample retextured at the default 2 cm texel
// scores >= 30 dB PSNR against the true surface colour with >= 99 % coverage.
TEST(PipelineTexture, RemeshedSampleRetexturedMeetsPsnrAndCoverageTargets) {
  owt::Ingested in = owt::read_input(kSample + "/production");
  owt::RemeshParams rp;
  rp.voxel_size = 0.1;  // 0.1 m keeps the test short; the texel is the default 2 cm
  const owt::TriangleSoup remeshed = owt::soup_from_mesh(owt::remesh(in.soup, rp).mesh);
  owt::TextureParams tp;
  ASSERT_DOUBLE_EQ(tp.texel_size, 0.02);
  owt::TexturedMesh tm = owt::retexture(remeshed, owt::Source(in.soup), tp);
  const owt::Truth truth = owt::read_truth(kSample);
  const owt::TextureQuality q = owt::texture_quality(tm.soup, tm.pages, owt::true_coloured_surface(truth));
  EXPECT_GE(q.all.coverage, 0.99);
  EXPECT_GE(q.all.psnr, 30.0);
  EXPECT_GT(q.all.scored, 0.9 * q.all.samples);
  bool has_wall = false;
  for (const auto& [cls, st] : q.classes) {
    std::printf("retextured sample %s: %.1f dB, coverage %.4f, %zu samples\n", cls.c_str(), st.psnr, st.coverage, st.scored);
    has_wall = has_wall || (cls == "wall" && st.scored > 100);
  }
  EXPECT_TRUE(has_wall);  // the building's walls are in the measure, not only the easy ground
  std::printf("retextured sample: %.1f dB, coverage %.4f\n", q.all.psnr, q.all.coverage);
}

// The run composed in the library (no CLI): one Source, so one ray-caster (BVH) build over the
// input for the retextured patch, the plane atlas and every model bake; every output-affecting
// parameter in report.parameters; the outcome's counts as in the report.
TEST(PipelineRun, LibraryRunSharesOneSourceAndReportsEveryParameter) {
  owt_test::TempDir dir;
  owt::RunParams p;
  p.input = kSample + "/production";
  p.output_dir = (dir.path / "out").string();
  p.remesh.voxel_size = 0.1;
  p.remesh.band = owt::BandMethod::exact;
  p.remesh.max_memory_bytes = 8.0 * (1ull << 30);
  p.texture.texel_size = 0.05;
  p.bare_earth = kSample + "/bare_earth.obj";
  p.threads = 2;
  const owt::RunOutcome outcome = owt::run_pipeline(p);
  EXPECT_EQ(outcome.exit_code(), 0);
  ASSERT_EQ(outcome.buildings, 1u);
  EXPECT_EQ(outcome.ok, 1u);
  const nlohmann::json rep = outcome.report.to_json();
  EXPECT_EQ(rep["ray_caster_builds"].get<int>(), 1);
  EXPECT_EQ(rep["source_ray_caster_builds"].get<int>(), 1);
  const nlohmann::json& par = rep["parameters"];
  EXPECT_EQ(par["remesh"]["band"], "exact");
  EXPECT_DOUBLE_EQ(par["remesh"]["voxel"].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(par["remesh"]["max_memory_bytes"].get<double>(), 8.0 * (1ull << 30));
  EXPECT_DOUBLE_EQ(par["texture"]["texel"].get<double>(), 0.05);
  EXPECT_EQ(par["segment"]["bare_earth"], p.bare_earth);
  EXPECT_EQ(par["threads"], 2);
  // The file written is the report returned.
  std::ifstream rf(fs::path(p.output_dir) / "report.json");
  const nlohmann::json written = nlohmann::json::parse(rf);
  EXPECT_EQ(written["parameters"], par);
  EXPECT_EQ(written["buildings"].size(), outcome.buildings);
  EXPECT_TRUE(fs::exists(fs::path(p.output_dir) / "buildings/0/model.glb"));
}

TEST(PipelineRun, EmptyOutputFolderIsAUsageError) {
  owt::RunParams p;
  p.input = kSample + "/production";
  EXPECT_THROW(owt::run_pipeline(p), owt::UsageError);
}
