/// Truth folders ("owtbuild-eval-truth/1"): parsing truth.json, triangulating the true planar
/// polygons (ear clipping in their plane, so non-convex footprints and roofs are exact) and
/// assembling the true surfaces the measures compare against.
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/io.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>

namespace owt {
namespace fs = std::filesystem;

namespace {

constexpr const char* kTruthFormat = "owtbuild-eval-truth/1";
/// Ear clipping is quadratic (cubic at worst) in the corner count: bound it.
constexpr std::size_t kMaxPolygonCorners = 4096;

double polygon_area(const std::vector<Vec3>& p) { return 0.5 * norm(polygon_normal(p)); }

Vec3 read_point(const nlohmann::json& j, const std::string& file, const std::string& what) {
  if (!j.is_array() || j.size() != 3 || !j[0].is_number() || !j[1].is_number() || !j[2].is_number())
    throw InputError(file, what + ": a point must be [x, y, z] numbers");
  Vec3 p{j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
  if (!is_finite(p)) throw InputError(file, what + ": non-finite coordinate");
  return p;
}

std::string resolve_mesh(const nlohmann::json& j, const std::string& key, const std::string& dir,
                         const std::string& file) {
  if (!j.contains(key) || j[key].is_null()) return {};
  if (!j[key].is_string()) throw InputError(file, "terrain." + key + " must be a file name");
  const std::string path = (fs::path(dir) / j[key].get<std::string>()).lexically_normal().string();
  if (!path_is_inside(path, dir)) throw InputError(file, "terrain." + key + " escapes the truth folder");
  return path;
}

}  // namespace

Truth read_truth(const std::string& truth_dir) {
  if (truth_dir.empty()) throw UsageError("eval needs a truth folder (--truth <dir>)");
  fs::path given(truth_dir), json_path;
  std::error_code ec;
  if (fs::is_regular_file(given, ec)) {
    json_path = given;
  } else if (fs::is_regular_file(given / "truth" / "truth.json", ec)) {
    json_path = given / "truth" / "truth.json";
  } else if (fs::is_regular_file(given / "truth.json", ec)) {
    json_path = given / "truth.json";
  } else {
    throw InputError(truth_dir, "no truth.json (expected <dir>/truth/truth.json or <dir>/truth.json)");
  }
  const std::string file = json_path.string();
  const std::string text = read_file_bytes(file);
  nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw InputError(file, "not a JSON object");
  if (!j.contains("format") || !j["format"].is_string() || j["format"].get<std::string>() != kTruthFormat)
    throw InputError(file, std::string("not a truth file of format \"") + kTruthFormat + "\"");

  Truth t;
  t.dir = fs::absolute(json_path).parent_path().lexically_normal().string();
  if (j.contains("domain") && !j["domain"].is_null()) {
    const auto& d = j["domain"];
    if (!d.is_array() || d.size() != 4) throw InputError(file, "domain must be [xmin, ymin, xmax, ymax]");
    for (int i = 0; i < 4; ++i) {
      if (!d[i].is_number()) throw InputError(file, "domain must be [xmin, ymin, xmax, ymax]");
      t.domain[i] = d[i].get<double>();
    }
    if (!(t.domain[0] < t.domain[2] && t.domain[1] < t.domain[3]) || !std::isfinite(t.domain[2] - t.domain[0]) ||
        !std::isfinite(t.domain[3] - t.domain[1]))
      throw InputError(file, "domain is empty or not finite");
    t.has_domain = true;
  }
  if (j.contains("terrain") && j["terrain"].is_object()) {
    t.terrain_mesh = resolve_mesh(j["terrain"], "mesh", t.dir, file);
    t.terrain_visible_mesh = resolve_mesh(j["terrain"], "visible_mesh", t.dir, file);
    if (j["terrain"].contains("color")) t.terrain_color = j["terrain"]["color"];
  }
  if (j.contains("buildings")) {
    if (!j["buildings"].is_array()) throw InputError(file, "buildings must be an array");
    for (const auto& jb : j["buildings"]) {
      if (!jb.is_object() || !jb.contains("id") || !jb["id"].is_number_integer())
        throw InputError(file, "every building needs an integer id");
      TrueBuilding b;
      b.id = jb["id"].get<int>();
      const std::string where = "building " + std::to_string(b.id);
      if (!jb.contains("faces") || !jb["faces"].is_array()) throw InputError(file, where + ": faces must be an array");
      int index = 0;
      for (const auto& jf : jb["faces"]) {
        TrueFace f;
        const std::string fw = where + " face " + std::to_string(index);
        if (!jf.is_object()) throw InputError(file, fw + ": not an object");
        f.id = jf.contains("id") && jf["id"].is_number_integer() ? jf["id"].get<int>() : index;
        if (!jf.contains("type") || !jf["type"].is_string()) throw InputError(file, fw + ": type missing");
        f.type = jf["type"].get<std::string>();
        if (jf.contains("color") && jf["color"].is_object()) f.color = jf["color"];
        if (!jf.contains("polygon") || !jf["polygon"].is_array() || jf["polygon"].size() < 3)
          throw InputError(file, fw + ": polygon needs at least 3 points");
        if (jf["polygon"].size() > kMaxPolygonCorners)
          throw InputError(file, fw + ": polygon has more than " + std::to_string(kMaxPolygonCorners) + " corners");
        for (const auto& jp : jf["polygon"]) f.polygon.push_back(read_point(jp, file, fw));
        const Vec3 nn = polygon_normal(f.polygon);
        const Vec3 n = normalized(nn);
        f.plane = {n.x, n.y, n.z, -dot(n, f.polygon[0])};
        if (jf.contains("plane") && jf["plane"].is_array() && jf["plane"].size() == 4) {
          std::array<double, 4> pl{};
          bool ok = true;
          for (int i = 0; i < 4; ++i) {
            ok = ok && jf["plane"][i].is_number();
            if (ok) pl[i] = jf["plane"][i].get<double>();
          }
          const double l = std::sqrt(pl[0] * pl[0] + pl[1] * pl[1] + pl[2] * pl[2]);
          if (ok && l > 0 && std::isfinite(l) && std::isfinite(pl[3])) f.plane = {pl[0] / l, pl[1] / l, pl[2] / l, pl[3] / l};
        }
        f.area = jf.contains("area") && jf["area"].is_number() ? jf["area"].get<double>() : 0;
        if (!(f.area > 0) || !std::isfinite(f.area)) f.area = polygon_area(f.polygon);
        b.faces.push_back(std::move(f));
        ++index;
      }
      t.buildings.push_back(std::move(b));
    }
  }
  return t;
}

TriangleSoup true_building_solid(const TrueBuilding& building) {
  TriangleSoup s;
  for (const TrueFace& f : building.faces) triangulate_polygon(f.polygon, s);
  return s;
}

TriangleSoup true_building_surfaces(const Truth& truth) {
  TriangleSoup s;
  for (const TrueBuilding& b : truth.buildings)
    for (const TrueFace& f : b.faces)
      if (f.type == "wall" || f.type == "roof") triangulate_polygon(f.polygon, s);
  return s;
}

TriangleSoup load_true_terrain(const Truth& truth) {
  const std::string& path = !truth.terrain_visible_mesh.empty() ? truth.terrain_visible_mesh : truth.terrain_mesh;
  if (path.empty()) return {};
  std::error_code ec;
  if (!fs::is_regular_file(path, ec)) throw InputError(path, "terrain mesh named by truth.json is missing");
  IngestParams ip;
  ip.check_textures = false;
  return read_input(path, ip).soup;
}

TriangleSoup load_true_visible_surface(const std::string& truth_dir) {
  const Truth truth = read_truth(truth_dir);
  TriangleSoup s = load_true_terrain(truth);
  append_soup(s, true_building_surfaces(truth));
  if (s.num_faces() == 0) throw InputError(truth.dir, "the truth has neither terrain nor building walls/roofs");
  return s;
}

}  // namespace owt
