// owtbuild: the command-line front end. It maps each subcommand's flags to libowt's parameter
// structs and calls the library; no algorithm or stage composition lives here. Exit codes: 0
// success, 1 bad input or usage (nothing written), 3 some buildings failed (see report.json).
#include <owt/commands.hpp>
#include <owt/diagnose.hpp>
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/flags.hpp>
#include <owt/io.hpp>
#include <owt/json_text.hpp>
#include <owt/limits.hpp>
#include <owt/log.hpp>
#include <owt/output.hpp>
#include <owt/pipeline.hpp>
#include <owt/process.hpp>
#include <owt/remesh.hpp>
#include <owt/report.hpp>
#include <owt/run.hpp>
#include <owt/site.hpp>
#include <owt/synth.hpp>

#include <CLI/CLI.hpp>
#include <tbb/global_control.h>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <vector>

namespace {

// --- flags shared by several subcommands ----------------------------------------------------

struct CommonFlags {
  int threads = 0;
  bool quiet = false, verbose = false;
  std::string max_memory;
};

// A CLI11 check with owtbuild's messages: "'abc': not a number" or "'1e308': out of range,
// expected 0.0001 to 1000" (CLI11's own checks call both "out of range" and print 300 digits).
CLI::Validator number_in(double lo, double hi, bool integer = false) {
  return CLI::Validator(
      [=](std::string& s) -> std::string {
        try {
          if (integer) owt::parse_int_flag("", s, int(lo), int(hi));
          else owt::parse_number_flag("", s, lo, hi);
        } catch (const owt::UsageError& e) {
          return e.what();
        }
        return {};
      },
      "");
}

void add_common(CLI::App* cmd, CommonFlags& f) {
  cmd->add_option("--threads", f.threads, "worker threads (default: all cores)")->check(number_in(0, 1 << 20, true));
  cmd->add_option("--max-memory", f.max_memory, "memory budget, e.g. 8G (default: 75% of RAM)");
  cmd->add_flag("--quiet", f.quiet, "print only errors");
  cmd->add_flag("--verbose", f.verbose, "print more detail");
}

owt::IngestParams ingest_params(const std::string& aoi, int threads) {
  owt::IngestParams p;
  p.aoi = owt::parse_aoi(aoi);
  p.threads = threads;
  return p;
}

struct RemeshFlags {
  owt::RemeshParams params;
  std::string sign = "plane_vote", band = "exact", plane_fit = "centroids";
};

void add_remesh_flags(CLI::App* cmd, RemeshFlags& f) {
  cmd->add_option("--voxel", f.params.voxel_size, "voxel size in metres (default 0.05)")->check(number_in(1e-4, 1000));
  cmd->add_option("--sign", f.sign, "sign estimator: plane_vote | winding_number")
      ->check(CLI::IsMember({"plane_vote", "winding_number"}));
  cmd->add_option("--plane-fit", f.plane_fit,
                  "plane_vote's plane: centroids (default; smooths noise) | nearest_points (follows the input's facets)")
      ->check(CLI::IsMember({"centroids", "nearest_points"}));
  cmd->add_option("--band", f.band, "unsigned distance band: exact (default) | openvdb (meshToVolume)")
      ->check(CLI::IsMember({"exact", "openvdb"}));
  cmd->add_option("--keep-components-above", f.params.keep_components_above,
                  "also keep components with more faces than this (default 0: largest only)");
}

// The remesh parameters of the flags; one memory budget for the grid and everything read.
owt::RemeshParams remesh_params(const RemeshFlags& f, const CommonFlags& common) {
  owt::RemeshParams p = f.params;
  if (!common.max_memory.empty()) p.max_memory_bytes = owt::parse_memory_size(common.max_memory);
  p.threads = common.threads;
  p.sign = f.sign == "winding_number" ? owt::SignMethod::winding_number : owt::SignMethod::plane_vote;
  p.band = f.band == "openvdb" ? owt::BandMethod::openvdb : owt::BandMethod::exact;
  p.plane_fit = f.plane_fit == "nearest_points" ? owt::PlaneFit::nearest_points : owt::PlaneFit::centroids;
  return p;
}

struct SegmentFlags {
  owt::SegmentParams params;
  std::string bare_earth, refine = "binary";
};

void add_segment_flags(CLI::App* cmd, SegmentFlags& f) {
  cmd->add_option("--bare-earth", f.bare_earth, "bare-earth mesh (.obj/.ply) or float GeoTIFF DEM (default: estimated)");
  cmd->add_option("--refine", f.refine, "plane boundary refinement: binary | alpha | none")
      ->check(CLI::IsMember({"binary", "alpha", "alpha_expansion", "none"}));
  cmd->add_option("--tank-max-radius", f.params.tank_max_radius,
                  "instances whose walls lie on a circle up to this radius (m) are storage tanks, not buildings; 0 = off (default 40)")
      ->check(number_in(0, 1e4));
  cmd->add_option("--vegetation-share", f.params.vegetation_max_share,
                  "instances showing more than this share of plant green in the source photos are vegetation, not buildings; 1 = off (default 0.3)")
      ->check(number_in(0, 1));
  cmd->add_option("--split-roof-area", f.params.split_min_roof_area,
                  "an instance whose roof falls into two or more roof units of at least this area (m²), meeting only at valleys or steps, is split into attached buildings; 0 = off (default 15)")
      ->check(number_in(0, 1e6));
}

owt::SegmentParams segment_params(const SegmentFlags& f, const CommonFlags& common) {
  owt::SegmentParams p = f.params;
  p.threads = common.threads;
  p.refine = owt::parse_refine_method(f.refine);
  return p;
}

void add_texture_flags(CLI::App* cmd, owt::TextureParams& p) {
  cmd->add_option("--texel", p.texel_size, "texel size in metres (default 0.02)")->check(number_in(1e-4, 100));
  cmd->add_option("--page-size", p.page_size, "atlas page size in texels (default 4096)")->check(CLI::Range(64, 16384));
}

owt::TextureParams texture_params(const owt::TextureParams& flags, const CommonFlags& common) {
  owt::TextureParams p = flags;
  p.threads = common.threads;
  return p;
}

const char* const overwrite_help = "replace a non-empty output folder that is not an earlier owtbuild output";

void add_plan_flags(CLI::App* cmd, owt::PlanParams& p) {
  cmd->add_option("--tile", p.tile, "processing tile side in metres (default: from the memory budget)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--halo", p.halo, "halo in metres around each tile (default 20; > largest building half-size)")
      ->check(CLI::NonNegativeNumber);
}

// --- one flag struct, one set-up and one action per subcommand -----------------------------

struct InfoFlags {
  std::string input, aoi;
  bool json = false, no_self_intersections = false;
};

CLI::App* add_info_command(CLI::App& app, InfoFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("info", "mesh diagnostics of raw input, without repairing it");
  cmd->add_option("input", f.input, "production folder, metadata.xml, .obj, .ply, .glb/.gltf")->required();
  cmd->add_flag("--json", f.json, "print one JSON object");
  cmd->add_option("--aoi", f.aoi, "crop xmin,ymin,xmax,ymax (local frame, metres)");
  cmd->add_flag("--no-self-intersections", f.no_self_intersections, "skip the self-intersection test");
  add_common(cmd, common);
  return cmd;
}

int info_command(const InfoFlags& f, const CommonFlags& common) {
  owt::Ingested in = owt::read_input(f.input, ingest_params(f.aoi, common.threads));
  if (!f.json)
    for (const std::string& w : in.warnings) owt::log_warning(w);
  owt::InspectParams dp;
  dp.threads = common.threads;
  dp.self_intersections = !f.no_self_intersections;
  const owt::MeshDiagnostics d = owt::inspect(in.soup, dp);
  if (f.json)
    std::cout << owt::dump_json(owt::info_to_json(in, d), 1) << std::endl;
  else
    std::cout << owt::info_to_text(in, d);
  return 0;
}

struct SynthFlags {
  owt::SynthParams params;
  std::string output;
};

CLI::App* add_synth_command(CLI::App& app, SynthFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("synth", "write a synthetic sample inset with its ground truth");
  cmd->add_option("--seed", f.params.seed, "random seed")->required();
  cmd->add_option("-o,--output", f.output, "output folder")->required();
  cmd->add_option("--preset", f.params.preset, "tiny | easy | hard | bench | site")
      ->check(CLI::IsMember({"tiny", "easy", "hard", "bench", "site"}));
  cmd->add_option("--size", f.params.size, "site preset: side of the square site in metres (default 120)")
      ->check(CLI::Range(40.0, 5000.0));
  add_common(cmd, common);
  return cmd;
}

int synth_command(const SynthFlags& f, const CommonFlags& common) {
  owt::SynthParams p = f.params;
  p.threads = common.threads;
  const owt::SynthSummary s = owt::write_synth_inset(f.output, p);
  owt::log_info("synth: " + std::to_string(s.faces) + " faces in " + std::to_string(s.tiles) + " tiles, " +
                std::to_string(s.buildings) + " buildings -> " + f.output);
  return 0;
}

struct EvalFlags {
  owt::EvalParams params;
  std::string result, output;
};

CLI::App* add_eval_command(CLI::App& app, EvalFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("eval", "quality measures of a result against synth truth (JSON)");
  cmd->add_option("result", f.result, "remeshed/segmented .ply, mesh file, or run output folder")->required();
  cmd->add_option("--truth", f.params.truth_dir, "inset folder (with truth/truth.json) or a hand-made reference .geojson")->required();
  cmd->add_option("--what", f.params.what, "remesh | segment | lod | texture | reference | auto")
      ->check(CLI::IsMember({"remesh", "segment", "lod", "texture", "reference", "auto"}));
  cmd->add_option("--samples-per-m2", f.params.distance.samples_per_m2, "distance sample density");
  cmd->add_option("-o,--output", f.output, "also write the JSON to this file");
  add_common(cmd, common);
  return cmd;
}

int eval_command(const EvalFlags& f, const CommonFlags& common) {
  owt::EvalParams p = f.params;
  p.distance.threads = common.threads;
  const nlohmann::json j = owt::evaluate(f.result, p);
  if (!f.output.empty()) owt::write_json_file(f.output, j);
  std::cout << owt::dump_json(j, 1) << std::endl;
  return 0;
}

struct RemeshCommandFlags {
  std::string input, output, aoi;
  RemeshFlags remesh;
};

CLI::App* add_remesh_command(CLI::App& app, RemeshCommandFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("remesh", "ingest + open-surface voxel remesh + keep the largest component");
  cmd->add_option("input", f.input, "production folder, metadata.xml or mesh file")->required();
  cmd->add_option("-o,--output", f.output, "output .ply")->required();
  add_remesh_flags(cmd, f.remesh);
  cmd->add_option("--aoi", f.aoi, "crop xmin,ymin,xmax,ymax (local frame, metres)");
  add_common(cmd, common);
  return cmd;
}

int remesh_command(const RemeshCommandFlags& f, const CommonFlags& common) {
  owt::remesh_to_ply(f.input, f.output, ingest_params(f.aoi, common.threads), remesh_params(f.remesh, common));
  owt::log_info("remesh: wrote " + f.output);
  return 0;
}

struct SimplifyFlags {
  owt::SimplifyParams params;
  std::string input, output;
};

CLI::App* add_simplify_command(CLI::App& app, SimplifyFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("simplify", "bounded-error, crease-preserving simplification of a remeshed mesh");
  cmd->add_option("mesh", f.input, "manifold mesh (e.g. remeshed .ply)")->required();
  cmd->add_option("-o,--output", f.output, "output .ply")->required();
  cmd->add_option("--max-error", f.params.max_error,
                  "largest both-way distance to the input in metres (default: half the voxel, 0.025)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--rms-per-block", f.params.rms_per_block,
                "keep the RMS bound over each block instead of each collapse (fewer faces; docs/simplify.md)");
  add_common(cmd, common);
  return cmd;
}

int simplify_command(const SimplifyFlags& f, const CommonFlags& common) {
  owt::SimplifyParams p = f.params;
  p.threads = common.threads;
  p.voxel_size = owt::RemeshParams{}.voxel_size;  // the default max_error is half the default voxel
  owt::simplify_to_ply(f.input, f.output, p);
  owt::log_info("simplify: wrote " + f.output);
  return 0;
}

struct SegmentCommandFlags {
  std::string input, output;
  SegmentFlags segment;
};

CLI::App* add_segment_command(CLI::App& app, SegmentCommandFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("segment", "ground / plane / building segmentation of a remeshed mesh");
  cmd->add_option("mesh", f.input, "remeshed mesh (.ply, .obj, .glb)")->required();
  cmd->add_option("-o,--output", f.output, "output segmented .ply")->required();
  add_segment_flags(cmd, f.segment);
  add_common(cmd, common);
  return cmd;
}

int segment_command(const SegmentCommandFlags& f, const CommonFlags& common) {
  owt::segment_to_ply(f.input, f.output, f.segment.bare_earth, segment_params(f.segment, common), common.threads);
  owt::log_info("segment: wrote " + f.output);
  return 0;
}

struct TextureCommandFlags {
  std::string input, source, output;
  bool overwrite = false;
  owt::TextureParams texture;
};

CLI::App* add_texture_command(CLI::App& app, TextureCommandFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("texture", "charts, LSCM atlas and bake from the source textures");
  cmd->add_option("mesh", f.input, "mesh to texture (e.g. remeshed.ply)")->required();
  cmd->add_option("--source", f.source, "the textured source: production folder or mesh file")->required();
  cmd->add_option("-o,--output", f.output, "output folder (textured.obj/.mtl/_atlas*.png, textured.glb)")->required();
  cmd->add_flag("--overwrite", f.overwrite, overwrite_help);
  add_texture_flags(cmd, f.texture);
  add_common(cmd, common);
  return cmd;
}

int texture_command(const TextureCommandFlags& f, const CommonFlags& common) {
  owt::texture_to_folder(f.input, f.source, f.output, f.overwrite, ingest_params("", common.threads),
                         texture_params(f.texture, common), common.threads);
  owt::log_info("texture: wrote " + f.output + "/textured.obj and textured.glb");
  return 0;
}

struct RunFlags {
  std::string input, output, aoi, plan, formats = "all";
  int tile = -1;
  bool overwrite = false, keep_dense = false, no_simplify = false, no_wall_snap = false;
  CLI::Option* output_option = nullptr;
  RemeshFlags remesh;
  owt::SimplifyParams simplify;
  SegmentFlags segment;
  owt::TextureParams texture;
};

CLI::App* add_run_command(CLI::App& app, RunFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("run", "every stage, in order");
  cmd->add_option("input", f.input, "production folder, metadata.xml or mesh file")->required();
  f.output_option = cmd->add_option("-o,--output", f.output, "output folder (not with --plan)");
  cmd->add_flag("--overwrite", f.overwrite, overwrite_help);
  cmd->add_option("--aoi", f.aoi, "crop xmin,ymin,xmax,ymax (local frame, metres)");
  cmd->add_option("--formats", f.formats, "outputs to write: glb,obj,cityjson,3dtiles,flt,html (default: all)");
  cmd->add_option("--plan", f.plan, "site plan.json (owtbuild plan): run one processing tile into <site>/tiles/<k>/");
  cmd->add_option("--tile", f.tile, "tile index of --plan")->check(CLI::NonNegativeNumber);
  add_remesh_flags(cmd, f.remesh);
  cmd->add_option("--max-error", f.simplify.max_error,
                  "simplification bound in metres, both ways (default: half the voxel)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("--keep-dense", f.keep_dense, "also write the dense remesh as remeshed_dense.ply");
  cmd->add_flag("--rms-per-block", f.simplify.rms_per_block,
                "simplification's RMS bound over each block instead of each collapse (fewer faces; the "
                "segmentation of real captures is tuned without it)");
  cmd->add_flag("--no-simplify", f.no_simplify, "run every stage on the dense remesh");
  cmd->add_flag("--no-wall-snap", f.no_wall_snap,
                "keep roof-driven walls at the eave line instead of moving them to the walls the capture saw");
  add_segment_flags(cmd, f.segment);
  add_texture_flags(cmd, f.texture);
  add_common(cmd, common);
  return cmd;
}

// run --plan --tile k: one processing tile of a site into <site>/tiles/<k>/.
int run_tile_command(const RunFlags& f, const CommonFlags& common) {
  if (f.tile < 0) throw owt::UsageError("run: --plan needs --tile <k>");
  if (f.output_option->count() > 0 || !f.aoi.empty())
    throw owt::UsageError("run: --plan writes into <site>/tiles/<k>/ and sets the AOI; drop -o / --aoi");
  owt::RunParams rp;
  rp.input = f.input;
  rp.ingest = ingest_params("", common.threads);
  rp.remesh = remesh_params(f.remesh, common);
  rp.bare_earth = f.segment.bare_earth;
  rp.segment = segment_params(f.segment, common);
  rp.texture = texture_params(f.texture, common);
  rp.lod.wall_snap = !f.no_wall_snap;
  rp.threads = common.threads;
  const owt::SitePlan plan = owt::read_plan(f.plan);
  const std::string site_dir = std::filesystem::path(f.plan).parent_path().string();
  const owt::RunOutcome outcome = owt::run_plan_tile(rp, plan, f.tile, site_dir.empty() ? "." : site_dir);
  owt::log_info("run: tile " + std::to_string(f.tile) + ": " + std::to_string(outcome.buildings) +
                " buildings -> " + site_dir + "/tiles/" + std::to_string(f.tile));
  return outcome.exit_code();
}

int run_command(const RunFlags& f, const CommonFlags& common) {
  if (!f.plan.empty()) return run_tile_command(f, common);
  if (f.output.empty()) throw owt::UsageError("run: -o <outdir> is required");
  owt::RunParams rp;
  rp.input = f.input;
  rp.output_dir = f.output;
  rp.ingest = ingest_params(f.aoi, common.threads);
  rp.remesh = remesh_params(f.remesh, common);
  rp.simplify = f.simplify;
  rp.simplify.threads = common.threads;
  rp.simplify_enabled = !f.no_simplify;
  rp.keep_dense = f.keep_dense;
  rp.bare_earth = f.segment.bare_earth;
  rp.segment = segment_params(f.segment, common);
  rp.texture = texture_params(f.texture, common);
  rp.formats = owt::parse_formats(f.formats);
  rp.lod.wall_snap = !f.no_wall_snap;
  rp.threads = common.threads;
  rp.overwrite = f.overwrite;
  const owt::RunOutcome outcome = owt::run_pipeline(rp);
  owt::log_info("run: wrote " + f.output +
                " (remeshed.ply, segmented.ply, textured.*, buildings/<id>/model.* and planes.*, buildings.city.json, report.json)");
  return outcome.exit_code();
}

struct PlanFlags {
  std::string input, output;
  owt::PlanParams params;
};

CLI::App* add_plan_command(CLI::App& app, PlanFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("plan", "split a site into square processing tiles with a halo (plan.json)");
  cmd->add_option("input", f.input, "production folder, metadata.xml or mesh file")->required();
  cmd->add_option("-o,--output", f.output, "site folder (plan.json is written there)")->required();
  add_plan_flags(cmd, f.params);
  cmd->add_option("--voxel", f.params.voxel, "voxel the tile size is chosen for (default 0.05)")->check(CLI::PositiveNumber);
  add_common(cmd, common);
  return cmd;
}

int plan_command(const PlanFlags& f, const CommonFlags& common) {
  owt::PlanParams p = f.params;
  if (!common.max_memory.empty()) p.memory_budget = owt::parse_memory_size(common.max_memory);
  const owt::SitePlan plan = owt::make_plan(f.input, p);
  const std::string path = owt::write_plan(plan, f.output);
  std::ostringstream msg;
  msg << "plan: " << plan.tiles.size() << " tiles of " << plan.tile << " m with a " << plan.halo << " m halo ("
      << plan.kind << ") -> " << path;
  owt::log_info(msg.str());
  return 0;
}

struct MergeFlags {
  std::string site_dir;
};

CLI::App* add_merge_command(CLI::App& app, MergeFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("merge", "join the tiles of a site into one output");
  cmd->add_option("site_dir", f.site_dir, "site folder (with plan.json and tiles/)")->required();
  add_common(cmd, common);
  return cmd;
}

int merge_command(const MergeFlags& f, const CommonFlags&) {
  const owt::MergeResult m = owt::merge_site(f.site_dir);
  owt::log_info("merge: " + std::to_string(m.tiles) + " tiles, " + std::to_string(m.buildings) + " buildings (" +
                std::to_string(m.failed) + " failed), " + std::to_string(m.ground_faces) + " ground faces -> " + f.site_dir);
  return m.failed > 0 ? 3 : 0;
}

struct BatchFlags {
  owt::BatchParams params;
  std::string mem_per_tile;
  owt::PlanParams plan;
  RemeshFlags remesh;
  owt::TextureParams texture;
};

CLI::App* add_batch_command(CLI::App& app, BatchFlags& f, CommonFlags& common) {
  auto* cmd = app.add_subcommand("batch", "plan, run and merge every production below a folder (locked, resumable)");
  cmd->add_option("sites_root", f.params.sites_root, "folder with productions below it")->required();
  cmd->add_option("-o,--output", f.params.out_root, "output root (<out>/<site>/, batch.json)")->required();
  cmd->add_option("--scheduler", f.params.scheduler, "local (default) | slurm")->check(CLI::IsMember({"local", "slurm"}));
  cmd->add_option("--partition", f.params.partition, "slurm partition");
  cmd->add_option("--mem-per-tile", f.mem_per_tile, "memory per tile process, e.g. 4G (slurm --mem; local parallelism)");
  cmd->add_option("--parallel", f.params.parallel, "local: tile processes at once (default: from memory)");
  add_plan_flags(cmd, f.plan);
  add_remesh_flags(cmd, f.remesh);
  add_texture_flags(cmd, f.texture);
  add_common(cmd, common);
  return cmd;
}

// The flags every tile process of a batch gets: the ones that change its output.
std::vector<std::string> tile_run_flags(const BatchFlags& f, const owt::RemeshParams& remesh,
                                        const owt::TextureParams& texture, const CommonFlags& common) {
  std::vector<std::string> flags;
  auto number = [&](const char* name, double v) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v);
    flags.insert(flags.end(), {name, buf});
  };
  number("--voxel", remesh.voxel_size);
  number("--texel", texture.texel_size);
  flags.insert(flags.end(), {"--page-size", std::to_string(texture.page_size), "--sign", f.remesh.sign, "--band", f.remesh.band,
                          "--plane-fit", f.remesh.plane_fit});
  if (!common.max_memory.empty()) flags.insert(flags.end(), {"--max-memory", common.max_memory});
  if (remesh.keep_components_above > 0)
    flags.insert(flags.end(), {"--keep-components-above", std::to_string(remesh.keep_components_above)});
  return flags;
}

