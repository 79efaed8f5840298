// Merge of a site's tiles into one output (owt/site.hpp): site building ids, linked building
// folders, one CityJSON, ground pieces clipped exactly to each tile's own square, one report.
#include <owt/site.hpp>

#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/log.hpp>
#include <owt/output.hpp>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>

namespace owt {

namespace fs = std::filesystem;

namespace {

struct CVert {
  Vec3 p;
  Vec2f uv;
  int64_t vid;  ///< index in the source soup, -1 for a point made by clipping
};

nlohmann::json read_json(const fs::path& p) {
  try {
    return nlohmann::json::parse(read_file_bytes(p.string()));
  } catch (const nlohmann::json::exception& e) {
    throw InputError(p.string(), std::string("not JSON: ") + e.what());
  }
}

/// Adds `offset` to every integer of a (nested) CityJSON boundary array.
void offset_boundaries(nlohmann::json& j, long long offset) {
  if (j.is_array())
    for (auto& e : j) offset_boundaries(e, offset);
  else if (j.is_number_integer())
    j = j.get<long long>() + offset;
}

void link_or_copy(const fs::path& src, const fs::path& dst) {
  std::error_code ec;
  fs::create_hard_link(src, dst, ec);
  if (ec) fs::copy_file(src, dst, fs::copy_options::overwrite_existing);
}

}  // namespace

TriangleSoup clip_soup_to_rect(const TriangleSoup& soup, const Rect& r, std::size_t* cut) {
  TriangleSoup out;
  out.materials = soup.materials;
  const bool uvs = soup.has_uvs();
  std::vector<int64_t> vmap(soup.num_vertices(), -1);
  std::map<std::tuple<int64_t, int64_t, int>, uint32_t> cut_points;  // (edge, plane) -> vertex
  std::size_t ncut = 0;
  const auto inside = [&](const Vec3& p, int plane) {
    switch (plane) {
      case 0: return p.x >= r[0];
      case 1: return p.y >= r[1];
      case 2: return p.x <= r[2];
      default: return p.y <= r[3];
    }
  };
  const auto intersect = [&](const CVert& a0, const CVert& b0, int plane) {
    // Canonical order, so both triangles sharing an edge compute the identical point.
    const bool swap = a0.vid >= 0 && b0.vid >= 0 ? a0.vid > b0.vid
                                                 : (a0.p.x != b0.p.x ? a0.p.x > b0.p.x : a0.p.y > b0.p.y);
    const CVert& a = swap ? b0 : a0;
    const CVert& b = swap ? a0 : b0;
    const double bound = r[std::size_t(plane)];
    const double da = (plane % 2 == 0) ? a.p.x - bound : a.p.y - bound;
    const double db = (plane % 2 == 0) ? b.p.x - bound : b.p.y - bound;
    const double t = da / (da - db);
    CVert c;
    c.p = a.p + (b.p - a.p) * t;
    if (plane % 2 == 0) c.p.x = bound;
    else c.p.y = bound;
    c.uv = {float(a.uv.u + (b.uv.u - a.uv.u) * t), float(a.uv.v + (b.uv.v - a.uv.v) * t)};
    c.vid = -1;
    if (a.vid >= 0 && b.vid >= 0) {
      auto key = std::make_tuple(a.vid, b.vid, plane);
      auto it = cut_points.find(key);
      if (it != cut_points.end()) {
        c.vid = -2 - int64_t(it->second);  // an output vertex already made
      } else {
        const uint32_t idx = uint32_t(out.positions.size());
        out.positions.push_back(c.p);
        cut_points.emplace(key, idx);
        c.vid = -2 - int64_t(idx);
      }
    }
    return c;
  };
  const auto out_vertex = [&](const CVert& v) -> uint32_t {
    if (v.vid >= 0) {
      int64_t& m = vmap[std::size_t(v.vid)];
      if (m < 0) {
        m = int64_t(out.positions.size());
        out.positions.push_back(v.p);
      }
      return uint32_t(m);
    }
    if (v.vid <= -2) return uint32_t(-2 - v.vid);
    out.positions.push_back(v.p);
    return uint32_t(out.positions.size() - 1);
  };
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    std::vector<CVert> poly(3);
    for (int k = 0; k < 3; ++k)
      poly[std::size_t(k)] = {soup.corner(f, k), uvs ? soup.corner_uvs[3 * f + std::size_t(k)] : Vec2f{0, 0},
                              int64_t(soup.triangles[f][std::size_t(k)])};
    bool all_in = true;
    for (const CVert& v : poly)
      for (int pl = 0; pl < 4; ++pl) all_in = all_in && inside(v.p, pl);
    if (!all_in) {
      ++ncut;
      for (int pl = 0; pl < 4 && !poly.empty(); ++pl) {
        std::vector<CVert> next;
        for (std::size_t i = 0; i < poly.size(); ++i) {
          const CVert& a = poly[i];
          const CVert& b = poly[(i + 1) % poly.size()];
          const bool ia = inside(a.p, pl), ib = inside(b.p, pl);
          if (ia) next.push_back(a);
          if (ia != ib) next.push_back(intersect(a, b, pl));
        }
        poly.swap(next);
      }
      if (poly.size() < 3) continue;
    }
    // Fan triangulation of the (convex) clipped polygon, dropping slivers of zero area.
    std::vector<uint32_t> idx;
    for (const CVert& v : poly) idx.push_back(out_vertex(v));
    for (std::size_t i = 1; i + 1 < poly.size(); ++i) {
      const Vec3 e1 = poly[i].p - poly[0].p, e2 = poly[i + 1].p - poly[0].p;
      const double cz = e1.x * e2.y - e1.y * e2.x;
      const Vec3 c = cross(e1, e2);
      if (!(dot(c, c) > 1e-20) && std::abs(cz) < 1e-12) continue;
      out.triangles.push_back({idx[0], idx[i], idx[i + 1]});
      if (soup.has_materials()) out.face_material.push_back(soup.face_material[f]);
      if (uvs) {
        out.corner_uvs.push_back(poly[0].uv);
        out.corner_uvs.push_back(poly[i].uv);
        out.corner_uvs.push_back(poly[i + 1].uv);
      }
    }
  }
  // Cut points made for a plane and clipped away by a later one are unreferenced: drop them.
  std::vector<int64_t> remap(out.positions.size(), -1);
  std::vector<Vec3> used;
  for (Tri& t : out.triangles)
    for (uint32_t& v : t) {
      if (remap[v] < 0) {
        remap[v] = int64_t(used.size());
        used.push_back(out.positions[v]);
      }
      v = uint32_t(remap[v]);
    }
  out.positions.swap(used);
  if (cut) *cut = ncut;
  return out;
}

