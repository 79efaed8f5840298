// Viewer outputs of a run as reported stages (3D Tiles, OpenFlight, report.html) and --formats.
#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/log.hpp>
#include <owt/openflight.hpp>
#include <owt/output.hpp>
#include <owt/outputs.hpp>
#include <owt/raycast.hpp>

#include <filesystem>
#include <fstream>
#include <sstream>

namespace owt {

namespace fs = std::filesystem;

OutputFormats parse_formats(const std::string& list) {
  OutputFormats f{false, false, false, false, false, false};
  std::stringstream in(list);
  std::string item;
  bool any = false;
  while (std::getline(in, item, ',')) {
    if (item == "all") f = OutputFormats{};
    else if (item == "glb") f.glb = true;
    else if (item == "obj") f.obj = true;
    else if (item == "cityjson") f.cityjson = true;
    else if (item == "3dtiles") f.tiles = true;
    else if (item == "flt") f.flt = true;
    else if (item == "html") f.html = true;
    else throw UsageError("--formats '" + list + "': unknown format '" + item + "' (glb, obj, cityjson, 3dtiles, flt, html, all)");
    any = true;
  }
  if (!any) throw UsageError("--formats '" + list + "': empty list");
  return f;
}

std::string formats_string(const OutputFormats& f) {
  std::string s;
  auto add = [&](bool on, const char* name) {
    if (!on) return;
    if (!s.empty()) s += ",";
    s += name;
  };
  add(f.glb, "glb");
  add(f.obj, "obj");
  add(f.cityjson, "cityjson");
  add(f.tiles, "3dtiles");
  add(f.flt, "flt");
  add(f.html, "html");
  return s;
}

namespace {

void move_file(const std::string& from, const std::string& to) {
  std::error_code ec;
  fs::create_directories(fs::path(to).parent_path(), ec);
  fs::rename(from, to);
}

}  // namespace

std::size_t tiles_stage(const Georef& georef, const std::vector<BuildingModel>& models, const nlohmann::json& buildings,
                        TexturedMesh* textured, bool move_content, const CoarsePatchParams& params, const OutPath& out,
                        RunReport& report) {
  StageTimer timer("3dtiles");
  const std::size_t builds_before = RayCaster::builds();
  std::size_t tiles = 0;
  if (!georef.known()) {
    timer.report().warnings.push_back("3dtiles: the input has no georeference, no tileset written");
    log_warning(timer.report().warnings.back());
    report.stages.push_back(timer.finish());
    return 0;
  }
  TilesetInput in;
  in.georef = georef;
  for (const BuildingModel& m : models) {
    if (m.status == ModelStatus::failed || m.solid.num_faces() == 0) continue;
    const std::string glb = "buildings/" + std::to_string(m.id) + "/model.glb";
    std::error_code ec;
    if (!fs::exists(out(glb), ec)) continue;
    TilesetBuilding b;
    b.id = m.id;
    b.status = to_string(m.status);
    b.reason = m.reason;
    b.box = m.solid.bbox();
    if (buildings.is_array())
      for (const nlohmann::json& j : buildings)
        if (j.value("id", -1) == m.id) b.figures = j;
    if (b.figures.contains("status")) b.status = b.figures["status"].get<std::string>();
    if (b.status == "failed") continue;
    if (move_content) {
      move_file(out(glb), out("tiles/buildings/" + std::to_string(m.id) + ".glb"));
      b.uri = "buildings/" + std::to_string(m.id) + ".glb";
    } else {
      b.uri = "../" + glb;
    }
    in.buildings.push_back(std::move(b));
    ++tiles;
  }
  std::error_code ec;
  if (textured && textured->soup.num_faces() > 0 && fs::exists(out("textured.glb"), ec)) {
    CoarsePatch coarse = make_coarse_patch(textured->soup, textured->pages, params);
    write_glb(out("tiles/patch_coarse.glb"), coarse.soup);
    TilesetPatch p;
    p.coarse_uri = "patch_coarse.glb";
    if (move_content) {
      move_file(out("textured.glb"), out("tiles/textured.glb"));
      p.fine_uri = "textured.glb";
    } else {
      p.fine_uri = "../textured.glb";
    }
    p.fine_box = textured->soup.bbox();
    p.coarse_box = coarse.soup.bbox();
    p.coarse_error = coarse.error;
    p.fine_faces = textured->soup.num_faces();
    p.coarse_faces = coarse.soup.num_faces();
    in.patch = p;
    timer.report().counts["patch_coarse_faces"] = p.coarse_faces;
    timer.report().counts["patch_coarse_error_m"] = p.coarse_error;
  }
  if (in.buildings.empty() && !in.patch) {
    timer.report().warnings.push_back("3dtiles: no building model and no patch, no tileset written");
    log_warning(timer.report().warnings.back());
    report.stages.push_back(timer.finish());
    return 0;
  }
  const nlohmann::json doc = make_tileset(in);
  write_atomically(out("tiles/tileset.json"), [&](const std::string& tmp) {
    std::ofstream o(tmp);
    o << doc.dump(1) << "\n";
    if (!o) throw std::runtime_error(tmp + ": write failed");
  });
  timer.report().counts["building_tiles"] = tiles;
  timer.report().counts["ray_caster_builds"] = RayCaster::builds() - builds_before;
  timer.report().counts["transform_max_error_m"] = doc["asset"]["extras"]["transform_max_error_m"];
  report.stages.push_back(timer.finish());
  log_info("3dtiles: " + std::to_string(tiles) + " building tiles" + (in.patch ? " and the patch" : ""));
  return tiles;
}

std::size_t openflight_stage(const std::vector<BuildingModel>& models, const OutPath& out, RunReport& report) {
  StageTimer timer("openflight");
  std::vector<std::string> files;
  std::size_t triangles = 0;
  for (const BuildingModel& m : models) {
    const std::string dir = "buildings/" + std::to_string(m.id) + "/";
    std::error_code ec;
    if (m.status == ModelStatus::failed || !fs::exists(out(dir + "model.obj"), ec)) continue;
    try {
      std::vector<std::string> warnings;
      const TriangleSoup soup = read_obj(out(dir + "model.obj"), &warnings);
      write_openflight(out(dir + "model.flt"), soup);
      files.push_back(dir + "model.flt");
      triangles += soup.num_faces();
    } catch (const std::exception& e) {
      timer.report().warnings.push_back("building " + std::to_string(m.id) + ": OpenFlight: " + e.what());
      log_warning(timer.report().warnings.back());
    }
  }
  if (!files.empty()) write_openflight_site(out("site.flt"), files);
  timer.report().counts = {{"files", files.size()}, {"triangles", triangles}};
  report.stages.push_back(timer.finish());
  return files.size();
}

void remove_unselected_outputs(const std::string& dir, const OutputFormats& f) {
  std::error_code ec;
  auto rm = [&](const fs::path& p) { fs::remove(p, ec); };
  const fs::path root(dir);
  if (!f.obj) {
    rm(root / "textured.obj");
    rm(root / "textured.mtl");
    for (const auto& e : fs::directory_iterator(root, ec))
      if (e.path().filename().string().rfind("textured_atlas", 0) == 0) rm(e.path());
  }
  if (!f.glb) rm(root / "textured.glb");
  if (!f.cityjson) rm(root / "buildings.city.json");
  if (fs::is_directory(root / "buildings", ec))
    for (const auto& b : fs::directory_iterator(root / "buildings", ec)) {
      if (!b.is_directory()) continue;
      if (!f.glb) rm(b.path() / "model.glb");
      if (!f.obj) {
        rm(b.path() / "model.obj");
        rm(b.path() / "model.mtl");
        if (!f.flt)
          for (const auto& e : fs::directory_iterator(b.path(), ec))
            if (e.path().filename().string().rfind("model_atlas", 0) == 0) rm(e.path());
      }
    }
}

void html_stage(const nlohmann::json& report_json, const Source& source, const PictureParams& params, const OutPath& out,
                RunReport& report) {
  StageTimer timer("html");
  const std::size_t builds_before = RayCaster::builds();
  auto model_path = [&](int id) {
    const std::string dir = "buildings/" + std::to_string(id) + "/";
    std::error_code ec;
    for (const std::string& p : {out(dir + "model.glb"), out("tiles/buildings/" + std::to_string(id) + ".glb"), out(dir + "model.obj")})
      if (fs::exists(p, ec)) return p;
    return std::string();
  };
  const nlohmann::json buildings = report_json.contains("buildings") ? report_json["buildings"] : nlohmann::json::array();
  const std::vector<BuildingPictures> pics = render_building_pictures(source, buildings, model_path, params);
  write_report_html(out("report.html"), report_json, pics);
  std::size_t n = 0;
  for (const BuildingPictures& p : pics) n += p.source_png.size() + p.model_png.size();
  timer.report().counts = {{"cards", buildings.size()}, {"pictures", n},
                           {"ray_caster_builds", RayCaster::builds() - builds_before}};
  report.stages.push_back(timer.finish());
}

void write_viewer_outputs(const OutputFormats& formats, const Georef& georef, const std::vector<BuildingModel>& models,
                          TexturedMesh* textured, const Source& source, const std::string& staging_dir,
                          const OutPath& out, int threads, RunReport& report) {
  const nlohmann::json buildings =
      report.extra.contains("buildings") ? report.extra["buildings"] : nlohmann::json::array();
  if (formats.tiles) {
    CoarsePatchParams cp;
    cp.threads = threads;
    tiles_stage(georef, models, buildings, textured, !formats.glb, cp, out, report);
  }
  if (formats.flt) openflight_stage(models, out, report);
  if (formats.html) {
    PictureParams pp;
    pp.threads = threads;
    html_stage(report.to_json(), source, pp, out, report);
  }
  remove_unselected_outputs(staging_dir, formats);
}

}  // namespace owt
