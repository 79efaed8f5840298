/// CityJSON 2.0 writer for the low-poly building models: one Building per model, geometry LoD 2.2
/// Solid (one outer shell) with semantic surfaces, integer vertices with `transform`
/// (scale 0.001, translate = georef origin + minimum corner). See docs/lod.md.
#include <owt/error.hpp>
#include <owt/lod.hpp>
#include <owt/output.hpp>

#include <nlohmann/json.hpp>

#include <cmath>
#include <fstream>
#include <map>

namespace owt {

void write_cityjson(const std::string& path, const std::vector<BuildingModel>& models, const Georef& georef) {
  constexpr double kScale = 0.001;
  Vec3 lo{INFINITY, INFINITY, INFINITY};
  for (const BuildingModel& m : models)
    for (const auto& poly : m.polygons)
      for (const Vec3& p : poly) lo = cwise_min(lo, p);
  if (!std::isfinite(lo.x)) lo = {0, 0, 0};
  // Integer vertices are relative to the minimum corner: real = i * scale + translate.
  const Vec3 translate{georef.origin.x + lo.x, georef.origin.y + lo.y, georef.origin.z + lo.z};

  nlohmann::json city;
  city["type"] = "CityJSON";
  city["version"] = "2.0";
  city["transform"] = {{"scale", {kScale, kScale, kScale}}, {"translate", {translate.x, translate.y, translate.z}}};
  nlohmann::json meta = nlohmann::json::object();
  if (georef.known())
    meta["referenceSystem"] = "https://www.opengis.net/def/crs/EPSG/0/" + std::to_string(epsg_code(georef));
  city["metadata"] = meta;

  std::map<std::array<long long, 3>, int> vindex;
  nlohmann::json vertices = nlohmann::json::array();
  nlohmann::json objects = nlohmann::json::object();
  const auto vertex = [&](const Vec3& p) {
    std::array<long long, 3> q{std::llround((p.x - lo.x) / kScale), std::llround((p.y - lo.y) / kScale),
                               std::llround((p.z - lo.z) / kScale)};
    auto [it, inserted] = vindex.emplace(q, int(vindex.size()));
    if (inserted) vertices.push_back({q[0], q[1], q[2]});
    return it->second;
  };
  for (const BuildingModel& m : models) {
    nlohmann::json obj;
    obj["type"] = "Building";
    obj["attributes"] = {{"owt_status", to_string(m.status)}, {"owt_method", to_string(m.method)}, {"owt_id", m.id}};
    if (!m.reason.empty()) obj["attributes"]["owt_reason"] = m.reason;
    obj["geometry"] = nlohmann::json::array();
    if (m.status != ModelStatus::failed && !m.polygons.empty()) {
      nlohmann::json shell = nlohmann::json::array();
      nlohmann::json values = nlohmann::json::array();
      std::map<SurfaceType, int> surface_index;
      nlohmann::json surfaces = nlohmann::json::array();
      for (std::size_t i = 0; i < m.polygons.size(); ++i) {
        nlohmann::json ring = nlohmann::json::array();
        int last = -1, first = -1;
        for (const Vec3& p : m.polygons[i]) {
          const int v = vertex(p);
          if (v == last) continue;  // corners closer than 1 mm collapse
          if (first < 0) first = v;
          ring.push_back(v);
          last = v;
        }
        if (ring.size() > 1 && ring.back() == first) ring.erase(ring.size() - 1);
        if (ring.size() < 3) continue;
        shell.push_back(nlohmann::json::array({ring}));
        const SurfaceType type = i < m.polygon_types.size() ? m.polygon_types[i] : SurfaceType::wall;
        auto [it, inserted] = surface_index.emplace(type, int(surfaces.size()));
        if (inserted) surfaces.push_back({{"type", to_cityjson_name(type)}});
        values.push_back(it->second);
      }
      nlohmann::json geom;
      geom["type"] = "Solid";
      geom["lod"] = "2.2";
      geom["boundaries"] = nlohmann::json::array({shell});
      geom["semantics"] = {{"surfaces", surfaces}, {"values", nlohmann::json::array({values})}};
      obj["geometry"].push_back(geom);
    }
    objects["building_" + std::to_string(m.id)] = obj;
  }
  city["CityObjects"] = objects;
  city["vertices"] = vertices;
  const std::string text = city.dump();
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream os(tmp, std::ios::binary);
    os << text;
    if (!os) throw std::runtime_error(tmp + ": cannot write");
  });
}

}  // namespace owt
