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
#include <cstdint>
#include <string>

namespace owt {

struct SynthParams {
  uint64_t seed = 1;
  /// "tiny" (a few thousand faces, for unit tests), "easy" (~100k), "hard" (~200k, more defects,
  /// steeper terrain, complex footprints), "bench" (~1M faces).
  std::string preset = "easy";
  int threads = 0;
};

struct SynthSummary {
  std::size_t faces = 0, vertices = 0;
  int tiles = 0, buildings = 0;
  std::size_t flipped = 0, hole_faces = 0, bowties = 0, floaters = 0, sinkers = 0;
};

/// Throws UsageError for an unknown preset; std::runtime_error when the directory can't be written.
SynthSummary write_synth_inset(const std::string& dir, const SynthParams& params);

}  // namespace owt
