// Cesium 3D Tiles ingest: tileset JSON traversal (external tilesets, refinement, transforms),
// contents decoded in parallel (b3dm.cpp), ECEF mapped to a local ENU frame (GeographicLib), AOI.
//
// Decisions (docs/formats.md, "Cesium 3D Tiles"):
// - Leaves: REPLACE reads a tile's content only when none of its children yields content; ADD
//   reads every content. A child whose file is absent counts as no child (one warning each), so a
//   tile whose finer children were not exported is read at the level that is there.
// - Content and external tileset paths must stay inside the root tileset's folder (after "..",
//   and symlinks); URLs, data: URIs, absolute paths and escaping paths are skipped with a warning.
// - An external tileset that refers back to one being read is a cycle: InputError. One reached
//   a second time without a cycle is skipped with a warning (it would duplicate its geometry).
// - Frame: ENU tangent at the centre of the root tile's bounding volume (root transform
//   applied), ellipsoidal height carried in the georef origin; it depends only on the root
//   tileset, so a partial export and the full one share the frame. Without a root bounding
//   volume: the centre of the contents' bounding box. A tileset whose centre is not near the
//   Earth's surface is not in ECEF: kept in its own coordinates, no georeference.
#include "io/gltf_common.hpp"
#include "io/parallel_parse.hpp"
#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/log.hpp>
#include <owt/tiles3d.hpp>

#include <GeographicLib/Geocentric.hpp>
#include <nlohmann/json.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <set>
#include <sstream>

namespace fs = std::filesystem;

namespace owt {
namespace {

using namespace io_detail;

using nlohmann::json;
constexpr std::size_t kMaxTiles = 1000000;  ///< tiles visited before the traversal refuses
constexpr int kMaxDepth = 256;              ///< tile nesting (external tilesets included)

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return s;
}

std::vector<double> numbers(const json& v, std::size_t n, const std::string& file, const std::string& what) {
  if (!v.is_array() || v.size() != n) throw InputError(file, what + " must be an array of " + std::to_string(n) + " numbers");
  std::vector<double> out;
  for (const json& e : v) {
    if (!e.is_number() || !std::isfinite(e.get<double>())) throw InputError(file, what + " must hold finite numbers");
    out.push_back(e.get<double>());
  }
  return out;
}

struct Leaf {
  std::string file;
  Mat4 transform;
};

/// Depth-first walk of a tileset and its external tilesets, collecting the leaf contents.
class Traversal {
 public:
  explicit Traversal(fs::path root_dir) : root_dir_(std::move(root_dir)) {}

  std::vector<Leaf> tileset(const fs::path& file, const Mat4& parent, const std::string& refine, int depth) {
    const std::string key = fs::weakly_canonical(file).string();
    if (std::find(stack_.begin(), stack_.end(), key) != stack_.end())
      throw InputError(file.string(), "external tileset cycle: it is referenced again while being read (from " +
                                          (stack_.empty() ? std::string("itself") : stack_.back()) + ")");
    if (!seen_.insert(key).second) {
      warnings.push_back(file.string() + ": external tileset referenced a second time; skipped (its content is read once)");
      return {};
    }
    const std::string bytes = read_file_bytes(file.string());
    const json doc = json::parse(bytes.begin(), bytes.end(), nullptr, false);
    if (doc.is_discarded()) throw InputError(file.string(), "tileset is not valid JSON");
    if (!doc.is_object() || !doc.contains("root") || !doc["root"].is_object())
      throw InputError(file.string(), "not a 3D Tiles tileset (no \"root\" tile object)");
    if (doc.contains("extensionsRequired") && doc["extensionsRequired"].is_array())
      for (const json& e : doc["extensionsRequired"])
        if (e.is_string() && e != "3DTILES_content_gltf")
          throw InputError(file.string(), "tileset requires the unsupported extension " + e.get<std::string>());
    stack_.push_back(key);
    const bool first = stack_.size() == 1;
    std::vector<Leaf> out = tile(doc["root"], file, parent, refine, depth, first);
    stack_.pop_back();
    return out;
  }

