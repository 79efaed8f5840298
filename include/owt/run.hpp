#pragma once
/// The `owtbuild run` composition as a library call: ingest → diagnose → remesh → segment →
/// texture → plane atlas → low-poly models → outputs, with one Source (input soup, decoded
/// textures, one ray caster) shared by every stage that reads the input. The command line only
/// maps flags to RunParams; tests call run_pipeline directly.
#include <owt/io.hpp>
#include <owt/lod.hpp>
#include <owt/outputs.hpp>
#include <owt/remesh.hpp>
#include <owt/report.hpp>
#include <owt/segment.hpp>
#include <owt/simplify.hpp>
#include <owt/texture.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <cstddef>
#include <optional>
#include <vector>
#include <string>

namespace owt {

/// Everything that affects a run's output. Stage structs keep their own documented defaults;
/// `threads` is copied into every stage by run_pipeline.
struct RunParams {
  std::string input;       ///< production folder, metadata.xml, .3mx, tileset.json or one mesh file
  std::string output_dir;  ///< the run's output folder (staged, moved into place at the end)
  IngestParams ingest;     ///< AOI crop, texture header checks
  RemeshParams remesh;
  /// Simplification right after the remesh; every later stage runs on the simplified mesh.
  /// max_error 0 = half the remesh voxel.
  SimplifyParams simplify;
  bool simplify_enabled = true;  ///< false = later stages run on the dense remesh
  bool keep_dense = false;       ///< also write the dense remesh as remeshed_dense.ply
  std::string bare_earth;  ///< bare-earth mesh or GeoTIFF; empty = estimated from the mesh
  SegmentParams segment;
  TextureParams texture;   ///< the retextured patch and the model atlases (texel size, page size)
  LodParams lod;
  OutputFormats formats;   ///< which outputs to write (--formats; all by default)
  int threads = 0;         ///< worker threads for every stage (0 = all cores)
  /// Replace a non-empty output folder that is not an earlier owtbuild output (`--overwrite`).
  bool overwrite = false;
  /// Site tiles (owt/site.hpp): keep only the buildings whose footprint centre lies in this
  /// half-open square xmin,ymin,xmax,ymax; the others get no model, atlas or CityJSON object.
  std::optional<std::array<double, 4>> own_xy;
};

/// What a run produced.
struct RunOutcome {
  RunReport report;  ///< also written as <output_dir>/report.json
  std::size_t buildings = 0, ok = 0, partial = 0, fallback = 0, failed = 0;
  /// With own_xy: owned buildings whose faces reach the AOI border (cut by the halo).
  std::vector<int> cut_owned;
  /// CONTRACT.md's exit code: 0 when every building has a model, 3 when some failed (a run in
  /// which every building failed throws instead, see run_pipeline).
  int exit_code() const { return failed > 0 ? 3 : 0; }
};

/// Every parameter of `params` that affects the output, as report.json's "parameters".
nlohmann::json run_parameters_json(const RunParams& params);

/// Runs every stage and writes the outputs of CONTRACT.md into params.output_dir.
/// Before the first stage it checks the input, the bare earth and the output folder, and takes
/// the output folder (OutputDir: lock, staging beside it, refusal of a foreign non-empty folder
/// unless `overwrite`). Throws InputError for bad input (also: no surface after remeshing, every
/// building failed), UsageError for bad parameters or an unusable output folder; on any
/// exception or interrupt the output folder keeps its previous content and nothing new is left.
RunOutcome run_pipeline(const RunParams& params);

}  // namespace owt
