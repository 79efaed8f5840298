// owtbuild: the command-line front end. It parses flags and composes libowt stages; no
// algorithm lives here. Exit codes: 0 success, 1 bad input or usage (nothing written),
// 3 some buildings failed (see report.json).
#include <owt/checks.hpp>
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
#include <fstream>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>

namespace {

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

}  // namespace

int main(int argc, char** argv) {
  owt::reexec_with_huge_page_malloc(argv);
  owt::install_signal_cleanup();
  CLI::App app{"owtbuild: raw photogrammetry (iTwin Capture productions) to clean low-poly building models"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "owtbuild 0.1.0");
  CommonFlags common;

  // info
  auto* info = app.add_subcommand("info", "mesh diagnostics of raw input, without repairing it");
  std::string info_input, info_aoi;
  bool info_json = false, info_no_si = false;
  info->add_option("input", info_input, "production folder, metadata.xml, .obj, .ply, .glb/.gltf")->required();
  info->add_flag("--json", info_json, "print one JSON object");
  info->add_option("--aoi", info_aoi, "crop xmin,ymin,xmax,ymax (local frame, metres)");
  info->add_flag("--no-self-intersections", info_no_si, "skip the self-intersection test");
  add_common(info, common);

  // synth
  auto* synth = app.add_subcommand("synth", "write a synthetic sample inset with its ground truth");
  owt::SynthParams synth_params;
  std::string synth_out;
  synth->add_option("--seed", synth_params.seed, "random seed")->required();
  synth->add_option("-o,--output", synth_out, "output folder")->required();
  synth->add_option("--preset", synth_params.preset, "tiny | easy | hard | bench | site")
      ->check(CLI::IsMember({"tiny", "easy", "hard", "bench", "site"}));
  synth->add_option("--size", synth_params.size, "site preset: side of the square site in metres (default 120)")
      ->check(CLI::Range(40.0, 5000.0));
  add_common(synth, common);

  // eval
  auto* eval = app.add_subcommand("eval", "quality measures of a result against synth truth (JSON)");
  owt::EvalParams eval_params;
  std::string eval_result, eval_out;
  eval->add_option("result", eval_result, "remeshed/segmented .ply, mesh file, or run output folder")->required();
  eval->add_option("--truth", eval_params.truth_dir, "inset folder (with truth/truth.json) or a hand-made reference .geojson")->required();
  eval->add_option("--what", eval_params.what, "remesh | segment | lod | texture | reference | auto")
      ->check(CLI::IsMember({"remesh", "segment", "lod", "texture", "reference", "auto"}));
  eval->add_option("--samples-per-m2", eval_params.distance.samples_per_m2, "distance sample density");
  eval->add_option("-o,--output", eval_out, "also write the JSON to this file");
  add_common(eval, common);

  // remesh
  auto* rem = app.add_subcommand("remesh", "ingest + open-surface voxel remesh + keep the largest component");
  owt::RemeshParams remesh_params;
  std::string rem_input, rem_out, rem_aoi, sign_method = "plane_vote", band_method = "exact";
  rem->add_option("input", rem_input, "production folder, metadata.xml or mesh file")->required();
  rem->add_option("-o,--output", rem_out, "output .ply")->required();
  auto add_remesh_flags = [&](CLI::App* cmd) {
    cmd->add_option("--voxel", remesh_params.voxel_size, "voxel size in metres (default 0.05)")
        ->check(number_in(1e-4, 1000));
    cmd->add_option("--sign", sign_method, "sign estimator: plane_vote | winding_number")
        ->check(CLI::IsMember({"plane_vote", "winding_number"}));
    cmd->add_option("--band", band_method, "unsigned distance band: exact (default) | openvdb (meshToVolume)")
        ->check(CLI::IsMember({"exact", "openvdb"}));
    cmd->add_option("--keep-components-above", remesh_params.keep_components_above,
                    "also keep components with more faces than this (default 0: largest only)");
  };
  add_remesh_flags(rem);
  rem->add_option("--aoi", rem_aoi, "crop xmin,ymin,xmax,ymax (local frame, metres)");
  add_common(rem, common);

  // simplify
  auto* simp = app.add_subcommand("simplify", "bounded-error, crease-preserving simplification of a remeshed mesh");
  owt::SimplifyParams simplify_params;
  std::string simp_input, simp_out;
  simp->add_option("mesh", simp_input, "manifold mesh (e.g. remeshed .ply)")->required();
  simp->add_option("-o,--output", simp_out, "output .ply")->required();
  simp->add_option("--max-error", simplify_params.max_error,
                   "largest both-way distance to the input in metres (default: half the voxel, 0.025)")
      ->check(CLI::NonNegativeNumber);
  add_common(simp, common);

  // segment
  auto* seg = app.add_subcommand("segment", "ground / plane / building segmentation of a remeshed mesh");
  owt::SegmentParams segment_params;
  std::string seg_input, seg_out, bare_earth, refine = "binary";
  seg->add_option("mesh", seg_input, "remeshed mesh (.ply, .obj, .glb)")->required();
  seg->add_option("-o,--output", seg_out, "output segmented .ply")->required();
  auto add_segment_flags = [&](CLI::App* cmd) {
    cmd->add_option("--bare-earth", bare_earth, "bare-earth mesh (.obj/.ply) or float GeoTIFF DEM (default: estimated)");
    cmd->add_option("--refine", refine, "plane boundary refinement: binary | alpha | none")
        ->check(CLI::IsMember({"binary", "alpha", "alpha_expansion", "none"}));
  };
  add_segment_flags(seg);
  add_common(seg, common);

  // texture
  auto* tex = app.add_subcommand("texture", "charts, LSCM atlas and bake from the source textures");
  owt::TextureParams texture_params;
  std::string tex_input, tex_source, tex_out;
  tex->add_option("mesh", tex_input, "mesh to texture (e.g. remeshed.ply)")->required();
  tex->add_option("--source", tex_source, "the textured source: production folder or mesh file")->required();
  tex->add_option("-o,--output", tex_out, "output folder (textured.obj/.mtl/_atlas*.png, textured.glb)")->required();
  bool overwrite = false;
  const char* overwrite_help = "replace a non-empty output folder that is not an earlier owtbuild output";
  tex->add_flag("--overwrite", overwrite, overwrite_help);
  auto add_texture_flags = [&](CLI::App* cmd) {
    cmd->add_option("--texel", texture_params.texel_size, "texel size in metres (default 0.02)")
        ->check(number_in(1e-4, 100));
    cmd->add_option("--page-size", texture_params.page_size, "atlas page size in texels (default 4096)")
        ->check(CLI::Range(64, 16384));
  };
  add_texture_flags(tex);
  add_common(tex, common);

  // run
  auto* run = app.add_subcommand("run", "every stage, in order");
  std::string run_input, run_out, run_aoi;
  run->add_option("input", run_input, "production folder, metadata.xml or mesh file")->required();
  std::string run_plan;
  int run_tile = -1;
  auto* run_out_opt = run->add_option("-o,--output", run_out, "output folder (not with --plan)");
  run->add_flag("--overwrite", overwrite, overwrite_help);
  run->add_option("--aoi", run_aoi, "crop xmin,ymin,xmax,ymax (local frame, metres)");
  std::string run_formats = "all";
  run->add_option("--formats", run_formats, "outputs to write: glb,obj,cityjson,3dtiles,flt,html (default: all)");
  run->add_option("--plan", run_plan, "site plan.json (owtbuild plan): run one processing tile into <site>/tiles/<k>/");
  run->add_option("--tile", run_tile, "tile index of --plan")->check(CLI::NonNegativeNumber);
  add_remesh_flags(run);
  bool run_keep_dense = false, run_no_simplify = false;
  run->add_option("--max-error", simplify_params.max_error,
                  "simplification bound in metres, both ways (default: half the voxel)")
      ->check(CLI::NonNegativeNumber);
  run->add_flag("--keep-dense", run_keep_dense, "also write the dense remesh as remeshed_dense.ply");
  run->add_flag("--no-simplify", run_no_simplify, "run every stage on the dense remesh");
  add_segment_flags(run);
  add_texture_flags(run);
  add_common(run, common);

  // plan / merge / batch (whole sites, owt/site.hpp)
  auto* plan_cmd = app.add_subcommand("plan", "split a site into square processing tiles with a halo (plan.json)");
  std::string plan_input, plan_out;
  owt::PlanParams plan_params;
  plan_cmd->add_option("input", plan_input, "production folder, metadata.xml or mesh file")->required();
  plan_cmd->add_option("-o,--output", plan_out, "site folder (plan.json is written there)")->required();
  auto add_plan_flags = [&](CLI::App* cmd) {
    cmd->add_option("--tile", plan_params.tile, "processing tile side in metres (default: from the memory budget)")
        ->check(CLI::PositiveNumber);
    cmd->add_option("--halo", plan_params.halo, "halo in metres around each tile (default 20; > largest building half-size)")
        ->check(CLI::NonNegativeNumber);
  };
  add_plan_flags(plan_cmd);
  plan_cmd->add_option("--voxel", plan_params.voxel, "voxel the tile size is chosen for (default 0.05)")
      ->check(CLI::PositiveNumber);
  add_common(plan_cmd, common);
  auto* merge_cmd = app.add_subcommand("merge", "join the tiles of a site into one output");
  std::string merge_dir;
  merge_cmd->add_option("site_dir", merge_dir, "site folder (with plan.json and tiles/)")->required();
  add_common(merge_cmd, common);
  auto* batch_cmd = app.add_subcommand("batch", "plan, run and merge every production below a folder (locked, resumable)");
  owt::BatchParams batch_params;
  std::string mem_per_tile;
  batch_cmd->add_option("sites_root", batch_params.sites_root, "folder with productions below it")->required();
  batch_cmd->add_option("-o,--output", batch_params.out_root, "output root (<out>/<site>/, batch.json)")->required();
  batch_cmd->add_option("--scheduler", batch_params.scheduler, "local (default) | slurm")
      ->check(CLI::IsMember({"local", "slurm"}));
  batch_cmd->add_option("--partition", batch_params.partition, "slurm partition");
  batch_cmd->add_option("--mem-per-tile", mem_per_tile, "memory per tile process, e.g. 4G (slurm --mem; local parallelism)");
  batch_cmd->add_option("--parallel", batch_params.parallel, "local: tile processes at once (default: from memory)");
  add_plan_flags(batch_cmd);
  add_remesh_flags(batch_cmd);
  add_texture_flags(batch_cmd);
  add_common(batch_cmd, common);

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

  owt::set_verbosity(common.quiet ? owt::Verbosity::quiet
                                  : (common.verbose ? owt::Verbosity::verbose : owt::Verbosity::normal));
  {
    std::string warning;
    common.threads = owt::clamp_threads(common.threads, &warning);
    if (!warning.empty()) owt::log_warning(warning);
  }
  std::unique_ptr<tbb::global_control> thread_limit;
  if (common.threads > 0)
    thread_limit = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                         std::size_t(common.threads));
  try {
    // One budget for everything read and decoded (files, textures) and for the remesh grid.
    if (!common.max_memory.empty()) {
      remesh_params.max_memory_bytes = owt::parse_memory_size(common.max_memory);
      owt::set_memory_budget_bytes(remesh_params.max_memory_bytes);
    }
    if (*info) {
      const owt::IngestParams ip = ingest_params(info_aoi, common.threads);
      owt::Ingested in = owt::read_input(info_input, ip);
      if (!info_json)
        for (const std::string& w : in.warnings) owt::log_warning(w);
      owt::InspectParams dp;
      dp.threads = common.threads;
      dp.self_intersections = !info_no_si;
      owt::MeshDiagnostics d = owt::inspect(in.soup, dp);
      if (info_json)
        std::cout << owt::dump_json(owt::info_to_json(in, d), 1) << std::endl;
      else
        std::cout << owt::info_to_text(in, d);
      return 0;
    }
    if (*synth) {
      synth_params.threads = common.threads;
      owt::SynthSummary s = owt::write_synth_inset(synth_out, synth_params);
      owt::log_info("synth: " + std::to_string(s.faces) + " faces in " + std::to_string(s.tiles) + " tiles, " +
                    std::to_string(s.buildings) + " buildings -> " + synth_out);
      return 0;
    }
    if (*eval) {
      eval_params.distance.threads = common.threads;
      nlohmann::json j = owt::evaluate(eval_result, eval_params);
      if (!eval_out.empty()) owt::write_json_file(eval_out, j);
      std::cout << owt::dump_json(j, 1) << std::endl;
      return 0;
    }
    remesh_params.threads = common.threads;
    remesh_params.sign = sign_method == "winding_number" ? owt::SignMethod::winding_number : owt::SignMethod::plane_vote;
    remesh_params.band = band_method == "openvdb" ? owt::BandMethod::openvdb : owt::BandMethod::exact;
    if (*rem) {
      owt::check_input_location(rem_input, "input");
      owt::check_output_file(rem_out);
      owt::RunReport report;
      const owt::IngestParams ip = ingest_params(rem_aoi, common.threads);
      owt::Ingested in = owt::ingest_stage(rem_input, ip, report);
      owt::SurfaceMesh mesh = owt::remesh_stage(in.soup, remesh_params, report);
      owt::check_remeshed(mesh.n_faces(), rem_input, remesh_params.voxel_size);
      owt::write_ply(rem_out, owt::soup_from_mesh(mesh));
      owt::log_info("remesh: wrote " + rem_out);
      return 0;
    }
    simplify_params.threads = common.threads;
    if (*simp) {
      owt::RunReport report;
      owt::Ingested in = owt::ingest_stage(simp_input, owt::IngestParams{}, report);
      simplify_params.voxel_size = remesh_params.voxel_size;
      owt::SurfaceMesh mesh = owt::simplify_stage(owt::mesh_from_soup(in.soup), simplify_params, report);
      owt::write_ply(simp_out, owt::soup_from_mesh(mesh));
      owt::log_info("simplify: wrote " + simp_out);
      return 0;
    }
    segment_params.threads = common.threads;
    segment_params.refine = owt::parse_refine_method(refine);
    texture_params.threads = common.threads;
    if (*seg) {
      owt::check_input_location(seg_input, "input");
      if (!bare_earth.empty()) owt::check_input_file(bare_earth, "--bare-earth");
      owt::check_output_file(seg_out);
      owt::RunReport report;
      owt::Ingested in = owt::ingest_stage(seg_input, owt::IngestParams{}, report);
      owt::Surface surface = owt::make_surface(std::move(in.soup), common.threads);
      owt::segment_stage(surface, bare_earth, segment_params, report);
      owt::write_segmented_ply(seg_out, surface.mesh, surface.segmentation);
      owt::log_info("segment: wrote " + seg_out);
      return 0;
    }
    if (*tex) {
      owt::check_input_location(tex_input, "input");
      owt::check_input_location(tex_source, "--source");
      owt::OutputDir out(tex_out, overwrite);
      owt::RunReport report;
      owt::Ingested mesh = owt::ingest_stage(tex_input, owt::IngestParams{}, report);
      owt::Ingested source_input = owt::ingest_stage(tex_source, ingest_params("", common.threads), report);
      owt::check_source_overlap(source_input.soup.bbox(), mesh.soup.bbox(),
                                std::max(1.0, texture_params.ray_distance), tex_source);
      const owt::Source source(std::move(source_input.soup), source_input.georef, common.threads);
      const owt::Surface surface = owt::make_surface(std::move(mesh.soup), common.threads);
      owt::TexturedMesh tm = owt::texture_stage(surface, source, texture_params, report);
      owt::write_textured_mesh(tm, out.staging_dir(), "textured");
      out.commit();
      owt::log_info("texture: wrote " + tex_out + "/textured.obj and textured.glb");
      return 0;
    }
    if (*plan_cmd) {
      if (!common.max_memory.empty()) plan_params.memory_budget = owt::parse_memory_size(common.max_memory);
      const owt::SitePlan plan = owt::make_plan(plan_input, plan_params);
      const std::string path = owt::write_plan(plan, plan_out);
      owt::log_info("plan: " + std::to_string(plan.tiles.size()) + " tiles of " + std::to_string(plan.tile) +
                    " m with a " + std::to_string(plan.halo) + " m halo -> " + path);
      return 0;
    }
    if (*merge_cmd) {
      const owt::MergeResult m = owt::merge_site(merge_dir);
      owt::log_info("merge: " + std::to_string(m.tiles) + " tiles, " + std::to_string(m.buildings) + " buildings (" +
                    std::to_string(m.failed) + " failed), " + std::to_string(m.ground_faces) + " ground faces -> " + merge_dir);
      return m.failed > 0 ? 3 : 0;
    }
    if (*batch_cmd) {
      // The tile processes get the same flags; the manifests hash the parameters they make.
      owt::RunParams rp;
      rp.remesh = remesh_params;
      rp.segment = segment_params;
      rp.texture = texture_params;
      batch_params.parameters = owt::run_parameters_json(rp);
      auto flag = [&](const char* name, double v) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.17g", v);
        batch_params.run_flags.insert(batch_params.run_flags.end(), {name, buf});
      };
      flag("--voxel", remesh_params.voxel_size);
      flag("--texel", texture_params.texel_size);
      batch_params.run_flags.insert(batch_params.run_flags.end(), {"--page-size", std::to_string(texture_params.page_size),
                                                                   "--sign", sign_method, "--band", band_method});
      if (!common.max_memory.empty())
        batch_params.run_flags.insert(batch_params.run_flags.end(), {"--max-memory", common.max_memory});
      if (remesh_params.keep_components_above > 0)
        batch_params.run_flags.insert(batch_params.run_flags.end(),
                                      {"--keep-components-above", std::to_string(remesh_params.keep_components_above)});
      plan_params.voxel = remesh_params.voxel_size;
      if (!mem_per_tile.empty()) {
        batch_params.mem_per_tile = owt::parse_memory_size(mem_per_tile);
        plan_params.memory_budget = batch_params.mem_per_tile;
      }
      batch_params.plan = plan_params;
      batch_params.threads = common.threads;
      batch_params.owtbuild = std::filesystem::read_symlink("/proc/self/exe").string();
      const owt::BatchResult br = owt::run_batch(batch_params);
      return br.exit_code;
    }
    if (*run && !run_plan.empty()) {
      if (run_tile < 0) throw owt::UsageError("run: --plan needs --tile <k>");
      if (run_out_opt->count() > 0 || !run_aoi.empty())
        throw owt::UsageError("run: --plan writes into <site>/tiles/<k>/ and sets the AOI; drop -o / --aoi");
      owt::RunParams rp;
      rp.input = run_input;
      rp.ingest = ingest_params("", common.threads);
      rp.remesh = remesh_params;
      rp.bare_earth = bare_earth;
      rp.segment = segment_params;
      rp.texture = texture_params;
      rp.threads = common.threads;
      const owt::SitePlan plan = owt::read_plan(run_plan);
      const std::string site_dir = std::filesystem::path(run_plan).parent_path().string();
      const owt::RunOutcome outcome = owt::run_plan_tile(rp, plan, run_tile, site_dir.empty() ? "." : site_dir);
      owt::log_info("run: tile " + std::to_string(run_tile) + ": " + std::to_string(outcome.buildings) +
                    " buildings -> " + site_dir + "/tiles/" + std::to_string(run_tile));
      return outcome.exit_code();
    }
    if (*run) {
      if (run_out.empty()) throw owt::UsageError("run: -o <outdir> is required");
      owt::RunParams rp;
      rp.input = run_input;
      rp.output_dir = run_out;
      rp.ingest = ingest_params(run_aoi, common.threads);
      rp.remesh = remesh_params;
      rp.simplify = simplify_params;
      rp.simplify_enabled = !run_no_simplify;
      rp.keep_dense = run_keep_dense;
      rp.bare_earth = bare_earth;
      rp.segment = segment_params;
      rp.texture = texture_params;
      rp.formats = owt::parse_formats(run_formats);
      rp.threads = common.threads;
      rp.overwrite = overwrite;
      const owt::RunOutcome outcome = owt::run_pipeline(rp);
      owt::log_info("run: wrote " + run_out +
                    " (remeshed.ply, segmented.ply, textured.*, buildings/<id>/model.* and planes.*, buildings.city.json, report.json)");
      return outcome.exit_code();
    }
  } catch (const owt::InputError& e) {
    std::fprintf(stderr, "owtbuild: error: %s\n", e.what());
    return 1;
  } catch (const owt::UsageError& e) {
    std::fprintf(stderr, "owtbuild: error: %s\n", e.what());
    return 1;
  } catch (const std::bad_alloc&) {
    const std::string& input = *info ? info_input : *rem ? rem_input : *seg ? seg_input : *tex ? tex_input
                             : *run ? run_input : *eval ? eval_result : synth_out;
    std::fprintf(stderr, "owtbuild: error: %s: out of memory (budget %s; lower --max-memory or crop with --aoi)\n",
                 input.c_str(), owt::format_bytes(owt::memory_budget_bytes()).c_str());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "owtbuild: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