namespace {

/// The tiles' reports and CityJSON files in plan order, and the site transform: the smallest
/// tile translate and the (last) tile scale. Throws InputError when a tile is not finished.
struct TileInputs {
  std::vector<nlohmann::json> reports, cities;
  Vec3 translate{INFINITY, INFINITY, INFINITY};
  double scale = 0;
};

/// Reads every tile's report.json and buildings.city.json and picks the site transform.
TileInputs read_tiles(const fs::path& site, const SitePlan& plan) {
  TileInputs in;
  std::error_code ec;
  for (const PlanTile& t : plan.tiles) {
    const fs::path dir = site / "tiles" / std::to_string(t.index);
    if (!fs::exists(dir / "manifest.json", ec))
      throw InputError(dir.string(), "tile " + std::to_string(t.index) + " is not finished (no manifest.json)");
    in.reports.push_back(read_json(dir / "report.json"));
    in.cities.push_back(read_json(dir / "buildings.city.json"));
    const auto& tr = in.cities.back().at("transform");
    in.translate = cwise_min(in.translate, Vec3{tr.at("translate")[0].get<double>(), tr.at("translate")[1].get<double>(),
                                                tr.at("translate")[2].get<double>()});
    in.scale = tr.at("scale")[0].get<double>();
  }
  if (!std::isfinite(in.translate.x)) in.translate = {0, 0, 0};
  if (!(in.scale > 0)) in.scale = 0.001;
  return in;
}

/// Adds a tile report's per-stage seconds to `stages` (summed) with the largest peak RSS per
/// stage, and raises peak_rss to the tile's largest.
void sum_stages(const nlohmann::json& rep, nlohmann::json& stages, double& peak_rss) {
  for (const auto& s : rep.value("stages", nlohmann::json::array())) {
    nlohmann::json& acc = stages[s.value("name", std::string("?"))];
    if (!acc.is_object()) acc = nlohmann::json::object();
    acc["seconds"] = acc.value("seconds", 0.0) + s.value("seconds", 0.0);
    acc["peak_rss_mb_max"] = std::max(acc.value("peak_rss_mb_max", 0.0), s.value("peak_rss_mb", 0.0));
    peak_rss = std::max(peak_rss, s.value("peak_rss_mb", 0.0));
  }
}

/// Links (or copies) the regular files of a tile's building folder into dst, in name order.
void link_building_folder(const fs::path& src, const fs::path& dst) {
  std::error_code ec;
  fs::create_directories(dst, ec);
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(src, ec))
    if (e.is_regular_file()) files.push_back(e.path());
  std::sort(files.begin(), files.end());
  for (const fs::path& f : files) link_or_copy(f, dst / f.filename());
}

