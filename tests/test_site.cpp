// Whole capture sites (owt/site.hpp): plan ownership, tiles + merge against one run, ground
// borders, batch resume / lock / kill-and-restart, and a real one-node Slurm when available.
#include <owt/io.hpp>
#include <owt/run.hpp>
#include <owt/site.hpp>
#include <owt/synth.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <thread>

#include "test_support.hpp"

namespace fs = std::filesystem;

namespace {

std::string temp_dir(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("owt_site_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p.string();
}

/// A 60 x 60 m site: buildings on the 20 m grid nodes (20, 20), (40, 20), (20, 40), (40, 40);
/// with 40 m processing tiles three of them straddle a tile border.
const std::string& site60() {
  static const std::string dir = [] {
    const std::string d = temp_dir("site60");
    owt::SynthParams sp;
    sp.seed = 5;
    sp.preset = "site";
    sp.size = 60;
    owt::write_synth_inset(d, sp);
    return d;
  }();
  return dir;
}

owt::RunParams coarse_params() {
  owt::RunParams p;
  p.remesh.voxel_size = 0.2;
  p.texture.texel_size = 0.1;
  p.threads = 2;
  return p;
}

nlohmann::json read_json(const std::string& path) { return nlohmann::json::parse(owt::read_file_bytes(path)); }

/// Per CityJSON building: its vertices in real coordinates.
std::vector<std::vector<owt::Vec3>> city_buildings(const std::string& path) {
  const nlohmann::json c = read_json(path);
  const auto& tr = c["transform"];
  std::vector<owt::Vec3> verts;
  for (const auto& v : c["vertices"])
    verts.push_back({v[0].get<double>() * tr["scale"][0].get<double>() + tr["translate"][0].get<double>(),
                     v[1].get<double>() * tr["scale"][1].get<double>() + tr["translate"][1].get<double>(),
                     v[2].get<double>() * tr["scale"][2].get<double>() + tr["translate"][2].get<double>()});
  std::vector<std::vector<owt::Vec3>> out;
  for (const auto& [key, obj] : c["CityObjects"].items()) {
    std::vector<owt::Vec3> pts;
    std::function<void(const nlohmann::json&)> walk = [&](const nlohmann::json& j) {
      if (j.is_array())
        for (const auto& e : j) walk(e);
      else if (j.is_number_integer())
        pts.push_back(verts.at(std::size_t(j.get<long long>())));
    };
    for (const auto& g : obj["geometry"]) walk(g["boundaries"]);
    out.push_back(pts);
  }
  return out;
}

owt::Vec3 mean(const std::vector<owt::Vec3>& v) {
  owt::Vec3 m{0, 0, 0};
  for (const owt::Vec3& p : v) m += p;
  return v.empty() ? m : m / double(v.size());
}

/// Distances from each point of `a` to the nearest point of `b` and back: {max, rms}.
std::array<double, 2> vertex_set_distance(const std::vector<owt::Vec3>& a, const std::vector<owt::Vec3>& b) {
  double worst = 0, sum2 = 0;
  std::size_t n = 0;
  auto one = [&](const std::vector<owt::Vec3>& x, const std::vector<owt::Vec3>& y) {
    for (const owt::Vec3& p : x) {
      double best = INFINITY;
      for (const owt::Vec3& q : y) best = std::min(best, owt::norm(p - q));
      worst = std::max(worst, best);
      sum2 += best * best;
      ++n;
    }
  };
  one(a, b);
  one(b, a);
  return {worst, n ? std::sqrt(sum2 / double(n)) : 0.0};
}

std::string slurp(const fs::path& p) { return owt::read_file_bytes(p.string()); }

/// Every regular file below `dir` (relative path -> bytes), skipping reports (timings).
std::map<std::string, std::string> building_files(const fs::path& dir) {
  std::map<std::string, std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir / "buildings"))
    if (e.is_regular_file()) out[fs::relative(e.path(), dir).string()] = slurp(e.path());
  out["buildings.city.json"] = slurp(dir / "buildings.city.json");
  return out;
}

}  // namespace

