// Site plan (owt/site.hpp): a cheap scan of the production's tile list and vertex extents, a
// grid of square processing tiles with a halo, the ownership rule, and one tile's run.
#include <owt/site.hpp>

#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/log.hpp>
#include <owt/output.hpp>
#include <owt/remesh.hpp>
#include <owt/report.hpp>

#include <algorithm>
#include <charconv>
#include <cstring>
#include <cmath>
#include <filesystem>
#include <fstream>

namespace owt {

namespace fs = std::filesystem;

namespace {

constexpr double kInf = 1e300;

Rect empty_rect() { return {kInf, kInf, -kInf, -kInf}; }
void extend(Rect& r, double x, double y) {
  r[0] = std::min(r[0], x);
  r[1] = std::min(r[1], y);
  r[2] = std::max(r[2], x);
  r[3] = std::max(r[3], y);
}
void extend(Rect& r, const Rect& o) {
  if (o[0] > o[2]) return;
  extend(r, o[0], o[1]);
  extend(r, o[2], o[3]);
}
bool valid(const Rect& r) { return r[0] <= r[2] && r[1] <= r[3]; }
bool intersects(const Rect& a, const Rect& b) { return a[0] <= b[2] && b[0] <= a[2] && a[1] <= b[3] && b[1] <= a[3]; }

int64_t mtime_ns(const fs::path& p) {
  std::error_code ec;
  auto t = fs::last_write_time(p, ec);
  if (ec) return 0;
  return int64_t(std::chrono::duration_cast<std::chrono::nanoseconds>(t.time_since_epoch()).count());
}

/// XY extent of the `v x y z` lines of an OBJ file (faces and everything else skipped).
Rect obj_vertex_extent(const std::string& path) {
  const std::string text = read_file_bytes(path);
  Rect r = empty_rect();
  const char* p = text.data();
  const char* end = p + text.size();
  while (p < end) {
    const char* eol = static_cast<const char*>(std::memchr(p, '\n', std::size_t(end - p)));
    if (!eol) eol = end;
    if (eol - p > 2 && p[0] == 'v' && (p[1] == ' ' || p[1] == '\t')) {
      const char* q = p + 2;
      double xy[2];
      bool ok = true;
      for (double& v : xy) {
        while (q < eol && (*q == ' ' || *q == '\t')) ++q;
        auto res = std::from_chars(q, eol, v);
        if (res.ec != std::errc() || !std::isfinite(v)) { ok = false; break; }
        q = res.ptr;
      }
      if (!ok) throw InputError(path, "unreadable vertex line");
      extend(r, xy[0], xy[1]);
    }
    p = eol + 1;
  }
  return r;
}

/// The production root for a folder or its metadata.xml; empty for a mesh file.
std::string production_root(const std::string& input) {
  std::error_code ec;
  fs::path p(input);
  if (fs::is_directory(p, ec)) {
    if (fs::exists(p / "metadata.xml", ec) || fs::is_directory(p / "Data", ec)) return p.string();
    return {};
  }
  if (p.filename() == "metadata.xml") return p.parent_path().string();
  return {};
}

const PlanSourceFile* previous_file(const SitePlan* prev, const std::string& rel) {
  if (!prev) return nullptr;
  for (const PlanSourceFile& f : prev->files)
    if (f.path == rel) return &f;
  return nullptr;
}

}  // namespace

double tile_bytes_per_m2(double voxel) {
  // One square metre of flat surface through the remesh memory model, times the surface per
  // ground area of a built-up site (terrain + walls + roofs) and the ratio of a whole run's peak
  // RSS to that remesh estimate: measured 0.77-1.07 on site-preset tiles at the default voxel
  // (docs/sites.md, "Tile side"), 1.5 leaves 40 % over the highest.
  constexpr double kSurfacePerGround = 1.6;
  constexpr double kRunPeakOverRemesh = 1.5;
  TriangleSoup unit;
  unit.positions = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  unit.triangles = {{0, 1, 2}, {0, 2, 3}};
  return kRunPeakOverRemesh * kSurfacePerGround * estimate_remesh_memory(unit, voxel);
}

SitePlan make_plan(const std::string& input, const PlanParams& params) {
  if (!(params.halo >= 0) || !std::isfinite(params.halo)) throw UsageError("plan: --halo must be >= 0 metres");
  if (!(params.tile >= 0) || !std::isfinite(params.tile)) throw UsageError("plan: --tile must be > 0 metres");
  if (!(params.voxel > 0)) throw UsageError("plan: voxel must be > 0");
  SitePlan plan;
  std::error_code ec;
  plan.input = fs::absolute(input, ec).lexically_normal().string();
  if (!fs::exists(plan.input, ec)) throw InputError(input, "no such file or folder");
  plan.halo = params.halo;
  plan.voxel = params.voxel;
  plan.memory_budget = params.memory_budget > 0 ? params.memory_budget : 0.75 * physical_memory_bytes();
  const std::string root = production_root(plan.input);
  plan.bbox = empty_rect();
  if (!root.empty()) {
    plan.kind = "production";
    plan.input = root;
    const fs::path data = fs::path(root) / "Data";
    if (!fs::is_directory(data, ec)) throw InputError(data.string(), "production has no Data folder");
    std::vector<fs::path> folders;
    for (const auto& e : fs::directory_iterator(data, ec))
      if (e.is_directory() && e.path().filename().string().rfind("Tile_", 0) == 0) folders.push_back(e.path());
    if (ec) throw InputError(data.string(), "cannot list tiles: " + ec.message());
    std::sort(folders.begin(), folders.end());
    if (fs::exists(fs::path(root) / "metadata.xml", ec)) {
      PlanSourceFile m;
      m.path = "metadata.xml";
      m.size = fs::file_size(fs::path(root) / "metadata.xml", ec);
      m.mtime_ns = mtime_ns(fs::path(root) / "metadata.xml");
      m.bbox = empty_rect();  // filled with the whole extent below: it touches every tile
      plan.files.push_back(m);
    }
    for (const fs::path& folder : folders) {
      PlanSourceFile f;
      f.path = fs::relative(folder, root, ec).string();
      std::vector<fs::path> files;
      for (const auto& e : fs::directory_iterator(folder, ec))
        if (e.is_regular_file()) files.push_back(e.path());
      std::sort(files.begin(), files.end());
      for (const fs::path& p : files) {
        f.size += fs::file_size(p, ec);
        f.mtime_ns = std::max(f.mtime_ns, mtime_ns(p));
      }
      const PlanSourceFile* prev = previous_file(params.previous, f.path);
      if (prev && prev->size == f.size && prev->mtime_ns == f.mtime_ns) {
        f.bbox = prev->bbox;
      } else {
        f.bbox = empty_rect();
        for (const fs::path& p : files)
          if (p.extension() == ".obj") extend(f.bbox, obj_vertex_extent(p.string()));
      }
      if (!valid(f.bbox)) continue;  // a folder without geometry
      extend(plan.bbox, f.bbox);
      plan.files.push_back(f);
    }
  }
  if (!root.empty() && !valid(plan.bbox)) {
    // A folder with metadata.xml and Data/ but no OBJ tiles: a 3D Tiles or 3MX production (the
    // layout of ContextCapture's other exports). Planned as one mesh, from its whole extent.
    plan.files.clear();
    plan.input = fs::absolute(input, ec).lexically_normal().string();
  }
  if (root.empty() || !valid(plan.bbox)) {
    plan.kind = "mesh";
    IngestParams ip;
    ip.check_textures = false;
    const Ingested in = read_input(plan.input, ip);
    PlanSourceFile f;
    f.path = fs::path(plan.input).filename().string();
    f.size = fs::is_regular_file(plan.input, ec) ? fs::file_size(plan.input, ec) : 0;  // a folder: its mtime only
    f.mtime_ns = mtime_ns(plan.input);
    f.bbox = empty_rect();
    for (const Vec3& p : in.soup.positions) extend(f.bbox, p.x, p.y);
    extend(plan.bbox, f.bbox);
    plan.files.push_back(f);
  }
  if (!valid(plan.bbox)) throw InputError(input, "no vertices to plan");
  for (PlanSourceFile& f : plan.files)
    if (!valid(f.bbox)) f.bbox = plan.bbox;

  // Tile side: given, or the largest multiple of 10 m whose tile + halo fits the budget.
  double tile = params.tile;
  if (tile <= 0) {
    const double area = plan.memory_budget / tile_bytes_per_m2(params.voxel);
    tile = std::floor((std::sqrt(area) - 2 * params.halo) / 10.0) * 10.0;
    if (tile < 10) {
      log_warning("plan: the memory budget leaves less than a 10 m tile beside a " + std::to_string(params.halo) +
                  " m halo at voxel " + std::to_string(params.voxel) + "; using 10 m tiles");
      tile = 10;
    }
    const double extent = std::max(plan.bbox[2] - plan.bbox[0], plan.bbox[3] - plan.bbox[1]);
    tile = std::min(tile, std::max(10.0, std::ceil(extent / 10.0) * 10.0 + 10.0));
  }
  plan.tile = tile;
  // Grid lines at multiples of the tile side. Data reaching less than 1 % of a tile past a grid
  // line (vertex noise at the edge of a capture) does not open a new row or column: the outer
  // tiles' squares are stretched to the data extent + 1 m instead, so they own it.
  const double slack = 0.01;
  const double x0 = std::floor(plan.bbox[0] / tile + slack) * tile, y0 = std::floor(plan.bbox[1] / tile + slack) * tile;
  const int nx = std::max(1, int(std::ceil((plan.bbox[2] - x0) / tile - slack)));
  const int ny = std::max(1, int(std::ceil((plan.bbox[3] - y0) / tile - slack)));
  if (double(nx) * ny > 1e6) throw UsageError("plan: more than a million tiles; use a larger --tile");
  for (int iy = 0; iy < ny; ++iy)
    for (int ix = 0; ix < nx; ++ix) {
      PlanTile t;
      t.ix = ix;
      t.iy = iy;
      t.own = {x0 + ix * tile, y0 + iy * tile, x0 + (ix + 1) * tile, y0 + (iy + 1) * tile};
      if (ix == 0) t.own[0] = std::min(t.own[0], std::floor(plan.bbox[0]) - 1);
      if (iy == 0) t.own[1] = std::min(t.own[1], std::floor(plan.bbox[1]) - 1);
      if (ix == nx - 1) t.own[2] = std::max(t.own[2], std::ceil(plan.bbox[2]) + 1);
      if (iy == ny - 1) t.own[3] = std::max(t.own[3], std::ceil(plan.bbox[3]) + 1);
      t.halo = params.halo;
      t.aoi = {t.own[0] - t.halo, t.own[1] - t.halo, t.own[2] + t.halo, t.own[3] + t.halo};
      bool has_data = false;
      for (const PlanSourceFile& f : plan.files)
        if (f.path != "metadata.xml" && intersects(f.bbox, t.own)) has_data = true;
      if (!has_data || !intersects(plan.bbox, t.own)) continue;
      // A square that only touches the data along its max edge owns nothing (half-open).
      if (!(plan.bbox[2] > t.own[0] && plan.bbox[3] > t.own[1])) continue;
      t.index = int(plan.tiles.size());
      plan.tiles.push_back(t);
    }
  return plan;
}

nlohmann::json SitePlan::to_json() const {
  nlohmann::json j;
  j["format"] = "owtbuild-site-plan/1";
  j["input"] = input;
  j["kind"] = kind;
  j["bbox"] = bbox;
  j["tile"] = tile;
  j["halo"] = halo;
  j["voxel"] = voxel;
  j["memory_budget_bytes"] = memory_budget;
  j["ownership"] = "a building belongs to the tile whose own square [x0,x1)x[y0,y1) holds the centre of its footprint bbox";
  nlohmann::json fj = nlohmann::json::array();
  for (const PlanSourceFile& f : files)
    fj.push_back({{"path", f.path}, {"size", f.size}, {"mtime_ns", f.mtime_ns}, {"bbox", f.bbox}});
  j["files"] = fj;
  nlohmann::json tj = nlohmann::json::array();
  for (const PlanTile& t : tiles)
    tj.push_back({{"index", t.index}, {"ix", t.ix}, {"iy", t.iy}, {"own", t.own}, {"aoi", t.aoi}, {"halo", t.halo}});
  j["tiles"] = tj;
  return j;
}

SitePlan SitePlan::from_json(const nlohmann::json& j, const std::string& file) {
  try {
    if (j.at("format") != "owtbuild-site-plan/1") throw InputError(file, "not an owtbuild site plan");
    SitePlan p;
    p.input = j.at("input").get<std::string>();
    p.kind = j.at("kind").get<std::string>();
    p.bbox = j.at("bbox").get<Rect>();
    p.tile = j.at("tile").get<double>();
    p.halo = j.at("halo").get<double>();
    p.voxel = j.at("voxel").get<double>();
    p.memory_budget = j.at("memory_budget_bytes").get<double>();
    for (const auto& f : j.at("files"))
      p.files.push_back({f.at("path").get<std::string>(), f.at("size").get<std::uintmax_t>(),
                         f.at("mtime_ns").get<int64_t>(), f.at("bbox").get<Rect>()});
    for (const auto& t : j.at("tiles")) {
      PlanTile pt;
      pt.index = t.at("index").get<int>();
      pt.ix = t.at("ix").get<int>();
      pt.iy = t.at("iy").get<int>();
      pt.own = t.at("own").get<Rect>();
      pt.aoi = t.at("aoi").get<Rect>();
      pt.halo = t.at("halo").get<double>();
      if (pt.index != int(p.tiles.size())) throw InputError(file, "tile indices out of order");
      p.tiles.push_back(pt);
    }
    return p;
  } catch (const nlohmann::json::exception& e) {
    throw InputError(file, std::string("bad plan: ") + e.what());
  }
}

std::string write_plan(const SitePlan& plan, const std::string& site_dir) {
  std::error_code ec;
  fs::create_directories(site_dir, ec);
  if (ec) throw UsageError("plan: cannot create " + site_dir + ": " + ec.message());
  const std::string path = (fs::path(site_dir) / "plan.json").string();
  write_json_file(path, plan.to_json());
  return path;
}

SitePlan read_plan(const std::string& path) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(read_file_bytes(path));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(path, std::string("not JSON: ") + e.what());
  }
  return SitePlan::from_json(j, path);
}

