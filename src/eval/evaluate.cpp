/// `owtbuild eval`: picks the measures for a result (remeshed mesh, segmented PLY, run output
/// folder with low-poly buildings), reads the truth, and assembles the JSON of docs/quality.md.
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/image.hpp>
#include <owt/synth.hpp>
#include <owt/texture.hpp>
#include <owt/io.hpp>
#include <owt/json_text.hpp>
#include <owt/reference.hpp>

#include "measure/nearest.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

namespace owt {
namespace fs = std::filesystem;

namespace {

nlohmann::json stats_json(const DistanceStats& s) {
  return {{"mean", json_number(s.mean)}, {"rms", json_number(s.rms)},       {"median", json_number(s.median)},
          {"p90", json_number(s.p90)},   {"p95", json_number(s.p95)},       {"max", json_number(s.max)},
          {"samples", s.samples}};
}

nlohmann::json distance_json(const SymmetricDistance& d, const std::string& a, const std::string& b) {
  return {{a + "_to_" + b, stats_json(d.a_to_b)},
          {b + "_to_" + a, stats_json(d.b_to_a)},
          {"both", stats_json(d.both)},
          {"hausdorff", json_number(std::max(d.a_to_b.max, d.b_to_a.max))}};
}

std::string lower_ext(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return e;
}

const std::vector<int32_t>* find_property(const PlyMesh& m, const std::string& name) {
  for (const auto& [n, v] : m.face_int_properties)
    if (n == name) return &v;
  return nullptr;
}

/// Keeps the faces of `soup` (and the matching entries of each property) whose centroid lies in
/// the truth domain. Returns the number of faces removed.
std::size_t crop_to_domain(const Truth& truth, TriangleSoup& soup, std::vector<std::vector<int32_t>*> props) {
  if (!truth.has_domain) return 0;
  const auto& d = truth.domain;
  if (props.empty()) return crop_xy(soup, d[0], d[1], d[2], d[3]);
  TriangleSoup kept;
  kept.positions = soup.positions;
  kept.materials = soup.materials;
  std::vector<std::vector<int32_t>> kept_props(props.size());
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    const Vec3 c = (soup.corner(f, 0) + soup.corner(f, 1) + soup.corner(f, 2)) / 3.0;
    if (!(c.x >= d[0] && c.x <= d[2] && c.y >= d[1] && c.y <= d[3])) continue;
    kept.triangles.push_back(soup.triangles[f]);
    if (soup.has_materials()) kept.face_material.push_back(soup.face_material[f]);
    if (soup.has_uvs()) kept.corner_uvs.insert(kept.corner_uvs.end(), soup.corner_uvs.begin() + 3 * f,
                                               soup.corner_uvs.begin() + 3 * f + 3);
    for (std::size_t k = 0; k < props.size(); ++k) kept_props[k].push_back((*props[k])[f]);
  }
  const std::size_t removed = soup.num_faces() - kept.num_faces();
  compact_vertices(kept);
  soup = std::move(kept);
  for (std::size_t k = 0; k < props.size(); ++k) *props[k] = std::move(kept_props[k]);
  return removed;
}

/// Distance and single-sidedness of a (cropped) result against the true visible surface.
void surface_measures(const TriangleSoup& result, const TriangleSoup& truth_surface, const EvalParams& params,
                      nlohmann::json& out) {
  const SymmetricDistance d = symmetric_distance(result, truth_surface, params.distance);
  out["distance"] = distance_json(d, "result", "truth");
  const double ra = result.area(), ta = truth_surface.area();
  out["area"] = {{"result_m2", json_number(ra)}, {"truth_m2", json_number(ta)}, {"ratio", json_number(ta > 0 ? ra / ta : NAN)}};
}

nlohmann::json ground_json(const GroundSegmentationStats& g) {
  nlohmann::json conf = nlohmann::json::array();
  for (const auto& row : g.confusion) conf.push_back({json_number(row[0]), json_number(row[1]), json_number(row[2])});
  return {{"building_accuracy", json_number(g.building_accuracy)},
          {"iou_building", json_number(g.iou_building)},
          {"accuracy", json_number(g.accuracy)},
          {"iou_ground", json_number(g.iou_ground)},
          {"area_m2", json_number(g.area)},
          {"confusion_m2", conf},
          {"confusion_classes", {"ground", "building", "other"}}};
}

nlohmann::json plane_json(const PlaneSegmentationStats& p) {
  nlohmann::json faces = nlohmann::json::array();
  for (const auto& f : p.faces)
    faces.push_back({{"building", f.building},
                     {"face", f.face},
                     {"type", f.type},
                     {"area_m2", json_number(f.area)},
                     {"segment", f.best_segment},
                     {"overlap_m2", json_number(f.overlap)},
                     {"segment_area_m2", json_number(f.segment_area)},
                     {"matched", f.matched}});
  return {{"true_faces", p.true_faces},     {"matched_faces", p.matched_faces}, {"segments", p.segments},
          {"matched_segments", p.matched_segments}, {"recall", json_number(p.recall)}, {"precision", json_number(p.precision)},
          {"faces", faces}};
}

nlohmann::json texture_stats_json(const TextureStats& s) {
  return {{"psnr_db", s.covered ? json_number(s.psnr) : nlohmann::json(nullptr)},
          {"mae", s.covered ? json_number(s.mae) : nlohmann::json(nullptr)},
          {"coverage", s.scored ? json_number(s.coverage) : nlohmann::json(nullptr)},
          {"samples", s.samples},
          {"scored", s.scored},
          {"covered", s.covered}};
}

TextureEvalParams texture_params(const EvalParams& params) {
  TextureEvalParams tp;
  tp.samples_per_m2 = params.distance.samples_per_m2;
  tp.max_samples = params.distance.max_samples;
  tp.seed = params.distance.seed;
  tp.threads = params.distance.threads;
  return tp;
}

/// Texture measures of a textured mesh against coloured true surfaces (docs/quality.md
/// "Texture"). When the truth's colour functions cannot be evaluated (another generator's) or
/// the mesh has no texture: {"measurable": false, "reason": ...} and a warning.
nlohmann::json texture_json(const TriangleSoup& mesh, const std::function<ColouredSurface()>& make_truth,
                            const TextureEvalParams& tp, std::vector<std::string>& warnings) {
  auto not_measurable = [&](const std::string& reason) {
    warnings.push_back("texture: " + reason);
    return nlohmann::json{{"measurable", false}, {"reason", reason}};
  };
  if (!mesh.has_uvs()) return not_measurable("the mesh has no texture coordinates");
  std::vector<Image> textures;
  try {
    textures = load_textures(mesh);
  } catch (const std::exception& e) {
    return not_measurable(std::string("its textures cannot be read: ") + e.what());
  }
  if (std::none_of(textures.begin(), textures.end(), [](const Image& i) { return !i.empty(); }))
    return not_measurable("the mesh has no texture image");
  ColouredSurface truth;
  try {
    truth = make_truth();
  } catch (const UsageError& e) {
    return not_measurable(e.what());
  }
  const TextureQuality q = texture_quality(mesh, textures, truth, tp);
  nlohmann::json out = texture_stats_json(q.all);
  out["measurable"] = true;
  out["max_distance"] = json_number(tp.max_distance);
  nlohmann::json classes = nlohmann::json::object();
  for (const auto& [name, st] : q.classes) classes[name] = texture_stats_json(st);
  out["classes"] = classes;
  return out;
}

TriangleSoup read_mesh(const std::string& path, std::vector<std::string>& warnings) {
  IngestParams ip;
  ip.check_textures = false;
  Ingested in = read_input(path, ip);
  warnings.insert(warnings.end(), in.warnings.begin(), in.warnings.end());
  return std::move(in.soup);
}

nlohmann::json evaluate_surface(const std::string& path, TriangleSoup soup, const PlyMesh* ply, bool segment,
                                bool texture, const Truth& truth, const EvalParams& params,
                                std::vector<std::string>& warnings) {
  nlohmann::json out;
  out["what"] = segment ? "segment" : texture ? "texture" : "remesh";
  std::vector<int32_t> label, seg;
  std::vector<std::vector<int32_t>*> props;
  bool has_segment = false;
  if (segment) {
    const std::vector<int32_t>* l = ply ? find_property(*ply, "label") : nullptr;
    if (!l) throw InputError(path, "no int face property 'label' (expected a segmented PLY)");
    label = *l;
    props.push_back(&label);
    if (const std::vector<int32_t>* s = find_property(*ply, "segment")) {
      seg = *s;
      has_segment = true;
      props.push_back(&seg);
    }
  }
  const std::size_t faces_in = soup.num_faces();
  const std::size_t cropped = crop_to_domain(truth, soup, props);
  out["faces"] = faces_in;
  out["faces_outside_domain"] = cropped;
  if (soup.num_faces() == 0) throw InputError(path, "no face inside the truth domain");
  TriangleSoup terrain = load_true_terrain(truth);
  TriangleSoup buildings = true_building_surfaces(truth);
  TriangleSoup visible = terrain;
  append_soup(visible, buildings);
  if (visible.num_faces() == 0) throw InputError(truth.dir, "the truth has neither terrain nor building walls/roofs");
  surface_measures(soup, visible, params, out);
  if (texture) out["texture"] = texture_json(soup, [&] { return true_coloured_surface(truth); }, texture_params(params), warnings);
  if (segment) {
    out["ground_segmentation"] = ground_json(ground_segmentation(soup, label, buildings, terrain, params.segmentation));
    if (has_segment)
      out["plane_segmentation"] = plane_json(plane_segmentation(soup, seg, truth, params.segmentation));
    else
      out["plane_segmentation"] = nullptr;
  }
  return out;
}

/// The model file of one building folder: model.obj, else model.glb / model.gltf.
std::string model_file(const fs::path& dir) {
  for (const char* name : {"model.obj", "model.glb", "model.gltf"}) {
    std::error_code ec;
    if (fs::is_regular_file(dir / name, ec)) return (dir / name).string();
  }
  return {};
}

nlohmann::json evaluate_lod(const std::string& path, const Truth& truth, const EvalParams& params,
                            std::vector<std::string>& warnings) {
  const fs::path root = fs::path(path) / "buildings";
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw InputError(path, "no buildings/ folder (expected a run output folder)");
  std::vector<std::pair<std::string, std::string>> models;  // id, file
  for (const auto& entry : fs::directory_iterator(root, ec)) {
    if (!entry.is_directory()) continue;
    const std::string file = model_file(entry.path());
    if (!file.empty()) models.emplace_back(entry.path().filename().string(), file);
  }
  std::sort(models.begin(), models.end());
  if (models.empty()) throw InputError(root.string(), "no <id>/model.obj or model.glb");
  if (truth.buildings.empty()) throw InputError(truth.dir, "the truth has no buildings");

  std::vector<TriangleSoup> solids;
  std::vector<Box3> boxes;
  for (const TrueBuilding& b : truth.buildings) {
    solids.push_back(true_building_solid(b));
    boxes.push_back(solids.back().bbox());
  }
  nlohmann::json list = nlohmann::json::array();
  std::vector<int> hits(truth.buildings.size(), 0);
  double sum_rms = 0, max_h = 0;
  std::size_t evaluated = 0;
  for (const auto& [id, file] : models) {
    TriangleSoup model;
    try {
      model = read_mesh(file, warnings);
    } catch (const InputError& e) {  // one unreadable model does not hide the others
      list.push_back({{"id", id}, {"file", file}, {"error", e.what()}});
      continue;
    }
    nlohmann::json jb = {{"id", id}, {"file", file}, {"triangles", model.num_faces()}};
    if (model.num_faces() == 0 || !(model.area() > 0)) {
      jb["error"] = "empty model";
      list.push_back(jb);
      continue;
    }
    // The true building it stands for: largest XY box overlap, else nearest box centre.
    const Box3 mb = model.bbox();
    std::size_t best = 0;
    double best_overlap = -1, best_dist = INFINITY;
    for (std::size_t k = 0; k < boxes.size(); ++k) {
      const double ox = std::min(mb.max.x, boxes[k].max.x) - std::max(mb.min.x, boxes[k].min.x);
      const double oy = std::min(mb.max.y, boxes[k].max.y) - std::max(mb.min.y, boxes[k].min.y);
      const double ov = ox > 0 && oy > 0 ? ox * oy : 0;
      const double dist = norm((mb.min + mb.max) * 0.5 - (boxes[k].min + boxes[k].max) * 0.5);
      if (ov > best_overlap || (ov == best_overlap && dist < best_dist)) best = k, best_overlap = ov, best_dist = dist;
    }
    const SymmetricDistance d = symmetric_distance(model, solids[best], params.distance);
    ++hits[best];
    jb["truth_id"] = truth.buildings[best].id;
    jb["distance"] = distance_json(d, "model", "truth");
    jb["hausdorff"] = json_number(std::max(d.a_to_b.max, d.b_to_a.max));
    jb["polygons"] = count_planar_regions(model);
    jb["true_polygons"] = truth.buildings[best].faces.size();
    jb["area_m2"] = json_number(model.area());
    jb["true_area_m2"] = json_number(solids[best].area());
    if (model.has_uvs()) {
      // Every model sample is scored against its matched building (a model may deviate from it).
      TextureEvalParams tp = texture_params(params);
      tp.max_distance = std::numeric_limits<double>::infinity();
      const TrueBuilding& tb = truth.buildings[best];
      jb["texture"] = texture_json(model, [&] { return true_coloured_building(tb); }, tp, warnings);
    }
    sum_rms += d.both.rms;
    max_h = std::max(max_h, std::max(d.a_to_b.max, d.b_to_a.max));
    ++evaluated;
    list.push_back(jb);
  }
  nlohmann::json missing = nlohmann::json::array();
  for (std::size_t k = 0; k < hits.size(); ++k)
    if (hits[k] == 0) missing.push_back(truth.buildings[k].id);
  return {{"what", "lod"},
          {"models", models.size()},
          {"evaluated", evaluated},
          {"truth_buildings", truth.buildings.size()},
          {"truth_buildings_without_model", missing},
          {"mean_rms", json_number(evaluated ? sum_rms / static_cast<double>(evaluated) : NAN)},
          {"max_hausdorff", json_number(evaluated ? max_h : NAN)},
          {"buildings", list}};
}

}  // namespace