TEST(SitePlan, EveryBuildingInExactlyOneTile) {
  owt::PlanParams pp;
  pp.tile = 40;
  pp.halo = 10;
  const owt::SitePlan plan = owt::make_plan(site60() + "/production", pp);
  ASSERT_EQ(plan.tiles.size(), 4u);
  const nlohmann::json truth = read_json(site60() + "/truth/truth.json");
  ASSERT_EQ(truth["buildings"].size(), 4u);
  int across = 0;
  for (const auto& b : truth["buildings"]) {
    double xmin = INFINITY, xmax = -INFINITY, ymin = INFINITY, ymax = -INFINITY;
    for (const auto& f : b["faces"])
      for (const auto& p : f["polygon"]) {
        xmin = std::min(xmin, p[0].get<double>()), xmax = std::max(xmax, p[0].get<double>());
        ymin = std::min(ymin, p[1].get<double>()), ymax = std::max(ymax, p[1].get<double>());
      }
    const double cx = 0.5 * (xmin + xmax), cy = 0.5 * (ymin + ymax);
    int owners = 0, touching = 0;
    for (const owt::PlanTile& t : plan.tiles) {
      owners += owt::rect_owns(t.own, cx, cy) ? 1 : 0;
      touching += (xmax > t.own[0] && xmin < t.own[2] && ymax > t.own[1] && ymin < t.own[3]) ? 1 : 0;
      // The halo holds the whole building of every tile that owns it.
      if (owt::rect_owns(t.own, cx, cy)) {
        EXPECT_GT(xmin, t.aoi[0]);
        EXPECT_LT(xmax, t.aoi[2]);
      }
    }
    EXPECT_EQ(owners, 1);
    across += touching > 1 ? 1 : 0;
  }
  EXPECT_GE(across, 2) << "the site preset puts buildings across tile borders";
  // The plan reads back equal.
  const std::string dir = temp_dir("plan_rw");
  const owt::SitePlan back = owt::read_plan(owt::write_plan(plan, dir));
  EXPECT_EQ(back.to_json(), plan.to_json());
}

// Without --tile the plan takes the largest multiple of 10 m whose AOI (tile + 2 halo) fits the
// memory budget by tile_bytes_per_m2. The model stays above what tile processes measured at
// the default voxel (docs/sites.md: 0.48 MB per m² of AOI at most, a 120 m site's 80 x 80 m
// AOI at 3.08 GB) with a margin of at least 25 %, and at 4 GB with a 20 m halo it gives 30 m
// tiles (a 70 x 70 m AOI).
TEST(SitePlan, TileSideFollowsTheMemoryBudget) {
  const double per_m2 = owt::tile_bytes_per_m2(0.05);
  EXPECT_GE(per_m2, 1.25 * 3.08e9 / (80.0 * 80.0));
  owt::PlanParams pp;
  pp.halo = 20;
  pp.voxel = 0.05;
  pp.memory_budget = 4e9;
  const owt::SitePlan plan = owt::make_plan(site60() + "/production", pp);
  const double aoi = plan.tile + 2 * pp.halo, larger = aoi + 10;
  EXPECT_LE(aoi * aoi * per_m2, pp.memory_budget);
  EXPECT_GT(larger * larger * per_m2, pp.memory_budget);
  EXPECT_EQ(plan.tile, 30);
  // Half the budget: smaller tiles, still within it.
  pp.memory_budget = 2e9;
  const owt::SitePlan small = owt::make_plan(site60() + "/production", pp);
  EXPECT_LT(small.tile, plan.tile);
  EXPECT_LE(std::pow(small.tile + 2 * pp.halo, 2) * per_m2, pp.memory_budget);
}

TEST(SitePlan, ClipToRectMeetsExactlyAlongTheEdge) {
  // Two triangles crossing x = 1; clipped left and right they cover the same border segment.
  owt::TriangleSoup s;
  s.positions = {{0, 0, 0}, {2, 0, 1}, {2, 2, 2}, {0, 2, 1}};
  s.triangles = {{0, 1, 2}, {0, 2, 3}};
  std::size_t cut = 0;
  const owt::TriangleSoup l = owt::clip_soup_to_rect(s, {0, 0, 1, 2}, &cut);
  const owt::TriangleSoup r = owt::clip_soup_to_rect(s, {1, 0, 2, 2});
  EXPECT_EQ(cut, 2u);
  EXPECT_NEAR(l.area() + r.area(), s.area(), 1e-12);
  for (const owt::Vec3& p : l.positions) EXPECT_LE(p.x, 1.0);
  for (const owt::Vec3& p : r.positions) EXPECT_GE(p.x, 1.0);
}

