// `owtbuild info`: ingest + diagnostics rendered as JSON or text; the reported ingest stage.
#include <owt/log.hpp>
#include <owt/pipeline.hpp>

#include <cstdio>
#include <set>
#include <sstream>

namespace owt {

namespace {
nlohmann::json vec_json(const Vec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }

nlohmann::json texture_list(const TriangleSoup& soup) {
  std::set<std::string> seen;
  nlohmann::json list = nlohmann::json::array();
  for (const Material& m : soup.materials)
    if (m.textured() && seen.insert(m.texture_path).second) list.push_back(m.texture_path);
  return list;
}
}  // namespace

nlohmann::json info_to_json(const Ingested& in, const MeshDiagnostics& d) {
  nlohmann::json j;
  j["input_kind"] = in.kind;
  j["vertices"] = d.vertices;
  j["faces"] = d.faces;
  j["components"] = d.components;
  j["largest_component_faces"] = d.largest_component_faces;
  j["boundary_edges"] = d.boundary_edges;
  j["boundary_loops"] = d.boundary_loops;
  j["nonmanifold_edges"] = d.nonmanifold_edges;
  j["nonmanifold_vertices"] = d.nonmanifold_vertices;
  j["inconsistent_edges"] = d.inconsistent_edges;
  j["degenerate_faces"] = d.degenerate_faces;
  j["duplicate_faces"] = d.duplicate_faces;
  j["unreferenced_vertices"] = d.unreferenced_vertices;
  j["self_intersecting_pairs"] = d.self_intersecting_pairs;
  j["area_m2"] = d.area_m2;
  j["closed"] = d.closed;
  j["bbox_min"] = vec_json(d.bbox.min);
  j["bbox_max"] = vec_json(d.bbox.max);
  nlohmann::json tex = texture_list(in.soup);
  j["textures"] = tex.size();
  j["texture_files"] = tex;
  j["has_uvs"] = in.soup.has_uvs();
  j["materials"] = in.soup.materials.size();
  if (in.kind == "production" || in.kind == "3mx") {
    j["srs"] = in.georef.srs;
    j["srs_origin"] = vec_json(in.georef.origin);
    j["tiles"] = in.tiles;
  }
  j["faces_cropped"] = in.faces_cropped;
  j["warnings"] = in.warnings;
  return j;
}

std::string info_to_text(const Ingested& in, const MeshDiagnostics& d) {
  std::ostringstream s;
  s.precision(10);
  s << "input:                   " << in.kind << "\n";
  if (in.kind == "production" || in.kind == "3mx")
    s << "srs:                     " << in.georef.srs << " origin " << in.georef.origin.x << ","
      << in.georef.origin.y << "," << in.georef.origin.z << "\n"
      << "tiles:                   " << in.tiles << "\n";
  s << "vertices:                " << d.vertices << "\n"
    << "faces:                   " << d.faces << "\n"
    << "components:              " << d.components << " (largest " << d.largest_component_faces << " faces)\n"
    << "boundary edges:          " << d.boundary_edges << " in " << d.boundary_loops << " loops\n"
    << "non-manifold edges:      " << d.nonmanifold_edges << "\n"
    << "non-manifold vertices:   " << d.nonmanifold_vertices << "\n"
    << "inconsistent edges:      " << d.inconsistent_edges << " (flipped neighbours)\n"
    << "degenerate faces:        " << d.degenerate_faces << "\n"
    << "duplicate faces:         " << d.duplicate_faces << "\n"
    << "self-intersecting pairs: " << d.self_intersecting_pairs << "\n"
    << "area:                    " << d.area_m2 << " m2\n"
    << "closed:                  " << (d.closed ? "yes" : "no") << "\n"
    << "bbox:                    [" << d.bbox.min.x << ", " << d.bbox.min.y << ", " << d.bbox.min.z << "] - ["
    << d.bbox.max.x << ", " << d.bbox.max.y << ", " << d.bbox.max.z << "]\n";
  nlohmann::json tex = texture_list(in.soup);
  s << "textures:                " << tex.size() << (in.soup.has_uvs() ? " (with UVs)" : " (no UVs)") << "\n";
  return s.str();
}

Ingested ingest_stage(const std::string& input, const IngestParams& params, RunReport& report) {
  StageTimer timer("ingest");
  Ingested in = read_input(input, params);
  for (const std::string& w : in.warnings) log_warning(w);
  StageReport& r = timer.report();
  r.counts = {{"input_kind", in.kind},
              {"tiles", in.tiles},
              {"vertices", in.soup.num_vertices()},
              {"faces", in.soup.num_faces()},
              {"faces_cropped", in.faces_cropped},
              {"materials", in.soup.materials.size()}};
  r.warnings = in.warnings;
  report.stages.push_back(timer.finish());
  return in;
}

}  // namespace owt