/// The buildings of one tile's report, local ids ascending, renumbered to site ids from next_id:
/// appended to `buildings` and `id_map`, counted by status in `res`, their folders linked into
/// the staging folder. Returns local id -> site id.
std::map<int, int> renumber_buildings(const nlohmann::json& rep, const PlanTile& t, const fs::path& dir,
                                      const fs::path& stage, int& next_id, nlohmann::json& buildings,
                                      nlohmann::json& id_map, MergeResult& res) {
  std::error_code ec;
  std::vector<nlohmann::json> local;
  if (rep.contains("buildings") && rep["buildings"].is_array())
    for (const auto& b : rep["buildings"]) local.push_back(b);
  std::sort(local.begin(), local.end(),
            [](const nlohmann::json& a, const nlohmann::json& b) { return a.at("id").get<int>() < b.at("id").get<int>(); });
  std::map<int, int> to_site;
  for (nlohmann::json b : local) {
    const int lid = b.at("id").get<int>();
    const int sid = next_id++;
    to_site[lid] = sid;
    id_map.push_back({{"site_id", sid}, {"tile", t.index}, {"tile_id", lid}});
    const std::string status = b.value("status", std::string());
    if (status == "ok") ++res.ok;
    else if (status == "fallback") ++res.fallback;
    else ++res.failed;
    const fs::path src = dir / "buildings" / std::to_string(lid);
    if (fs::is_directory(src, ec)) link_building_folder(src, stage / "buildings" / std::to_string(sid));
    b["tile"] = t.index;
    b["tile_id"] = lid;
    b["id"] = sid;
    buildings.push_back(b);
  }
  return to_site;
}

/// One tile's CityJSON into the site's: vertices to the site transform (appended to `verts`),
/// objects renamed to site ids (objects not in the tile's report are skipped with a warning).
void merge_city(const nlohmann::json& city, const PlanTile& t, const std::map<int, int>& to_site,
                const Vec3& translate, double scale, std::vector<std::array<long long, 3>>& verts,
                nlohmann::json& objects) {
  const auto& tr = city.at("transform");
  const double s = tr.at("scale")[0].get<double>();
  const Vec3 tt{tr.at("translate")[0].get<double>(), tr.at("translate")[1].get<double>(),
                tr.at("translate")[2].get<double>()};
  const long long offset = (long long)verts.size();
  for (const auto& v : city.at("vertices")) {
    const double x = v[0].get<double>() * s + tt.x, y = v[1].get<double>() * s + tt.y, z = v[2].get<double>() * s + tt.z;
    verts.push_back({std::llround((x - translate.x) / scale), std::llround((y - translate.y) / scale),
                     std::llround((z - translate.z) / scale)});
  }
  for (auto& [key, obj] : city.at("CityObjects").items()) {
    const int lid = obj.contains("attributes") ? obj["attributes"].value("owt_id", -1) : -1;
    auto it = to_site.find(lid);
    if (it == to_site.end()) {
      log_warning("merge: tile " + std::to_string(t.index) + ": CityJSON object " + key + " is not in its report; skipped");
      continue;
    }
    nlohmann::json o = obj;
    o["attributes"]["owt_id"] = it->second;
    o["attributes"]["owt_tile"] = t.index;
    o["attributes"]["owt_tile_id"] = lid;
    for (auto& g : o["geometry"]) offset_boundaries(g["boundaries"], offset);
    objects["building_" + std::to_string(it->second)] = o;
  }
}

/// Ground: the tile's textured surface without building faces (label 1 in segmented.ply),
/// clipped to its own square, written as stage/ground/<k>/ground.obj and .glb; counted in `res`.
/// Nothing when the tile has no textured.obj.
void write_ground_piece(const fs::path& dir, const PlanTile& t, const fs::path& stage, MergeResult& res) {
  std::error_code ec;
  const fs::path tex = dir / "textured.obj";
  if (!fs::exists(tex, ec)) return;
  std::vector<std::string> warnings;
  TriangleSoup soup = read_obj(tex.string(), &warnings);
  const PlyMesh seg = read_ply((dir / "segmented.ply").string(), &warnings);
  const std::vector<int32_t>* label = nullptr;
  for (const auto& [name, values] : seg.face_int_properties)
    if (name == "label") label = &values;
  if (!label || label->size() != soup.num_faces())
    throw InputError(tex.string(), "face count differs from segmented.ply (cannot tell the ground)");
  TriangleSoup ground;
  ground.positions = soup.positions;
  ground.materials = soup.materials;
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    if ((*label)[f] == 1) continue;
    ground.triangles.push_back(soup.triangles[f]);
    if (soup.has_materials()) ground.face_material.push_back(soup.face_material[f]);
    if (soup.has_uvs())
      for (int k = 0; k < 3; ++k) ground.corner_uvs.push_back(soup.corner_uvs[3 * f + std::size_t(k)]);
  }
  std::size_t ncut = 0;
  TriangleSoup piece = clip_soup_to_rect(ground, t.own, &ncut);
  res.ground_faces += piece.num_faces();
  res.ground_faces_cut += ncut;
  const fs::path gdir = stage / "ground" / std::to_string(t.index);
  fs::create_directories(gdir, ec);
  if (!piece.triangles.empty()) {
    write_obj((gdir / "ground.obj").string(), piece);
    write_glb((gdir / "ground.glb").string(), piece, "", Vec3{t.own[0], t.own[1], 0});
  }
}