TEST(SiteRun, TilesAndMergeGiveTheBuildingsOfOneRun) {
  const std::string work = temp_dir("tiles_vs_one");
  // The tiling is compared on the dense remeshed surface. The simplification itself is local
  // (Simplify.ACropIsSimplifiedLikeTheWholeAwayFromItsEdge), but a tile's dense remesh differs
  // from the whole's by float noise (vertices relative to a crop-dependent centre, up to 2.4 mm),
  // which the greedy collapse order amplifies past the 1 cm asked here (docs/sites.md "Limits").
  const auto tile_params = [] {
    owt::RunParams p = coarse_params();
    p.simplify_enabled = false;
    return p;
  };
  owt::RunParams one = tile_params();
  one.input = site60() + "/production";
  one.output_dir = work + "/one";
  const owt::RunOutcome whole = owt::run_pipeline(one);

  owt::PlanParams pp;
  pp.tile = 40;
  pp.halo = 10;
  const owt::SitePlan plan = owt::make_plan(one.input, pp);
  const std::string site = work + "/site";
  owt::write_plan(plan, site);
  for (const owt::PlanTile& t : plan.tiles) owt::run_plan_tile(tile_params(), plan, t.index, site);
  const owt::MergeResult m = owt::merge_site(site);

  // Same buildings: count equal, every model matched one to one within 1 cm.
  EXPECT_EQ(m.buildings, whole.buildings);
  const auto a = city_buildings(one.output_dir + "/buildings.city.json");
  const auto b = city_buildings(site + "/buildings.city.json");
  ASSERT_EQ(a.size(), b.size());
  ASSERT_GE(a.size(), 3u);
  std::vector<int> used(b.size(), 0);
  for (const auto& ma : a) {
    std::size_t best = 0;
    double bd = INFINITY;
    for (std::size_t j = 0; j < b.size(); ++j) {
      const double d = owt::norm(mean(ma) - mean(b[j]));
      if (d < bd) bd = d, best = j;
    }
    ++used[best];
    // Corners within 1 cm RMS; single corners may move a little more, where the ground seam
    // height (from the bare earth estimated over a different extent) differs.
    const auto d = vertex_set_distance(ma, b[best]);
    EXPECT_LE(d[1], 0.01);
    EXPECT_LE(d[0], 0.02);
    RecordProperty("model_max_corner_distance_m", std::to_string(d[0]));
  }
  for (int u : used) EXPECT_EQ(u, 1) << "a building lost or duplicated at a border";
  // Site ids are 0..n-1 and each has its folder.
  for (std::size_t id = 0; id < m.buildings; ++id) EXPECT_TRUE(fs::exists(site + "/buildings/" + std::to_string(id) + "/model.glb"));

  // Ground: every piece inside its square; across the border x = 40 between tiles 0 and 1 the
  // cut edges cover the same stretch (no gap, no overlap) at nearly the same height.
  std::vector<owt::TriangleSoup> pieces;
  for (const owt::PlanTile& t : plan.tiles) {
    pieces.push_back(owt::read_obj(site + "/ground/" + std::to_string(t.index) + "/ground.obj", nullptr));
    for (const owt::Vec3& p : pieces.back().positions) {
      EXPECT_GE(p.x, t.own[0]);
      EXPECT_LE(p.x, t.own[2]);
      EXPECT_GE(p.y, t.own[1]);
      EXPECT_LE(p.y, t.own[3]);
    }
  }
  int left = -1, right = -1;
  for (const owt::PlanTile& t : plan.tiles) {
    if (t.ix == 0 && t.iy == 0) left = t.index;
    if (t.ix == 1 && t.iy == 0) right = t.index;
  }
  ASSERT_GE(left, 0);
  ASSERT_GE(right, 0);
  const double X = plan.tiles[std::size_t(left)].own[2];
  // Edges lying on x = X, as (y0, y1, z0, z1).
  auto border = [&](const owt::TriangleSoup& s) {
    std::vector<std::array<double, 4>> e;
    for (std::size_t f = 0; f < s.num_faces(); ++f)
      for (int k = 0; k < 3; ++k) {
        const owt::Vec3 p = s.corner(f, k), q = s.corner(f, (k + 1) % 3);
        if (p.x == X && q.x == X) e.push_back({std::min(p.y, q.y), std::max(p.y, q.y), p.y < q.y ? p.z : q.z, p.y < q.y ? q.z : p.z});
      }
    return e;
  };
  const auto el = border(pieces[std::size_t(left)]), er = border(pieces[std::size_t(right)]);
  ASSERT_FALSE(el.empty());
  ASSERT_FALSE(er.empty());
  double len_l = 0, len_r = 0;
  for (const auto& e : el) len_l += e[1] - e[0];
  for (const auto& e : er) len_r += e[1] - e[0];
  EXPECT_NEAR(len_l, len_r, 0.05 * std::max(len_l, len_r)) << "border coverage differs: a gap on one side";
  double worst_dz = 0;
  for (const auto& e : el) {
    const double y = 0.5 * (e[0] + e[1]), z = 0.5 * (e[2] + e[3]);
    for (const auto& g : er)
      if (y >= g[0] && y <= g[1] && g[1] > g[0]) {
        const double zr = g[2] + (g[3] - g[2]) * (y - g[0]) / (g[1] - g[0]);
        worst_dz = std::max(worst_dz, std::abs(zr - z));
      }
  }
  EXPECT_LT(worst_dz, 0.2) << "height step across the tile border";
  RecordProperty("border_max_dz_m", std::to_string(worst_dz));
}