  std::optional<Vec3> root_centre;  ///< ECEF centre of the root tile's bounding volume
  std::vector<std::string> warnings;

 private:
  std::vector<Leaf> tile(const json& t, const fs::path& file, const Mat4& parent, std::string refine, int depth, bool is_root) {
    const std::string f = file.string();
    if (++visited_ > kMaxTiles) throw InputError(f, "more than " + std::to_string(kMaxTiles) + " tiles (refused)");
    if (depth > kMaxDepth) throw InputError(f, "tiles nested more than " + std::to_string(kMaxDepth) + " deep (refused)");
    if (!t.is_object()) throw InputError(f, "a tile is not a JSON object");
    if (t.contains("implicitTiling")) throw InputError(f, "implicit tiling is not supported");
    Mat4 m = parent;
    if (t.contains("transform")) {
      std::vector<double> v = numbers(t["transform"], 16, f, "tile transform");
      Mat4 local;
      std::copy(v.begin(), v.end(), local.begin());
      m = mul(parent, local);
    }
    if (t.contains("refine")) {
      if (!t["refine"].is_string()) throw InputError(f, "tile refine is not a string");
      refine = lower(t["refine"].get<std::string>());
      if (refine != "replace" && refine != "add") throw InputError(f, "tile refine '" + t["refine"].get<std::string>() + "' is neither REPLACE nor ADD");
    }
    if (is_root) root_centre = bounding_centre(t, m, f);

    std::vector<Leaf> own;
    std::vector<const json*> contents;
    if (t.contains("content")) contents.push_back(&t["content"]);
    if (t.contains("contents")) {
      if (!t["contents"].is_array()) throw InputError(f, "tile contents is not an array");
      for (const json& c : t["contents"]) contents.push_back(&c);
    }
    for (const json* c : contents) {
      if (!c->is_object()) throw InputError(f, "tile content is not an object");
      const json* uri = c->contains("uri") ? &(*c)["uri"] : c->contains("url") ? &(*c)["url"] : nullptr;
      if (!uri || !uri->is_string()) throw InputError(f, "tile content has no uri");
      std::optional<fs::path> path = resolve(uri->get<std::string>(), file);
      if (!path) continue;
      if (lower(path->extension().string()) == ".json") {
        std::vector<Leaf> sub = tileset(*path, m, refine, depth + 1);
        own.insert(own.end(), sub.begin(), sub.end());
      } else {
        own.push_back({path->string(), m});
      }
    }
    std::vector<Leaf> below;
    if (t.contains("children")) {
      if (!t["children"].is_array()) throw InputError(f, "tile children is not an array");
      for (const json& c : t["children"]) {
        std::vector<Leaf> sub = tile(c, file, m, refine, depth + 1, false);
        below.insert(below.end(), sub.begin(), sub.end());
      }
    }
    if (refine == "add") {
      own.insert(own.end(), below.begin(), below.end());
      return own;
    }
    return below.empty() ? own : below;
  }

  /// ECEF centre of a tile's bounding volume (box, sphere: in the tile's frame; region: geodetic).
  std::optional<Vec3> bounding_centre(const json& t, const Mat4& m, const std::string& f) const {
    if (!t.contains("boundingVolume") || !t["boundingVolume"].is_object()) return std::nullopt;
    const json& bv = t["boundingVolume"];
    if (bv.contains("box")) {
      std::vector<double> v = numbers(bv["box"], 12, f, "root boundingVolume box");
      return transform_point(m, {v[0], v[1], v[2]});
    }
    if (bv.contains("sphere")) {
      std::vector<double> v = numbers(bv["sphere"], 4, f, "root boundingVolume sphere");
      return transform_point(m, {v[0], v[1], v[2]});
    }
    if (bv.contains("region")) {
      std::vector<double> v = numbers(bv["region"], 6, f, "root boundingVolume region");
      double west = v[0], east = v[2];
      if (east < west) east += 2 * M_PI;  // across the antimeridian
      const double lon = std::remainder((west + east) / 2, 2 * M_PI) * 180 / M_PI;
      const double lat = (v[1] + v[3]) / 2 * 180 / M_PI;
      if (!(lat >= -90 && lat <= 90)) throw InputError(f, "root boundingVolume region latitude out of range");
      Vec3 e;
      GeographicLib::Geocentric::WGS84().Forward(lat, lon, (v[4] + v[5]) / 2, e.x, e.y, e.z);
      return e;
    }
    return std::nullopt;
  }

