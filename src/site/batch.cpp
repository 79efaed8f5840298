// Batch over sites (owt/site.hpp): find productions, lock, plan, run what changed, merge,
// summarise (one line per site and batch.json).
#include <owt/site.hpp>

#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/log.hpp>
#include <owt/output.hpp>
#include <owt/report.hpp>

#include <unistd.h>

#include <algorithm>
#include <set>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <thread>

namespace owt {

namespace fs = std::filesystem;

namespace {

/// Depth-first over the folders below `p` in name order, following symbolic links; a folder
/// whose canonical path was already seen is not entered again (a second link to it, or a link
/// back up the tree), so the first path in name order names it.
void find_productions_below(const fs::path& p, int depth, std::set<fs::path>& seen,
                            std::vector<std::pair<std::string, std::string>>& out) {
  std::error_code ec;
  if (depth > 64 || !seen.insert(fs::weakly_canonical(p, ec)).second) return;
  if (depth > 0 && fs::exists(p / "metadata.xml", ec) && fs::is_directory(p / "Data", ec)) {
    std::string name = p.filename().string();
    if (name == "production" && p.has_parent_path()) name = p.parent_path().filename().string();
    out.push_back({name, p.string()});
    return;
  }
  std::vector<fs::path> children;
  for (fs::directory_iterator it(p, fs::directory_options::skip_permission_denied, ec), end; !ec && it != end;
       it.increment(ec))
    if (it->is_directory(ec)) children.push_back(it->path());
  std::sort(children.begin(), children.end());
  for (const fs::path& c : children) find_productions_below(c, depth + 1, seen, out);
}

}  // namespace

std::vector<std::pair<std::string, std::string>> find_productions(const std::string& root) {
  std::vector<std::pair<std::string, std::string>> out;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw UsageError("batch: " + root + " is not a folder");
  std::set<fs::path> seen;
  find_productions_below(fs::path(root), 0, seen, out);
  std::sort(out.begin(), out.end());
  return out;
}

const char* to_string(SiteStatus s) {
  switch (s) {
    case SiteStatus::done: return "done";
    case SiteStatus::skipped_locked: return "skipped_locked";
    case SiteStatus::failed: return "failed";
    case SiteStatus::unchanged: return "unchanged";
  }
  return "failed";
}

nlohmann::json BatchResult::to_json() const {
  nlohmann::json sites_j = nlohmann::json::array();
  for (const SiteSummary& s : sites)
    sites_j.push_back({{"site", s.site}, {"input", s.input}, {"output", s.out_dir}, {"status", to_string(s.status)},
                       {"tiles", s.tiles}, {"tiles_run", s.tiles_run}, {"tiles_skipped", s.tiles_skipped},
                       {"tiles_failed", s.tiles_failed}, {"buildings", s.buildings},
                       {"failed_buildings", s.failed_buildings}, {"seconds", s.seconds}, {"message", s.message},
                       {"slurm_array_job", s.slurm_array_job}, {"slurm_merge_job", s.slurm_merge_job}});
  return {{"format", "owtbuild-batch/1"}, {"version", owtbuild_version()}, {"exit_code", exit_code}, {"sites", sites_j}};
}

namespace {

std::string summary_line(const SiteSummary& s) {
  char buf[512];
  std::snprintf(buf, sizeof buf, "site %s: %s, %zu tiles (%zu run, %zu unchanged, %zu failed), %zu buildings (%zu failed), %.1f s%s%s",
                s.site.c_str(), to_string(s.status), s.tiles, s.tiles_run, s.tiles_skipped, s.tiles_failed, s.buildings,
                s.failed_buildings, s.seconds, s.message.empty() ? "" : ": ", s.message.c_str());
  return buf;
}

void process_site(const BatchParams& params, const std::string& name, const std::string& input, SiteSummary& s) {
  const fs::path site_dir = fs::path(params.out_root) / name;
  std::error_code ec;
  fs::create_directories(site_dir, ec);
  if (ec) throw UsageError("batch: cannot create " + site_dir.string() + ": " + ec.message());
  // Plan (the previous plan's per-file extents are reused for unchanged files).
  std::optional<SitePlan> previous;
  const fs::path plan_path = site_dir / "plan.json";
  if (fs::exists(plan_path, ec)) {
    try {
      previous = read_plan(plan_path.string());
    } catch (const InputError&) {
    }
  }
  PlanParams pp = params.plan;
  pp.previous = previous ? &*previous : nullptr;
  const SitePlan plan = make_plan(input, pp);
  if (!previous || previous->to_json() != plan.to_json()) write_plan(plan, site_dir.string());
  // Tiles of an older, larger plan are gone.
  for (const auto& e : fs::directory_iterator(site_dir / "tiles", ec)) {
    const std::string n = e.path().filename().string();
    const bool numeric = !n.empty() && std::all_of(n.begin(), n.end(), [](char c) { return c >= '0' && c <= '9'; });
    if ((numeric && std::stoul(n) >= plan.tiles.size()) || n.find(".owt-tmp") != std::string::npos) fs::remove_all(e.path(), ec);
  }
  s.tiles = plan.tiles.size();
  std::vector<int> todo;
  for (const PlanTile& t : plan.tiles)
    if (!tile_is_current(site_dir.string(), t.index, tile_manifest(plan, t.index, params.parameters))) todo.push_back(t.index);
  s.tiles_skipped = plan.tiles.size() - todo.size();
  const bool merged = fs::exists(site_dir / "report.json", ec);
  if (todo.empty() && merged) {
    s.status = SiteStatus::unchanged;
  } else if (params.scheduler == "slurm") {
    int merge_exit = 1;
    const std::vector<int> codes = run_tiles_slurm(params, site_dir.string(), plan.input, plan_path.string(), todo,
                                                   &s.slurm_array_job, &s.slurm_merge_job, &merge_exit);
    s.tiles_run = todo.size();
    for (int c : codes) s.tiles_failed += c != 0 ? 1 : 0;
    s.status = s.tiles_failed == 0 && merge_exit == 0 ? SiteStatus::done : SiteStatus::failed;
    if (merge_exit != 0) s.message = "merge did not finish";
  } else {
    // Local: as many tile processes as the memory budget allows, the cores shared among them.
    const double aoi = (plan.tile + 2 * plan.halo) * (plan.tile + 2 * plan.halo);
    const double per_tile = params.mem_per_tile > 0 ? params.mem_per_tile : tile_bytes_per_m2(plan.voxel) * aoi;
    const int cores = int(std::max(1u, std::thread::hardware_concurrency()));
    int parallel = params.parallel > 0
                       ? params.parallel
                       : std::clamp(int(std::floor(0.75 * physical_memory_bytes() / std::max(1.0, per_tile))), 1, cores);
    BatchParams bp = params;
    if (bp.threads <= 0 && parallel > 1) bp.threads = std::max(1, cores / parallel);
    const std::vector<int> codes = run_tiles_local(bp, plan.input, plan_path.string(), todo, parallel);
    s.tiles_run = todo.size();
    for (std::size_t i = 0; i < codes.size(); ++i)
      if (codes[i] != 0 && codes[i] != 3) {
        ++s.tiles_failed;
        log_warning("batch: site " + name + ": tile " + std::to_string(todo[i]) + " exited with " + std::to_string(codes[i]));
      }
    if (s.tiles_failed == 0) {
      merge_site(site_dir.string());
      s.status = SiteStatus::done;
    } else {
      s.status = SiteStatus::failed;
      s.message = "not merged: some tiles failed";
    }
  }
  if (fs::exists(site_dir / "report.json", ec)) {
    const nlohmann::json rep = nlohmann::json::parse(read_file_bytes((site_dir / "report.json").string()));
    if (rep.contains("counts")) {
      s.buildings = rep["counts"].value("buildings", std::size_t(0));
      s.failed_buildings = rep["counts"].value("failed", std::size_t(0));
    }
  }
}

}  // namespace

BatchResult run_batch(const BatchParams& params) {
  if (params.scheduler != "local" && params.scheduler != "slurm")
    throw UsageError("batch: --scheduler must be local or slurm");
  if (params.owtbuild.empty()) throw UsageError("batch: the owtbuild binary is unknown");
  std::error_code ec;
  fs::create_directories(params.out_root, ec);
  if (ec) throw UsageError("batch: cannot create " + params.out_root + ": " + ec.message());
  BatchResult result;
  for (const auto& [name, input] : find_productions(params.sites_root)) {
    SiteSummary s;
    s.site = name;
    s.input = input;
    s.out_dir = (fs::path(params.out_root) / name).string();
    const auto t0 = std::chrono::steady_clock::now();
    SiteLock lock((fs::path(params.out_root) / (name + ".lock")).string());
    if (!lock.held()) {
      s.status = SiteStatus::skipped_locked;
      s.message = "another batch holds " + name + ".lock";
    } else {
      try {
        process_site(params, name, input, s);
      } catch (const std::exception& e) {
        s.status = SiteStatus::failed;
        s.message = e.what();
      }
    }
    s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    log_info(summary_line(s));
    result.sites.push_back(s);
  }
  for (const SiteSummary& s : result.sites) {
    if (s.status == SiteStatus::failed && s.tiles_failed == 0) result.exit_code = 1;
    else if ((s.tiles_failed > 0 || s.failed_buildings > 0) && result.exit_code == 0) result.exit_code = 3;
  }
  write_json_file((fs::path(params.out_root) / "batch.json").string(), result.to_json());
  return result;
}

}  // namespace owt
