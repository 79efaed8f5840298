#pragma once
/// report.html: a self-contained visual QA page of a run (no network; pictures inline as data:
/// URIs), one card per building with pictures of the source around it and of its model from the
/// same viewpoints (rendered with owt/render.hpp), its status, reason and figures; the run's
/// stages with timings, and every warning.
#include <owt/image.hpp>
#include <owt/soup.hpp>
#include <owt/source.hpp>

#include <nlohmann/json.hpp>

#include <functional>
#include <string>
#include <vector>

namespace owt {

/// Pictures of one building: PNG bytes per viewpoint, source and model side by side.
struct BuildingPictures {
  int id = -1;
  std::vector<std::string> view_names;  ///< e.g. "south-west"
  std::vector<std::string> source_png, model_png;
};

struct PictureParams {
  int views = 2;  ///< viewpoints per building
  int width = 320, height = 240;
  int threads = 0;  ///< 0 = all cores
};

/// Renders the pictures of every building of `buildings` (report.json's array: objects with
/// "id" and "status") whose model file exists (`model_path(id)`, a .glb or .obj readable by
/// read_input's readers): the model, and the run's input (`source`, its shared ray caster and
/// decoded textures) from the same cameras (views_around the model's bounding box). Buildings
/// without a model get no pictures. Throws InputError when a model file cannot be read.
std::vector<BuildingPictures> render_building_pictures(const Source& source, const nlohmann::json& buildings,
                                                       const std::function<std::string(int)>& model_path,
                                                       const PictureParams& params = {});

/// The page for a report (the JSON written as report.json: "parameters", "stages", "buildings",
/// "georeference", ...) and the buildings' pictures. Every text from the report is HTML-escaped.
std::string report_html(const nlohmann::json& report, const std::vector<BuildingPictures>& pictures);

/// Writes report_html(...) to `path` atomically.
void write_report_html(const std::string& path, const nlohmann::json& report,
                       const std::vector<BuildingPictures>& pictures);

}  // namespace owt