  std::optional<fs::path> resolve(const std::string& uri, const fs::path& tileset_file) {
    auto skip = [&](const std::string& why) -> std::optional<fs::path> {
      warnings.push_back(tileset_file.string() + ": content '" + uri + "' " + why + "; skipped");
      return std::nullopt;
    };
    if (uri.empty()) return skip("is empty");
    if (uri.find("://") != std::string::npos || lower(uri.substr(0, 5)) == "data:")
      return skip("is a URL or data URI (only files in the tileset folder are read)");
    std::string u = uri.substr(0, uri.find_first_of("?#"));
    u = percent_decode(u);
    const fs::path rel(u);
    if (rel.is_absolute() || rel.has_root_name()) return skip("is an absolute path (refused)");
    const fs::path full = (tileset_file.parent_path() / rel).lexically_normal();
    if (!path_is_inside(full.string(), root_dir_.string()))
      return skip("lies outside the tileset folder " + root_dir_.string() + " (refused)");
    std::error_code ec;
    if (!fs::is_regular_file(full, ec)) return skip("not found");
    return full;
  }

  fs::path root_dir_;
  std::vector<std::string> stack_;
  std::set<std::string> seen_;
  std::size_t visited_ = 0;
};

void check_aoi(const std::array<double, 4>& a) {
  for (double v : a)
    if (!std::isfinite(v)) throw UsageError("--aoi: values must be finite numbers");
  if (!(a[0] < a[2] && a[1] < a[3])) throw UsageError("--aoi: expected xmin,ymin,xmax,ymax with xmin<xmax and ymin<ymax");
}

/// ECEF -> local ENU at a geodetic origin (GeographicLib's Geocentric rotation, as LocalCartesian).
struct EnuFrame {
  Vec3 origin;
  std::vector<double> r = std::vector<double>(9);  ///< row-major 3x3, ENU -> ECEF (GeographicLib fills 9)
  EnuFrame(double lat, double lon, double h) {
    GeographicLib::Geocentric::WGS84().Forward(lat, lon, h, origin.x, origin.y, origin.z, r);
  }
  Vec3 to_local(const Vec3& e) const {
    const Vec3 d = e - origin;
    return {r[0] * d.x + r[3] * d.y + r[6] * d.z, r[1] * d.x + r[4] * d.y + r[7] * d.z, r[2] * d.x + r[5] * d.y + r[8] * d.z};
  }
};

}  // namespace

std::string find_tileset_json(const std::string& dir) {
  std::error_code ec;
  const fs::path d(dir);
  if (!fs::is_directory(d, ec)) return {};
  if (fs::is_regular_file(d / "tileset.json", ec)) return (d / "tileset.json").string();
  std::vector<fs::path> candidates;
  for (const auto& e : fs::directory_iterator(d, ec))
    if (e.is_regular_file(ec) && lower(e.path().extension().string()) == ".json") candidates.push_back(e.path());
  std::sort(candidates.begin(), candidates.end());
  for (const fs::path& c : candidates) {
    if (fs::file_size(c, ec) > (std::uintmax_t(64) << 20)) continue;
    try {
      const std::string bytes = read_file_bytes(c.string());
      const json j = json::parse(bytes.begin(), bytes.end(), nullptr, false);
      if (j.is_object() && j.contains("asset") && j.contains("root") && j["root"].is_object()) return c.string();
    } catch (const InputError&) {
    }
  }
  return {};
}

