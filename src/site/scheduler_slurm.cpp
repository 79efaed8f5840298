// Slurm scheduler (owt/site.hpp): one job array per site running the same tile command as the
// local path, and a merge job after it (afterok), through sbatch / squeue / scancel.
#include <owt/site.hpp>

#include <owt/error.hpp>
#include <owt/log.hpp>
#include <owt/output.hpp>

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sys/stat.h>

namespace owt {

namespace fs = std::filesystem;

namespace {

/// Single-quoted for sh.
std::string sh_quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return q + "'";
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  return s;
}

void write_script(const fs::path& path, const std::string& body) {
  write_atomically(path.string(), [&](const std::string& tmp) {
    std::ofstream o(tmp, std::ios::binary);
    o << "#!/bin/sh\n" << body;
    if (!o) throw std::runtime_error(tmp + ": cannot write");
  });
  ::chmod(path.c_str(), 0755);
}

/// Job id from `sbatch --parsable` ("123" or "123;cluster").
std::string submit(std::vector<std::string> argv) {
  std::string out;
  const int rc = run_process(argv, &out);
  if (rc != 0) throw UsageError("batch: sbatch failed (exit " + std::to_string(rc) + "): " + trim(out));
  out = trim(out);
  const auto semi = out.find(';');
  if (semi != std::string::npos) out = out.substr(0, semi);
  if (out.empty()) throw UsageError("batch: sbatch printed no job id");
  return out;
}

/// True while squeue still lists the job (or any task of an array).
bool in_queue(const std::string& job) {
  std::string out;
  const int rc = run_process({"squeue", "-h", "-j", job, "-o", "%i %T %r"}, &out);
  return rc == 0 && !trim(out).empty();
}

std::string queue_reason(const std::string& job) {
  std::string out;
  run_process({"squeue", "-h", "-j", job, "-o", "%r"}, &out);
  return trim(out);
}

}  // namespace

std::vector<int> run_tiles_slurm(const BatchParams& params, const std::string& site_dir, const std::string& input,
                                 const std::string& plan_path, const std::vector<int>& todo, std::string* array_job,
                                 std::string* merge_job, int* merge_exit) {
  const fs::path sdir = fs::path(site_dir) / "slurm";
  std::error_code ec;
  fs::create_directories(sdir, ec);
  std::vector<int> codes(todo.size(), 1);
  std::string array_id;
  if (!todo.empty()) {
    // The array task runs exactly the local tile command, with the task id as the tile.
    std::string cmd;
    for (const std::string& a : tile_command(params, input, plan_path, ""))
      cmd += (cmd.empty() ? "" : " ") + (a == "$SLURM_ARRAY_TASK_ID" ? std::string("\"$SLURM_ARRAY_TASK_ID\"") : sh_quote(a));
    write_script(sdir / "tile.sh", "exec " + cmd + "\n");
    std::string list;
    for (int k : todo) list += (list.empty() ? "" : ",") + std::to_string(k);
    std::vector<std::string> argv = {"sbatch", "--parsable", "--array=" + list, "--job-name=owt-tiles",
                                     "--output=" + (sdir / "tile-%a.log").string()};
    if (!params.partition.empty()) argv.push_back("--partition=" + params.partition);
    if (params.mem_per_tile > 0)
      argv.push_back("--mem=" + std::to_string((long long)std::ceil(params.mem_per_tile / (1024.0 * 1024.0))));
    if (params.threads > 0) argv.push_back("--cpus-per-task=" + std::to_string(params.threads));
    argv.push_back((sdir / "tile.sh").string());
    array_id = submit(argv);
  }
  write_script(sdir / "merge.sh", "exec " + sh_quote(params.owtbuild) + " merge " + sh_quote(site_dir) + " --quiet\n");
  std::vector<std::string> margv = {"sbatch", "--parsable", "--job-name=owt-merge",
                                    "--output=" + (sdir / "merge.log").string()};
  if (!array_id.empty()) margv.push_back("--dependency=afterok:" + array_id);
  if (!params.partition.empty()) margv.push_back("--partition=" + params.partition);
  margv.push_back("--mem=2000");
  margv.push_back((sdir / "merge.sh").string());
  const std::string merge_id = submit(margv);
  if (array_job) *array_job = array_id;
  if (merge_job) *merge_job = merge_id;
  log_info("batch: slurm job array " + (array_id.empty() ? std::string("(none)") : array_id) + " (" +
           std::to_string(todo.size()) + " tiles), merge job " + merge_id);
  const auto pause = [&] { ::usleep(useconds_t(std::max(0.1, params.poll_seconds) * 1e6)); };
  if (!array_id.empty())
    while (in_queue(array_id)) pause();
  // A tile is done when its manifest is current (written only after a complete run); the
  // array's accounting (sacct) is not needed, so clusters without accounting storage work too.
  const SitePlan plan = read_plan(plan_path);
  bool all_ok = true;
  for (std::size_t i = 0; i < todo.size(); ++i) {
    codes[i] = tile_is_current(site_dir, todo[i], tile_manifest(plan, todo[i], params.parameters)) ? 0 : 1;
    all_ok = all_ok && codes[i] == 0;
  }
  while (in_queue(merge_id)) {
    if (!all_ok || queue_reason(merge_id).find("DependencyNeverSatisfied") != std::string::npos) {
      run_process({"scancel", merge_id});
      log_warning("batch: merge job " + merge_id + " cancelled: some tiles failed");
      break;
    }
    pause();
  }
  if (merge_exit) *merge_exit = all_ok && fs::exists(fs::path(site_dir) / "report.json", ec) ? 0 : 1;
  return codes;
}

}  // namespace owt