namespace {

/// Two small sites below one root.
std::string two_sites() {
  static const std::string root = [] {
    const std::string r = temp_dir("sites_root");
    for (int i = 0; i < 2; ++i) {
      owt::SynthParams sp;
      sp.seed = uint64_t(11 + i);
      sp.preset = "site";
      sp.size = 40;
      owt::write_synth_inset(r + "/site" + std::to_string(i), sp);
    }
    return r;
  }();
  return root;
}

owt::BatchParams batch_params(const std::string& out, const std::string& scheduler = "local") {
  owt::BatchParams bp;
  bp.sites_root = two_sites();
  bp.out_root = out;
  bp.scheduler = scheduler;
  bp.owtbuild = OWT_BINARY;
  bp.plan.tile = 40;  // one tile per 40 m site: keeps the batch tests short
  bp.plan.halo = 10;
  bp.plan.voxel = 0.2;
  bp.run_flags = {"--voxel", "0.2", "--texel", "0.1"};
  owt::RunParams rp = coarse_params();
  bp.parameters = owt::run_parameters_json(rp);
  bp.threads = 1;
  bp.parallel = 2;
  bp.poll_seconds = 0.5;
  return bp;
}

}  // namespace

TEST(SiteBatch, RerunDoesNoWorkAndLockedSiteIsSkipped) {
  const std::string out = temp_dir("batch_rerun");
  const owt::BatchResult first = owt::run_batch(batch_params(out));
  ASSERT_EQ(first.sites.size(), 2u);
  for (const owt::SiteSummary& s : first.sites) {
    EXPECT_EQ(s.status, owt::SiteStatus::done) << s.message;
    EXPECT_EQ(s.tiles_run, s.tiles);
    EXPECT_GE(s.buildings, 1u);
  }
  EXPECT_EQ(first.exit_code, 0);
  ASSERT_TRUE(fs::exists(out + "/batch.json"));
  for (const nlohmann::json& site : read_json(out + "/batch.json")["sites"]) EXPECT_EQ(site["status"], "done");
  const owt::BatchResult second = owt::run_batch(batch_params(out));
  for (const owt::SiteSummary& s : second.sites) {
    EXPECT_EQ(s.status, owt::SiteStatus::unchanged);
    EXPECT_EQ(s.tiles_run, 0u);
  }
  // A held lock: that site is skipped and says so.
  {
    owt::SiteLock held(out + "/site0.lock");
    ASSERT_TRUE(held.held());
    const owt::BatchResult third = owt::run_batch(batch_params(out));
    EXPECT_EQ(third.sites[0].status, owt::SiteStatus::skipped_locked);
    EXPECT_EQ(third.sites[1].status, owt::SiteStatus::unchanged);
    EXPECT_EQ(third.exit_code, 0);
  }
  // A changed parameter redoes the tiles.
  owt::BatchParams changed = batch_params(out);
  changed.run_flags = {"--voxel", "0.2", "--texel", "0.12"};
  owt::RunParams rp = coarse_params();
  rp.texture.texel_size = 0.12;
  changed.parameters = owt::run_parameters_json(rp);
  const owt::BatchResult fourth = owt::run_batch(changed);
  for (const owt::SiteSummary& s : fourth.sites) EXPECT_EQ(s.tiles_run, s.tiles);
}

TEST(SiteBatch, KillAndRestartGivesTheSameOutputs) {
  const std::string ref = temp_dir("batch_ref"), out = temp_dir("batch_killed");
  ASSERT_EQ(owt::run_batch(batch_params(ref)).exit_code, 0);
  // Start the same batch through the CLI and kill it while its first tile is being written.
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    ::setpgid(0, 0);
    ::execl(OWT_BINARY, OWT_BINARY, "batch", two_sites().c_str(), "-o", out.c_str(), "--tile", "40", "--halo", "10",
            "--voxel", "0.2", "--texel", "0.1", "--threads", "1", "--parallel", "2", "--quiet", (char*)nullptr);
    ::_exit(127);
  }
  ::setpgid(pid, pid);
  const auto t0 = std::chrono::steady_clock::now();
  bool seen = false;
  while (!seen && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(60)) {
    std::error_code ec;
    // A tile in progress: its output folder's staging (or the renamed .owt-tmp folder) exists.
    for (const auto& e : fs::directory_iterator(out + "/site0/tiles", ec))
      seen = seen || e.path().filename().string().find(".owt-") != std::string::npos;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  ::kill(-pid, SIGKILL);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_TRUE(seen);
  const owt::BatchResult again = owt::run_batch(batch_params(out));
  ASSERT_EQ(again.exit_code, 0);
  for (const std::string site : {"site0", "site1"})
    EXPECT_EQ(building_files(fs::path(out) / site), building_files(fs::path(ref) / site)) << site;
}

