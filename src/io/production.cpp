// ContextCapture / iTwin Capture OBJ production ingest: metadata.xml (pugixml), tile discovery
// (finest level of detail per tile folder), parallel tile parsing, AOI crop; and read_input().
#include "io/aoi.hpp"
#include "io/parallel_parse.hpp"

#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/log.hpp>

#include <pugixml.hpp>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <regex>
#include <sstream>

namespace fs = std::filesystem;

namespace owt {

Georef parse_metadata_xml(std::string_view xml, const std::string& file) {
  pugi::xml_document doc;
  pugi::xml_parse_result r = doc.load_buffer(xml.data(), xml.size());
  if (!r) throw InputError(file, std::string("malformed XML: ") + r.description() + " at byte " + std::to_string(r.offset));
  pugi::xml_node root = doc.child("ModelMetadata");
  if (!root) throw InputError(file, "no <ModelMetadata> root element");
  Georef g;
  std::string srs = root.child("SRS").text().as_string();
  srs.erase(0, srs.find_first_not_of(" \t\r\n"));
  srs.erase(srs.find_last_not_of(" \t\r\n") + 1);
  if (srs.empty()) throw InputError(file, "no <SRS> element");
  try {
    validate_srs(srs);
  } catch (const UsageError& e) {
    throw InputError(file, e.what());
  }
  g.srs = srs;
  pugi::xml_node origin = root.child("SRSOrigin");
  if (origin) {
    std::string s = origin.text().as_string();
    std::replace(s.begin(), s.end(), ',', ' ');
    std::istringstream in(s);
    if (!(in >> g.origin.x >> g.origin.y >> g.origin.z) || !is_finite(g.origin))
      throw InputError(file, "malformed <SRSOrigin> '" + std::string(origin.text().as_string()) + "' (expected x,y,z)");
    std::string junk;
    if (in >> junk) throw InputError(file, "malformed <SRSOrigin> (more than 3 values)");
  }
  return g;
}

namespace {

struct TileFiles {
  std::string name;
  std::vector<std::string> objs;
};

// Level of detail in a ContextCapture tile file name ("..._L17_0.obj"); -1 when absent.
// Throws InputError naming `file` for a level number that does not fit (more than 9 digits).
int lod_level(const std::string& stem, const std::string& file) {
  static const std::regex re("_L([0-9]+)(_[0-9]+)?$");
  std::smatch m;
  if (!std::regex_search(stem, m, re)) return -1;
  const std::string digits = m[1].str();
  const std::size_t nz = std::min(digits.find_first_not_of('0'), digits.size());
  if (digits.size() - nz > 9) throw InputError(file, "level of detail _L" + digits + " in the file name is out of range");
  return std::stoi(digits);
}

std::vector<TileFiles> discover_tiles(const fs::path& root) {
  fs::path data = root / "Data";
  std::error_code ec;
  if (!fs::is_directory(data, ec)) throw InputError(data.string(), "production has no Data folder");
  std::vector<TileFiles> tiles;
  for (const auto& entry : fs::directory_iterator(data, ec)) {
    std::error_code type_ec;  // a symlink loop or dangling link is not a tile folder
    if (!entry.is_directory(type_ec)) continue;
    const std::string name = entry.path().filename().string();
    if (name.rfind("Tile_", 0) != 0) continue;
    if (!path_is_inside(entry.path().string(), root.string()))
      throw InputError(entry.path().string(), "tile folder points outside the production folder (refused)");
    TileFiles t;
    t.name = name;
    std::vector<std::pair<int, std::string>> objs;
    for (const auto& f : fs::directory_iterator(entry.path(), ec)) {
      if (f.path().extension() != ".obj") continue;
      if (!path_is_inside(f.path().string(), root.string()))
        throw InputError(f.path().string(), "tile file points outside the production folder (refused)");
      objs.emplace_back(lod_level(f.path().stem().string(), f.path().string()), f.path().string());
    }
    if (objs.empty()) continue;
    int finest = -1;
    for (auto& o : objs) finest = std::max(finest, o.first);
    for (auto& o : objs)
      if (o.first == finest) t.objs.push_back(o.second);
    std::sort(t.objs.begin(), t.objs.end());
    tiles.push_back(std::move(t));
  }
  if (ec) throw InputError(data.string(), "cannot list tiles: " + ec.message());
  std::sort(tiles.begin(), tiles.end(), [](const TileFiles& a, const TileFiles& b) { return a.name < b.name; });
  return tiles;
}

// True when <dir>/Data/Tile_*/ holds at least one .obj file.
bool has_obj_tiles(const fs::path& dir) {
  std::error_code ec;
  for (const auto& t : fs::directory_iterator(dir / "Data", ec)) {
    if (t.path().filename().string().rfind("Tile_", 0) != 0 || !t.is_directory(ec)) continue;
    for (const auto& f : fs::directory_iterator(t.path(), ec))
      if (f.path().extension() == ".obj") return true;
  }
  return false;
}

// True when `dir` or dir/Scene holds a *.3mx file.
bool has_3mx_layer(const fs::path& dir) {
  std::error_code ec;
  for (const fs::path& d : {dir, dir / "Scene"})
    for (const auto& f : fs::directory_iterator(d, ec)) {
      std::string ext = f.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
      if (ext == ".3mx") return true;
    }
  return false;
}

}  // namespace

namespace detail {

void check_aoi(const std::array<double, 4>& a) {
  for (double v : a)
    if (!std::isfinite(v)) throw UsageError("--aoi: values must be finite numbers");
  if (!(a[0] < a[2] && a[1] < a[3])) throw UsageError("--aoi: expected xmin,ymin,xmax,ymax with xmin<xmax and ymin<ymax");
}

[[noreturn]] void throw_empty_aoi(const std::array<double, 4>& a, const std::string& input) {
  std::ostringstream s;
  s << "--aoi " << a[0] << "," << a[1] << "," << a[2] << "," << a[3] << " contains no face of " << input;
  throw UsageError(s.str());
}

}  // namespace detail

Ingested read_production(const std::string& path, const IngestParams& params) {
  fs::path p(path);
  std::error_code ec;
  fs::path root = fs::is_directory(p, ec) ? p : p.parent_path();
  if (root.empty()) root = ".";
  root = fs::absolute(root).lexically_normal();
  fs::path meta = root / "metadata.xml";
  if (!fs::is_regular_file(meta, ec)) throw InputError(meta.string(), "missing metadata.xml (not an OBJ production)");
  if (params.aoi) detail::check_aoi(*params.aoi);

  Ingested out;
  out.kind = "production";
  out.georef = parse_metadata_xml(read_file_bytes(meta.string()), meta.string());
  std::vector<TileFiles> tiles = discover_tiles(root);
  std::size_t nfiles = 0;
  for (auto& t : tiles) nfiles += t.objs.size();
  if (nfiles == 0) throw InputError((root / "Data").string(), "no tile OBJ files found");

  std::vector<std::string> files;
  for (auto& t : tiles) files.insert(files.end(), t.objs.begin(), t.objs.end());
  std::vector<TriangleSoup> parts(files.size());
  std::vector<std::vector<std::string>> warns(files.size());
  std::vector<std::size_t> cropped(files.size(), 0);
  ObjParseOptions opt;
  opt.root_dir = root.string();
  opt.check_textures = params.check_textures;
  const int threads = params.threads > 0 ? params.threads : tbb::this_task_arena::max_concurrency();
  tbb::task_arena arena(threads);
  // On failure: the error of the first failing tile in name order.
  io_detail::parallel_parse(arena, files.size(), "ingest tiles", [&](std::size_t i) {
    parts[i] = read_obj(files[i], &warns[i], opt);
    if (params.aoi) {
      const auto& a = *params.aoi;
      cropped[i] = crop_xy(parts[i], a[0], a[1], a[2], a[3]);
    }
  });
  out.soup = concatenate_soups(parts);
  for (std::size_t i = 0; i < parts.size(); ++i) {
    out.faces_cropped += cropped[i];
    out.warnings.insert(out.warnings.end(), warns[i].begin(), warns[i].end());
  }
  out.tiles = int(tiles.size());
  if (params.aoi && out.soup.triangles.empty()) detail::throw_empty_aoi(*params.aoi, path);
  if (out.soup.triangles.empty()) throw InputError(path, "production contains no faces");
  return out;
}

Ingested read_input(const std::string& path, const IngestParams& params) {
  fs::path p(path);
  std::error_code ec;
  if (!fs::exists(p, ec)) throw InputError(path, "no such file or directory");
  std::string ext = p.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".3mx") return read_3mx(path, params);
  // A Cesium 3D Tiles tileset, or a folder whose root holds one (ContextCapture's Scene/ has a
  // metadata.xml without SRS beside Production_1.json).
  if ((fs::is_directory(p, ec) && !find_tileset_json(path).empty()) || (ext == ".json" && !fs::is_directory(p, ec)))
    return read_3dtiles(path, params);
  if (fs::is_directory(p, ec) || p.filename() == "metadata.xml") {
    // A folder without OBJ tiles but with a .3mx layer (ContextCapture's 3MX Scene/ folder also
    // holds a metadata.xml) is a 3MX export.
    fs::path dir = fs::is_directory(p, ec) ? p : p.parent_path();
    if (dir.empty()) dir = ".";
    if (!has_obj_tiles(dir) && has_3mx_layer(dir)) return read_3mx(dir.string(), params);
    return read_production(path, params);
  }
  if (params.aoi) detail::check_aoi(*params.aoi);
  Ingested out;
  if (ext == ".obj") {
    ObjParseOptions opt;
    opt.check_textures = params.check_textures;
    out.soup = read_obj(path, &out.warnings, opt);
    out.kind = "obj";
  } else if (ext == ".ply") {
    out.soup = read_ply(path, &out.warnings).soup;
    out.kind = "ply";
  } else if (ext == ".glb" || ext == ".gltf") {
    out.soup = read_gltf(path, &out.warnings);
    out.kind = "gltf";
  } else {
    throw InputError(path, "unsupported input (expected a production folder, metadata.xml, .3mx, a 3D Tiles tileset .json, .obj, .ply, .glb or .gltf)");
  }
  if (params.aoi) {
    const auto& a = *params.aoi;
    out.faces_cropped = crop_xy(out.soup, a[0], a[1], a[2], a[3]);
    if (out.soup.triangles.empty()) detail::throw_empty_aoi(a, path);
  }
  if (out.soup.triangles.empty()) throw InputError(path, "mesh contains no faces");
  return out;
}

}  // namespace owt
