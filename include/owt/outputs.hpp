#pragma once
/// The run's viewer outputs as reported stages: 3D Tiles (`tiles/tileset.json`), OpenFlight
/// (`buildings/<id>/model.flt`, `site.flt`) and `report.html`, and the `--formats` selection.
/// Paths are relative to the run folder and mapped through `out` (an OutputDir's path()).
#include <owt/georef.hpp>
#include <owt/image.hpp>
#include <owt/lod.hpp>
#include <owt/report.hpp>
#include <owt/report_html.hpp>
#include <owt/source.hpp>
#include <owt/texture.hpp>
#include <owt/tileset.hpp>

#include <functional>
#include <string>
#include <vector>

namespace owt {

/// Which outputs a run writes (all by default). PLY files and report.json are always written.
struct OutputFormats {
  bool glb = true, obj = true, cityjson = true, tiles = true, flt = true, html = true;
};

/// Parses a comma-separated list of glb, obj, cityjson, 3dtiles, flt, html (or "all").
/// Throws UsageError for an unknown or empty entry.
OutputFormats parse_formats(const std::string& list);
/// The list form ("glb,obj,cityjson,3dtiles,flt,html").
std::string formats_string(const OutputFormats& f);

using OutPath = std::function<std::string(const std::string&)>;

/// 3D Tiles as a reported stage ("3dtiles"): writes `tiles/tileset.json` and
/// `tiles/patch_coarse.glb` (make_coarse_patch of `textured`, when given). Building tiles point at
/// `../buildings/<id>/model.glb` and the patch at `../textured.glb`, which the run wrote; with
/// `move_content` those GLBs are moved under `tiles/` first (a run that writes 3D Tiles but not
/// GLB). `buildings` is report.json's array; `models` gives each model's bounds. A run without
/// georeference gets a warning and no tileset. Returns the number of building tiles.
std::size_t tiles_stage(const Georef& georef, const std::vector<BuildingModel>& models,
                        const nlohmann::json& buildings, TexturedMesh* textured, bool move_content,
                        const CoarsePatchParams& params, const OutPath& out, RunReport& report);

/// OpenFlight as a reported stage ("openflight"): `buildings/<id>/model.flt` from each written
/// model (`buildings/<id>/model.obj`, its atlas PNG beside it) and `site.flt` referencing them.
/// Returns the number of building files.
std::size_t openflight_stage(const std::vector<BuildingModel>& models, const OutPath& out, RunReport& report);

/// Removes the files of formats not selected from a run folder written with every format
/// (`dir` = the staging folder): OBJ (+ .mtl, and atlas PNGs unless OpenFlight uses them), GLB
/// (unless moved under tiles/), CityJSON.
void remove_unselected_outputs(const std::string& dir, const OutputFormats& formats);

/// report.html as a reported stage ("html"): renders the pictures of every building (the
/// model's GLB, else its OBJ) and of the source, and writes the page for `report_json`.
void html_stage(const nlohmann::json& report_json, const Source& source, const PictureParams& params, const OutPath& out,
                RunReport& report);

/// Every viewer output of a run for `formats`, after the lod stage wrote the models (`models`,
/// report.extra["buildings"]) into the staging folder `staging_dir` (paths through `out`):
/// tiles_stage, openflight_stage, html_stage (for the report as it is at that point), then
/// remove_unselected_outputs. `threads` as elsewhere (0 = all cores).
void write_viewer_outputs(const OutputFormats& formats, const Georef& georef, const std::vector<BuildingModel>& models,
                          TexturedMesh* textured, const Source& source, const std::string& staging_dir,
                          const OutPath& out, int threads, RunReport& report);

}  // namespace owt
