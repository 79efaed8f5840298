#pragma once
/// Judging a run on real data without truth (issue 10, part 3): a hand-made reference of the
/// whole buildings one sees in renders of a capture (data/real/<sample>/reference.geojson:
/// approximate footprints in the run's local frame, roof type, whether the capture holds the
/// whole building), and the matching of a run's building instances against it: each reference
/// building found, merged, split or missed; each instance matched or not in the reference.
/// Definitions: docs/quality.md, "Real data against a hand-made reference".
#include <owt/soup.hpp>

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace owt {

struct ReferenceBuilding {
  std::string id;                                ///< the reference's own name ("B", "north hall")
  std::vector<std::array<double, 2>> footprint;  ///< outer ring in the local frame (m), >= 3 points
  std::string roof;                              ///< "flat", "gable", "shed", "hip", "curved", ...
  bool whole = true;  ///< false: the capture's edge cuts it (its model should be `partial`)
  std::string note;
};

/// Reads a reference: a GeoJSON FeatureCollection whose features are Polygons (the outer ring is
/// used) with properties "id" (string), "roof" (string) and optionally "whole" (bool, default
/// true) and "note". Coordinates are the local frame of the run (the frame of report.json).
/// Throws InputError naming the file and the problem (bad JSON, no features, a feature without
/// a polygon of >= 3 finite points, a missing id, two features with one id).
std::vector<ReferenceBuilding> read_reference(const std::string& path);

struct ReferenceMatchParams {
  double cell = 0.25;           ///< raster cell (m) of the footprint overlaps; > 0
  double found_share = 0.5;     ///< an instance covering this share of a reference building has found it
  double touch_share = 0.1;     ///< an instance covering at least this share takes part in a split
  double inside_share = 0.25;   ///< an instance with less of its footprint inside any reference building is not in the reference
};

enum class ReferenceMatch { found, merged, split, missed };
const char* to_string(ReferenceMatch m);

struct ReferenceBuildingMatch {
  ReferenceMatch match = ReferenceMatch::missed;
  int instance = -1;                 ///< found / merged: the covering instance
  std::vector<int> instances;        ///< every instance covering >= touch_share of it
  double area = 0;                   ///< rasterised reference footprint area (m²)
  double best_share = 0;             ///< largest share of it one instance covers
};

struct InstanceMatch {
  int instance = 0;
  double area = 0;           ///< rasterised footprint area of the instance (m²)
  double inside_share = 0;   ///< share of it inside some reference building
  bool in_reference = false; ///< inside_share >= inside_share threshold
};

struct ReferenceComparison {
  std::vector<ReferenceBuildingMatch> buildings;  ///< one per reference building, in order
  std::vector<InstanceMatch> instances;           ///< one per instance id 0 .. n-1
};

/// The XY footprint of every building instance of a segmented surface: the union of its faces
/// projected to the ground plane (so roofs, not walls, make its area), as cell indices of a
/// grid of `cell` metres. `building[f]` is face f's instance (-1 = none).
std::vector<std::vector<int64_t>> instance_footprints(const TriangleSoup& surface, const std::vector<int32_t>& building,
                                                      double cell);

/// Matches instance footprints (from instance_footprints, same cell) against the reference.
/// Throws UsageError for bad parameters.
ReferenceComparison compare_with_reference(const std::vector<ReferenceBuilding>& reference,
                                           const std::vector<std::vector<int64_t>>& instance_cells,
                                           const ReferenceMatchParams& params = {});

/// `owtbuild eval <run folder> --truth <reference.geojson>`: reads the run's segmented.ply and
/// report.json, matches the reference buildings whose footprint centre lies in the run's XY
/// extent (the others are listed as outside the run: a run over an AOI), and adds per reference building the status, method and distances of
/// the matched instance's model, with a summary against the issue-10 targets. Throws InputError.
nlohmann::json evaluate_against_reference(const std::string& run_dir, const std::string& reference_path,
                                          const ReferenceMatchParams& params = {});

}  // namespace owt