std::vector<std::array<double, 2>> building_centres(const TriangleSoup& mesh, const Segmentation& seg) {
  std::vector<Rect> box(seg.buildings, empty_rect());
  for (std::size_t f = 0; f < seg.building.size() && f < mesh.num_faces(); ++f) {
    const int b = seg.building[f];
    if (b < 0 || std::size_t(b) >= box.size()) continue;
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = mesh.corner(f, k);
      extend(box[std::size_t(b)], p.x, p.y);
    }
  }
  std::vector<std::array<double, 2>> c(box.size(), {kInf, kInf});
  for (std::size_t b = 0; b < box.size(); ++b)
    if (valid(box[b])) c[b] = {0.5 * (box[b][0] + box[b][2]), 0.5 * (box[b][1] + box[b][3])};
  return c;
}

std::vector<char> owned_buildings(const TriangleSoup& mesh, const Segmentation& seg, const Rect& own,
                                  const std::optional<Rect>& aoi, double edge_margin, std::vector<int>* cut) {
  const auto centres = building_centres(mesh, seg);
  std::vector<char> keep(centres.size(), 0);
  for (std::size_t b = 0; b < centres.size(); ++b) keep[b] = rect_owns(own, centres[b][0], centres[b][1]) ? 1 : 0;
  if (cut && aoi) {
    std::vector<char> at_edge(centres.size(), 0);
    const Rect& a = *aoi;
    for (std::size_t f = 0; f < seg.building.size() && f < mesh.num_faces(); ++f) {
      const int b = seg.building[f];
      if (b < 0 || std::size_t(b) >= keep.size() || !keep[std::size_t(b)]) continue;
      for (int k = 0; k < 3; ++k) {
        const Vec3 p = mesh.corner(f, k);
        if (p.x < a[0] + edge_margin || p.x > a[2] - edge_margin || p.y < a[1] + edge_margin || p.y > a[3] - edge_margin)
          at_edge[std::size_t(b)] = 1;
      }
    }
    for (std::size_t b = 0; b < at_edge.size(); ++b)
      if (at_edge[b]) cut->push_back(int(b));
  }
  return keep;
}