/// Completes the site CityJSON (type, version, transform, objects, vertices) and writes it
/// atomically to `path`.
void write_site_city(nlohmann::json& city_out, const nlohmann::json& objects,
                     const std::vector<std::array<long long, 3>>& verts, const Vec3& translate, double scale,
                     const fs::path& path) {
  city_out["type"] = "CityJSON";
  city_out["version"] = "2.0";
  city_out["transform"] = {{"scale", {scale, scale, scale}}, {"translate", {translate.x, translate.y, translate.z}}};
  city_out["CityObjects"] = objects;
  nlohmann::json vj = nlohmann::json::array();
  for (const auto& v : verts) vj.push_back({v[0], v[1], v[2]});
  city_out["vertices"] = vj;
  const std::string text = city_out.dump();
  write_atomically(path.string(), [&](const std::string& tmp) {
    std::ofstream os(tmp, std::ios::binary);
    os << text;
    if (!os) throw std::runtime_error(tmp + ": cannot write");
  });
}

/// Replaces the site's merged outputs by the staged ones and removes the staging folder.
void move_into_place(const fs::path& site, const fs::path& stage) {
  std::error_code ec;
  for (const char* name : {"buildings", "ground", "buildings.city.json", "report.json"}) {
    fs::remove_all(site / name, ec);
    if (fs::exists(stage / name, ec)) {
      fs::rename(stage / name, site / name, ec);
      if (ec) throw UsageError("merge: cannot move " + (stage / name).string() + ": " + ec.message());
    }
  }
  fs::remove_all(stage, ec);
}

}  // namespace

MergeResult merge_site(const std::string& site_dir) {
  const fs::path site(site_dir);
  const SitePlan plan = read_plan((site / "plan.json").string());
  MergeResult res;
  res.tiles = plan.tiles.size();
  // Everything is written into a staging folder beside the outputs and moved at the end.
  const fs::path stage = site / ".merge.owt-tmp";
  std::error_code ec;
  fs::remove_all(stage, ec);
  fs::create_directories(stage / "buildings", ec);
  if (ec) throw UsageError("merge: cannot create " + stage.string() + ": " + ec.message());

  TileInputs in = read_tiles(site, plan);
  nlohmann::json city_out;
  nlohmann::json objects = nlohmann::json::object();
  std::vector<std::array<long long, 3>> verts;
  nlohmann::json buildings = nlohmann::json::array();
  nlohmann::json id_map = nlohmann::json::array();
  nlohmann::json stages = nlohmann::json::object();
  double peak_rss = 0;
  int next_id = 0;
  for (std::size_t ti = 0; ti < plan.tiles.size(); ++ti) {
    const PlanTile& t = plan.tiles[ti];
    const fs::path dir = site / "tiles" / std::to_string(t.index);
    const nlohmann::json& rep = in.reports[ti];
    sum_stages(rep, stages, peak_rss);
    const std::map<int, int> to_site = renumber_buildings(rep, t, dir, stage, next_id, buildings, id_map, res);
    const nlohmann::json& city = in.cities[ti];
    if (ti == 0) city_out["metadata"] = city.value("metadata", nlohmann::json::object());
    merge_city(city, t, to_site, in.translate, in.scale, verts, objects);
    write_ground_piece(dir, t, stage, res);
  }
  write_site_city(city_out, objects, verts, in.translate, in.scale, stage / "buildings.city.json");

  res.buildings = buildings.size();
  nlohmann::json report;
  report["command"] = "merge";
  report["site"] = {{"input", plan.input}, {"tiles", plan.tiles.size()}, {"tile", plan.tile}, {"halo", plan.halo}};
  report["stages_summed"] = stages;
  report["peak_rss_mb_max_tile"] = peak_rss;
  report["counts"] = {{"buildings", res.buildings}, {"ok", res.ok}, {"fallback", res.fallback}, {"failed", res.failed},
                      {"ground_faces", res.ground_faces}, {"ground_faces_cut_at_tile_borders", res.ground_faces_cut}};
  report["buildings"] = buildings;
  report["id_map"] = id_map;
  if (!in.reports.empty() && in.reports[0].contains("parameters")) {
    report["parameters"] = in.reports[0]["parameters"];
    report["parameters"].erase("aoi");
    report["parameters"].erase("own_xy");
  }
  write_json_file((stage / "report.json").string(), report);
  move_into_place(site, stage);
  return res;
}

}  // namespace owt
