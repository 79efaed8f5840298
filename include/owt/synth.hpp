#pragma once
/// `owtbuild synth`: a generator of iTwin-Capture-like sample insets with exact ground truth.
///
/// Writes under `dir`:
///   production/metadata.xml, production/Data/Tile_+XXX_+YYY/Tile_+XXX_+YYY.{obj,mtl} + _0.jpg
///   bare_earth.obj                       bare ground (no buildings), noisy
///   truth/truth.json                     format "owtbuild-eval-truth/1" (see docs/formats.md)
///   truth/building_<id>.obj              closed true solids, one polygon per planar face
///   truth/terrain.obj, truth/terrain_visible.obj   whole ground / ground minus footprints
///   truth/labels.json                    per production face: tile, face, class (0 ground, 1 building)
/// Deterministic per (seed, preset).
#include <owt/vec.hpp>

#include <nlohmann/json_fwd.hpp>

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <string>

namespace owt {

struct SynthParams {
  uint64_t seed = 1;
  /// "tiny" (a few thousand faces, for unit tests), "easy" (~100k), "hard" (~200k, more defects,
  /// steeper terrain, complex footprints), "bench" (~1M faces), "site" (a whole capture site of
  /// `size` metres, rolling terrain, tens to hundreds of buildings on a jittered grid).
  std::string preset = "easy";
  /// "site" only: side of the square domain in metres (0 = 120); one building per 20 m grid node
  /// (jittered), so buildings straddle processing-tile borders at multiples of 20 m.
  double size = 0;
  int threads = 0;  ///< worker threads (0 = all cores); the output does not depend on it
};

struct SynthSummary {
  std::size_t faces = 0, vertices = 0;
  int tiles = 0, buildings = 0;
  std::size_t flipped = 0, hole_faces = 0, bowties = 0, floaters = 0, sinkers = 0;
  std::size_t holes = 0;         ///< number of holes (hole_faces faces removed in all)
  std::size_t bowtie_faces = 0;  ///< faces removed to make the bowtie vertices (not in hole_faces)
  std::size_t defect_faces = 0;  ///< faces of floaters and sinkers (class 3 in labels.json)
};

/// Throws UsageError for an unknown preset; std::runtime_error when the directory can't be written.
SynthSummary write_synth_inset(const std::string& dir, const SynthParams& params);

/// Evaluates one of synth's colour functions, as described in truth.json
/// ({"fn": "owt-brick" | "owt-roof-tiles" | "owt-membrane" | "owt-ground" | "owt-plain",
/// "params": {...}}), at a 3D point of the surface (local frame). Returns linear RGB in [0,1]
/// (the value written to the 8-bit atlas is round(255 * c)). Throws UsageError for an unknown
/// fn or missing parameters (e.g. the functions of another generator).
std::array<float, 3> synth_true_colour(const nlohmann::json& colour, const Vec3& p);

/// The same colour function parsed once (for millions of evaluations): throws UsageError like
/// synth_true_colour when `colour` is not one of synth's functions.
std::function<std::array<float, 3>(const Vec3&)> synth_colour_function(const nlohmann::json& colour);

}  // namespace owt