int batch_command(const BatchFlags& f, const CommonFlags& common) {
  owt::BatchParams bp = f.params;
  // The tile processes get the same flags; the manifests hash the parameters they make.
  owt::RunParams rp;
  rp.remesh = remesh_params(f.remesh, common);
  rp.segment = segment_params(SegmentFlags{}, common);
  rp.texture = texture_params(f.texture, common);
  bp.parameters = owt::run_parameters_json(rp);
  bp.run_flags = tile_run_flags(f, rp.remesh, rp.texture, common);
  bp.plan = f.plan;
  bp.plan.voxel = rp.remesh.voxel_size;
  if (!f.mem_per_tile.empty()) {
    bp.mem_per_tile = owt::parse_memory_size(f.mem_per_tile);
    bp.plan.memory_budget = bp.mem_per_tile;
  }
  bp.threads = common.threads;
  bp.owtbuild = std::filesystem::read_symlink("/proc/self/exe").string();
  return owt::run_batch(bp).exit_code;
}

// --- parsing and error reporting ------------------------------------------------------------

struct Command {
  CLI::App* app;
  std::function<int()> action;
  const std::string* input;  ///< named in the out-of-memory message (nullptr: none)
};

// Verbosity, the thread count (clamped, with a warning) and its TBB limit, kept alive by the
// returned object.
std::unique_ptr<tbb::global_control> apply_common_flags(CommonFlags& common) {
  owt::set_verbosity(common.quiet ? owt::Verbosity::quiet
                                  : (common.verbose ? owt::Verbosity::verbose : owt::Verbosity::normal));
  std::string warning;
  common.threads = owt::clamp_threads(common.threads, &warning);
  if (!warning.empty()) owt::log_warning(warning);
  if (common.threads <= 0) return nullptr;
  return std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                               std::size_t(common.threads));
}