RunOutcome run_plan_tile(const RunParams& base, const SitePlan& plan, int k, const std::string& site_dir,
                         int max_grow) {
  if (k < 0 || std::size_t(k) >= plan.tiles.size())
    throw UsageError("run: --tile " + std::to_string(k) + " is not a tile of the plan (0.." +
                     std::to_string(int(plan.tiles.size()) - 1) + ")");
  const PlanTile& tile = plan.tiles[std::size_t(k)];
  const fs::path tiles_dir = fs::path(site_dir) / "tiles";
  const fs::path final_dir = tiles_dir / std::to_string(k);
  const fs::path tmp_dir = tiles_dir / (std::to_string(k) + ".owt-tmp");
  std::error_code ec;
  fs::create_directories(tiles_dir, ec);
  if (ec) throw UsageError("run: cannot create " + tiles_dir.string() + ": " + ec.message());
  double halo = tile.halo;
  RunOutcome outcome;
  for (int attempt = 0;; ++attempt) {
    fs::remove_all(tmp_dir, ec);  // a killed earlier attempt is redone from scratch
    RunParams p = base;
    p.input = plan.input;
    p.output_dir = tmp_dir.string();
    p.ingest.aoi = Rect{tile.own[0] - halo, tile.own[1] - halo, tile.own[2] + halo, tile.own[3] + halo};
    p.own_xy = tile.own;
    outcome = run_pipeline(p);
    if (outcome.cut_owned.empty()) break;
    std::string ids;
    for (int b : outcome.cut_owned) ids += (ids.empty() ? "" : ",") + std::to_string(b);
    if (attempt >= max_grow) {
      log_warning("tile " + std::to_string(k) + ": buildings " + ids + " still reach the halo edge at halo " +
                  std::to_string(halo) + " m; kept as cut (status in report.json)");
      break;
    }
    log_warning("tile " + std::to_string(k) + ": buildings " + ids + " reach past the " + std::to_string(halo) +
                " m halo; growing the halo to " + std::to_string(2 * halo) + " m and running the tile again");
    halo = std::max(2 * halo, halo + 10);
  }
  nlohmann::json manifest;
  manifest["key"] = tile_manifest(plan, k, run_parameters_json(base));
  manifest["result"] = {{"halo_used", halo}, {"buildings", outcome.buildings}, {"ok", outcome.ok},
                        {"fallback", outcome.fallback}, {"failed", outcome.failed}};
  write_json_file((tmp_dir / "manifest.json").string(), manifest);
  fs::remove_all(final_dir, ec);
  fs::rename(tmp_dir, final_dir, ec);
  if (ec) throw UsageError("run: cannot move " + tmp_dir.string() + " to " + final_dir.string() + ": " + ec.message());
  return outcome;
}

}  // namespace owt