Ingested read_3dtiles(const std::string& path, const IngestParams& params) {
  std::error_code ec;
  if (!fs::exists(path, ec)) throw InputError(path, "no such file or directory");
  std::string file = path;
  if (fs::is_directory(path, ec)) {
    file = find_tileset_json(path);
    if (file.empty()) throw InputError(path, "no tileset (tileset.json, or a .json with \"asset\" and \"root\") in this folder");
  }
  if (params.aoi) check_aoi(*params.aoi);
  const fs::path root_file = fs::absolute(file).lexically_normal();
  Traversal walk(root_file.parent_path());
  const std::vector<Leaf> leaves = walk.tileset(root_file, identity(), "replace", 0);
  if (leaves.empty()) throw InputError(root_file.string(), "tileset has no content to read (all absent or skipped)");

  // Contents in parallel, each to ECEF (double): tile transform x (RTC + glTF in Z up).
  const std::size_t n = leaves.size();
  std::vector<TriangleSoup> parts(n);
  std::vector<std::vector<std::string>> warns(n);
  const int threads = params.threads > 0 ? params.threads : tbb::this_task_arena::max_concurrency();
  tbb::task_arena arena(threads);
  // On failure: the error of the first failing content in traversal order.
  io_detail::parallel_parse(arena, n, "ingest tiles", [&](std::size_t i) {
    const std::string bytes = read_file_bytes(leaves[i].file);
    TileContent c = parse_tile_content(bytes, leaves[i].file, fs::path(leaves[i].file).parent_path().string(), &warns[i]);
    for (Vec3& p : c.soup.positions) {
      p = transform_point(leaves[i].transform, p + c.rtc);
      if (!is_finite(p)) throw InputError(leaves[i].file, "non-finite position after the tile transform");
    }
    if (det3(leaves[i].transform) < 0)
      for (Tri& t : c.soup.triangles) std::swap(t[1], t[2]);
    parts[i] = std::move(c.soup);
  });

  Ingested out;
  out.kind = "3dtiles";
  out.tiles = static_cast<int>(n);
  out.warnings = walk.warnings;
  for (auto& w : warns) out.warnings.insert(out.warnings.end(), w.begin(), w.end());

  std::optional<Vec3> centre = walk.root_centre;
  if (!centre) {
    Box3 box;
    for (const TriangleSoup& s : parts)
      for (const Vec3& p : s.positions) box.extend(p);
    if (!box.empty()) centre = (box.min + box.max) * 0.5;
  }
  double lat = 0, lon = 0, h = 0;
  if (centre) GeographicLib::Geocentric::WGS84().Reverse(centre->x, centre->y, centre->z, lat, lon, h);
  const bool georeferenced = centre && std::isfinite(h) && h > -20000 && h < 200000;
  if (georeferenced) {
    // The frame is the one the SRS string names (lat/lon as printed), so georef conversions of
    // the local coordinates give back the ECEF positions.
    char srs[96];
    std::snprintf(srs, sizeof srs, "ENU:%.9f,%.9f", lat, lon);
    out.georef.srs = srs;
    const std::string s(srs + 4);
    lat = std::strtod(s.c_str(), nullptr);
    lon = std::strtod(s.c_str() + s.find(',') + 1, nullptr);
    h = std::round(h * 1000) / 1000;
    out.georef.origin = {0, 0, h};
    const EnuFrame frame(lat, lon, h);
    arena.execute([&] {
      tbb::parallel_for(std::size_t(0), n, [&](std::size_t i) {
        for (Vec3& p : parts[i].positions) p = frame.to_local(p);
      });
    });
  } else if (centre) {
    out.warnings.push_back(root_file.string() + ": the tileset centre is not near the Earth's surface (not ECEF); "
                           "coordinates kept as they are, no georeference");
  }
  if (params.aoi) {
    const auto& a = *params.aoi;
    for (TriangleSoup& s : parts) out.faces_cropped += crop_xy(s, a[0], a[1], a[2], a[3]);
  }
  out.soup = concatenate_soups(parts);
  if (out.soup.triangles.empty()) {
    if (params.aoi) {
      std::ostringstream s;
      const auto& a = *params.aoi;
      s << "--aoi " << a[0] << "," << a[1] << "," << a[2] << "," << a[3] << " contains no face of " << path;
      throw UsageError(s.str());
    }
    throw InputError(root_file.string(), "tileset contains no faces");
  }
  return out;
}

}  // namespace owt