// Runs a parsed command with the memory budget of --max-memory; every error becomes one line
// on stderr and exit code 1.
int run_command_reporting_errors(const Command& command, const CommonFlags& common) {
  try {
    // One budget for everything read and decoded (files, textures) and for the remesh grid.
    if (!common.max_memory.empty()) owt::set_memory_budget_bytes(owt::parse_memory_size(common.max_memory));
    return command.action();
  } catch (const owt::InputError& e) {
    std::fprintf(stderr, "owtbuild: error: %s\n", e.what());
  } catch (const owt::UsageError& e) {
    std::fprintf(stderr, "owtbuild: error: %s\n", e.what());
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "owtbuild: error: %s: out of memory (budget %s; lower --max-memory or crop with --aoi)\n",
                 command.input ? command.input->c_str() : "", owt::format_bytes(owt::memory_budget_bytes()).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "owtbuild: error: %s\n", e.what());
  }
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  owt::reexec_with_huge_page_malloc(argv);
  owt::install_signal_cleanup();
  CLI::App app{"owtbuild: raw photogrammetry (iTwin Capture productions) to clean low-poly building models"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "owtbuild 0.1.0");
  CommonFlags common;
  InfoFlags info;
  SynthFlags synth;
  EvalFlags eval;
  RemeshCommandFlags remesh;
  SimplifyFlags simplify;
  SegmentCommandFlags segment;
  TextureCommandFlags texture;
  RunFlags run;
  PlanFlags plan;
  MergeFlags merge;
  BatchFlags batch;
  const std::vector<Command> commands = {
      {add_info_command(app, info, common), [&] { return info_command(info, common); }, &info.input},
      {add_synth_command(app, synth, common), [&] { return synth_command(synth, common); }, &synth.output},
      {add_eval_command(app, eval, common), [&] { return eval_command(eval, common); }, &eval.result},
      {add_remesh_command(app, remesh, common), [&] { return remesh_command(remesh, common); }, &remesh.input},
      {add_simplify_command(app, simplify, common), [&] { return simplify_command(simplify, common); }, nullptr},
      {add_segment_command(app, segment, common), [&] { return segment_command(segment, common); }, &segment.input},
      {add_texture_command(app, texture, common), [&] { return texture_command(texture, common); }, &texture.input},
      {add_run_command(app, run, common), [&] { return run_command(run, common); }, &run.input},
      {add_plan_command(app, plan, common), [&] { return plan_command(plan, common); }, nullptr},
      {add_merge_command(app, merge, common), [&] { return merge_command(merge, common); }, nullptr},
      {add_batch_command(app, batch, common), [&] { return batch_command(batch, common); }, nullptr},
  };

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "owtbuild: %s\n", e.what());
    std::fprintf(stderr, "Run with --help for usage.\n");
    return 1;
  }
  const std::unique_ptr<tbb::global_control> thread_limit = apply_common_flags(common);
  for (const Command& c : commands)
    if (*c.app) return run_command_reporting_errors(c, common);
  return 0;
}