/// The retextured patch of a run folder: textured.obj, else textured.glb; empty when none.
std::string textured_file(const fs::path& dir) {
  for (const char* name : {"textured.obj", "textured.glb"}) {
    std::error_code ec;
    if (fs::is_regular_file(dir / name, ec)) return (dir / name).string();
  }
  return {};
}

/// True when a mesh file carries texture coordinates and at least one textured material.
bool is_textured(const TriangleSoup& soup) {
  return soup.has_uvs() && std::any_of(soup.materials.begin(), soup.materials.end(), [](const Material& m) { return m.textured(); });
}

nlohmann::json evaluate(const std::string& result_path, const EvalParams& params) {
  const std::string& what = params.what;
  if (what != "auto" && what != "remesh" && what != "segment" && what != "lod" && what != "texture" &&
      what != "reference")
    throw UsageError("eval: unknown measure set '" + what + "' (use auto, remesh, segment, lod, texture or reference)");
  std::error_code ec;
  if (!fs::exists(result_path, ec)) throw InputError(result_path, "no such file or directory");
  // A hand-made real-data reference (data/real/<sample>/reference.geojson) instead of a truth.
  const bool reference = what == "reference" || (what == "auto" && lower_ext(params.truth_dir) == ".geojson");
  if (reference) {
    if (!fs::is_directory(result_path, ec))
      throw UsageError("eval: a reference needs a run output folder, got the file " + result_path);
    return evaluate_against_reference(result_path, params.truth_dir);
  }
  const Truth truth = read_truth(params.truth_dir);
  const bool is_dir = fs::is_directory(result_path, ec);
  nlohmann::json out;
  std::vector<std::string> warnings;
  std::string mesh_path = result_path;
  if (is_dir && what == "texture") {
    mesh_path = textured_file(result_path);
    if (mesh_path.empty()) throw InputError(result_path, "no textured.obj or textured.glb (expected a run or texture output folder)");
  }
  const bool folder_lod = is_dir && (what == "lod" || (what == "auto" && fs::is_directory(fs::path(result_path) / "buildings", ec)));
  if (folder_lod) {
    out = evaluate_lod(result_path, truth, params, warnings);
    // A run folder also holds the retextured remeshed patch: its texture measures (no distances;
    // `--what texture` gives those too).
    const std::string patch = what == "auto" ? textured_file(result_path) : std::string();
    if (!patch.empty()) {
      TriangleSoup soup = read_mesh(patch, warnings);
      crop_to_domain(truth, soup, {});
      nlohmann::json tj = texture_json(soup, [&] { return true_coloured_surface(truth); }, texture_params(params), warnings);
      tj["file"] = patch;
      out["textured_patch"] = tj;
    }
  } else if (is_dir && what != "texture") {
    if (what == "auto") {
      mesh_path = textured_file(result_path);
      if (mesh_path.empty())
        throw InputError(result_path, "neither buildings/ nor textured.obj (expected a run or texture output folder)");
      out = evaluate_surface(mesh_path, read_mesh(mesh_path, warnings), nullptr, false, true, truth, params, warnings);
    } else {
      throw UsageError("eval: '" + what + "' needs a mesh file, got the folder " + result_path);
    }
  } else {
    if (!is_dir && what == "lod") throw UsageError("eval: 'lod' needs a run output folder, got the file " + result_path);
    if (lower_ext(mesh_path) == ".ply") {
      PlyMesh ply = read_ply(mesh_path, &warnings);
      const bool segment = what == "segment" || (what == "auto" && find_property(ply, "label"));
      TriangleSoup soup = std::move(ply.soup);
      const bool texture = what == "texture" || (what == "auto" && !segment && is_textured(soup));
      out = evaluate_surface(mesh_path, std::move(soup), &ply, segment, texture, truth, params, warnings);
    } else {
      if (what == "segment") throw InputError(mesh_path, "a segmented result must be a PLY with a 'label' face property");
      TriangleSoup soup = read_mesh(mesh_path, warnings);
      const bool texture = what == "texture" || (what == "auto" && is_textured(soup));
      out = evaluate_surface(mesh_path, std::move(soup), nullptr, false, texture, truth, params, warnings);
    }
  }
  if (mesh_path != result_path) out["mesh"] = mesh_path;
  out["warnings"] = warnings;
  out["result"] = result_path;
  out["truth"] = truth.dir;
  if (truth.has_domain) out["domain"] = {truth.domain[0], truth.domain[1], truth.domain[2], truth.domain[3]};
  out["params"] = {{"samples_per_m2", params.distance.samples_per_m2},
                   {"max_samples", params.distance.max_samples},
                   {"seed", params.distance.seed},
                   {"tolerance", params.segmentation.tolerance},
                   {"min_face_area", params.segmentation.min_face_area},
                   {"min_segment_area", params.segmentation.min_segment_area}};
  return out;
}

}  // namespace owt