TEST(SiteSlurm, OneNodeClusterGivesTheLocalOutputs) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to start slurmctld/slurmd/munged";
  const char* script = OWT_SOURCE_DIR "/scripts/slurm_test_cluster.sh";
  if (std::system("command -v sbatch >/dev/null 2>&1 && command -v slurmctld >/dev/null 2>&1 && command -v munged >/dev/null 2>&1") != 0)
    GTEST_SKIP() << "Slurm is not installed (apt-get install slurm-wlm munge)";
  const std::string tmp = temp_dir("slurm_cluster");
  const std::string start = std::string("bash ") + script + " start " + tmp + " > " + tmp + "/start.log 2>&1";
  if (std::system(start.c_str()) != 0) GTEST_SKIP() << "the one-node cluster did not start: see " << tmp << "/start.log";
  ::setenv("SLURM_CONF", (tmp + "/slurm.conf").c_str(), 1);
  const std::string ref = temp_dir("slurm_ref"), out = temp_dir("slurm_out");
  owt::BatchResult local = owt::run_batch(batch_params(ref));
  owt::BatchParams sp = batch_params(out, "slurm");
  sp.mem_per_tile = 1.5 * 1024 * 1024 * 1024;  // two tiles at once on the one node
  owt::BatchResult slurm = owt::run_batch(sp);
  std::system((std::string("bash ") + script + " stop " + tmp + " >/dev/null 2>&1").c_str());
  ASSERT_EQ(local.exit_code, 0);
  ASSERT_EQ(slurm.exit_code, 0) << slurm.to_json().dump();
  for (const owt::SiteSummary& s : slurm.sites) EXPECT_FALSE(s.slurm_array_job.empty());
  for (const std::string site : {"site0", "site1"})
    EXPECT_EQ(building_files(fs::path(out) / site), building_files(fs::path(ref) / site)) << site;
}

// Sites linked into the batch root: a symbolic link to a production is found (under the link's
// name), a second link to the same production and a link back up the tree are not entered again.
TEST(SiteBatch, LinkedProductionsAreFoundOnceAndLoopsEnd) {
  owt_test::TempDir dir;
  const fs::path store = dir.path / "store" / "capture_a";
  fs::create_directories(store / "Data");
  std::ofstream(store / "metadata.xml") << "<ModelMetadata/>";
  fs::create_directories(dir.path / "root" / "sub");
  fs::create_directory_symlink(store, dir.path / "root" / "linked_a");
  fs::create_directory_symlink(store, dir.path / "root" / "sub" / "again_a");
  fs::create_directory_symlink(dir.path / "root", dir.path / "root" / "sub" / "loop");
  const auto found = owt::find_productions((dir.path / "root").string());
  ASSERT_EQ(found.size(), 1u);
  EXPECT_EQ(found[0].first, "linked_a");
}

// A ContextCapture export as Cesium 3D Tiles (metadata.xml, Data/Tile_*/ holding b3dm and
// tileset JSON, no OBJ) is planned as one mesh from its whole extent; it was refused with "no
// vertices to plan". The real Chongqing capture: about 102 x 102 m, so 3 x 3 tiles of 60 m.
TEST(SitePlan, ThreeDTilesProductionIsPlannedAsOneMesh) {
  const std::string scene = std::string(OWT_SHARED_DATA_DIR) + "/real-chongqing-3dtiles/Scene";
  if (!fs::exists(scene)) GTEST_SKIP() << "shared data not present: " << scene;
  owt::PlanParams pp;
  pp.tile = 60;
  pp.halo = 15;
  const owt::SitePlan plan = owt::make_plan(scene, pp);
  EXPECT_EQ(plan.kind, "mesh");
  EXPECT_EQ(plan.tiles.size(), 9u);
  EXPECT_NEAR(plan.bbox[2] - plan.bbox[0], 102.5, 1.0);
  EXPECT_NEAR(plan.bbox[3] - plan.bbox[1], 102.5, 1.0);
  ASSERT_EQ(plan.files.size(), 1u);
}
