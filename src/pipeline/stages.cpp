// Stages wrapped for reporting: each runs one libowt function and records counts, warnings and
// timings into the run report.
#include <owt/error.hpp>
#include <owt/log.hpp>
#include <owt/distance.hpp>
#include <owt/image.hpp>
#include <owt/polygon.hpp>
#include <owt/checks.hpp>
#include <owt/pipeline.hpp>
#include <owt/vegetation.hpp>

#include <algorithm>
#include <chrono>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <cmath>
#include <cstdlib>
#include <memory>

namespace owt {

namespace {
std::string fs_parent(const std::string& path) { return std::filesystem::path(path).parent_path().string(); }
}  // namespace

TriangleSoup remesh_stage(const TriangleSoup& soup, const RemeshParams& given, RunReport& report) {
  StageTimer timer("remesh");
  RemeshParams params = given;
  params.halfedge_mesh = false;
  RemeshResult r = remesh(soup, params);
  for (const std::string& w : r.warnings) log_warning(w);
  StageReport& s = timer.report();
  s.counts = {{"voxel_size", params.voxel_size},
              {"sign_method", to_string(params.sign)},
              {"plane_fit", to_string(params.plane_fit)},
              {"band_method", to_string(params.band)},
              {"band_voxels", r.band_voxels},
              {"signed_voxels", r.signed_voxels},
              {"faces_before_cleanup", r.faces_before_cleanup},
              {"faces_gated", r.faces_gated},
              {"faces_pinch_removed", r.faces_pinch_removed},
              {"components_before", r.components_before},
              {"components_dropped", r.components_dropped},
              {"faces_dropped", r.faces_dropped},
              {"faces", r.faces},
              {"vertices", r.vertices},
              {"estimated_memory_mb", r.estimated_memory_bytes / (1024.0 * 1024.0)},
              {"seconds_band", r.seconds_band},
              {"seconds_sign", r.seconds_sign},
              {"seconds_marching_cubes", r.seconds_mc},
              {"seconds_cleanup", r.seconds_cleanup}};
  s.warnings = r.warnings;
  report.stages.push_back(timer.finish());
  {
    char buf[200];
    std::snprintf(buf, sizeof buf, "remesh: band %.2f s, sign %.2f s, marching cubes %.2f s, cleanup %.2f s",
                  r.seconds_band, r.seconds_sign, r.seconds_mc, r.seconds_cleanup);
    log_verbose(buf);
  }
  log_info("remesh: " + std::to_string(r.faces) + " faces, " + std::to_string(r.components_dropped) +
           " components (" + std::to_string(r.faces_dropped) + " faces) dropped as floaters/sinkers");
  return std::move(r.soup);
}

void segment_stage(Surface& surface, const std::string& bare_earth_path, const SegmentParams& params,
                   RunReport& report, const Source* source) {
  StageTimer timer("segment");
  std::unique_ptr<BareEarth> given;
  if (!bare_earth_path.empty()) {
    given = std::make_unique<BareEarth>(read_bare_earth(bare_earth_path, params.bare_earth));
    check_bare_earth_overlap(*given, surface.mesh.bbox(), bare_earth_path);
  }
  std::vector<uint8_t> vegetation;
  double seconds_vegetation = 0;
  if (source && params.vegetation_max_share < 1) {
    const auto t0 = std::chrono::steady_clock::now();
    vegetation = face_vegetation(surface.mesh, *source, params.vegetation_ray_distance, 0.1, params.threads);
    seconds_vegetation = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  surface.segmentation = segment_mesh(surface.mesh, given.get(), params, &surface.adjacency,
                                      vegetation.empty() ? nullptr : &vegetation);
  const Segmentation& s = surface.segmentation;
  for (const std::string& w : s.warnings) log_warning(w);
  timer.report().counts = segmentation_counts(s);
  timer.report().counts["bare_earth"] = bare_earth_path.empty() ? std::string("estimated") : bare_earth_path;
  timer.report().counts["vegetation_rule"] = !vegetation.empty();
  timer.report().counts["seconds_vegetation"] = seconds_vegetation;
  timer.report().warnings = s.warnings;
  report.stages.push_back(timer.finish());
  log_info("segment: " + std::to_string(s.buildings) + " buildings, " + std::to_string(s.walls) + " walls, " +
           std::to_string(s.roofs) + " roofs");
}

void diagnose_stage(const Ingested& input, int threads, RunReport& report) {
  StageTimer timer("diagnose");
  InspectParams dp;
  dp.threads = threads;
  timer.report().counts = info_to_json(input, inspect(input.soup, dp));
  timer.report().counts.erase("warnings");
  report.stages.push_back(timer.finish());
}

TexturedMesh texture_stage(const Surface& surface, const Source& source, const TextureParams& params,
                           RunReport& report) {
  StageTimer timer("texture");
  // Charts are seeded with the segmentation's planes when there is one.
  const std::vector<int32_t>* face_segment = surface.segmented() ? &surface.segmentation.segment : nullptr;
  TexturedMesh tm = retexture(surface.mesh, source, params, face_segment, &surface.adjacency);
  timer.report().counts = {{"texel_size", params.texel_size},
                           {"charts", tm.charts},
                           {"charts_split", tm.charts_split},
                           {"pages", tm.pages.size()},
                           {"atlas_fill", tm.atlas_fill},
                           {"texels_baked", tm.bake.texels},
                           {"coverage", tm.bake.coverage()},
                           {"texels_dilated", tm.bake.texels_dilated},
                           {"seconds_charts", tm.seconds_charts},
                           {"seconds_parameterization", tm.seconds_param},
                           {"seconds_packing", tm.seconds_pack},
                           {"seconds_bake", tm.bake.seconds}};
  report.stages.push_back(timer.finish());
  return tm;
}

std::size_t plane_atlas_stage(const Surface& surface, const Source& source,
                              const PlaneAtlasParams& params,
                              const std::function<std::string(const std::string&)>& out, RunReport& report,
                              const std::vector<char>* keep) {
  StageTimer timer("plane_atlas");
  const TriangleSoup& mesh = surface.mesh;
  const Segmentation& seg = surface.segmentation;
  std::vector<std::vector<uint32_t>> faces_of(seg.buildings);
  for (std::size_t f = 0; f < seg.building.size(); ++f)
    if (seg.building[f] >= 0 && std::size_t(seg.building[f]) < faces_of.size())
      faces_of[std::size_t(seg.building[f])].push_back(uint32_t(f));
  std::size_t written = 0, planes = 0;
  for (std::size_t b = 0; b < faces_of.size(); ++b) {
    if (keep && (b >= keep->size() || !(*keep)[b])) continue;
    std::vector<AtlasPlane> major = major_planes(mesh, seg.label, seg.segment, &faces_of[b], params);
    if (major.empty()) {
      timer.report().warnings.push_back("building " + std::to_string(b) + ": no major plane for the artist atlas");
      continue;
    }
    PlaneAtlas atlas = render_plane_atlas(mesh, seg.label, major, source, params);
    const std::string dir = "buildings/" + std::to_string(b) + "/";
    write_plane_atlas(atlas, out(dir + "planes.png"), out(dir + "planes.json"));
    planes += atlas.planes.size();
    ++written;
  }
  for (const std::string& w : timer.report().warnings) log_warning(w);
  timer.report().counts = {{"buildings", faces_of.size()}, {"atlases", written}, {"planes", planes}};
  report.stages.push_back(timer.finish());
  return written;
}

namespace {
/// Faces of `capture` farther than this (m) from a model's box do not count as its capture.
constexpr double kCaptureMargin = 2.0;

}  // namespace

LodStageResult lod_stage(const Surface& surface, const Source& source,
                         const Georef& georef, const LodParams& params,
                         const TextureParams& texture, const std::string& extras_json,
                         const std::function<std::string(const std::string&)>& out, RunReport& report,
                         const std::vector<char>* keep) {
  StageTimer timer("lod");
  const TriangleSoup& mesh = surface.mesh;
  const Segmentation& seg = surface.segmentation;
  LodStageResult res;
  res.models = build_models(mesh, seg, params);
  if (keep)
    res.models.erase(std::remove_if(res.models.begin(), res.models.end(),
                                    [&](const BuildingModel& m) {
                                      return m.id < 0 || std::size_t(m.id) >= keep->size() || !(*keep)[std::size_t(m.id)];
                                    }),
                     res.models.end());
  const std::vector<TriangleSoup> building_surfaces = split_by_face_group(mesh, seg.building, seg.buildings);
  TextureParams model_texture = texture;
  if (!(model_texture.ray_distance > 0)) model_texture.ray_distance = params.texture_ray_distance;
  nlohmann::json buildings = nlohmann::json::array();
  std::size_t polygons = 0, walls_moved = 0;
  for (BuildingModel& m : res.models) {
    nlohmann::json b = {{"id", m.id}, {"status", to_string(m.status)}, {"method", to_string(m.method)}, {"reason", m.reason}};
    if (m.status != ModelStatus::failed) {
      try {
        // Texture: an atlas of the model's own faces, baked from the original photo texture.
        TexturedMesh tm = texture_model(m, source, model_texture);
        const std::string dir = "buildings/" + std::to_string(m.id);
        write_textured_mesh(tm, fs_parent(out(dir + "/model.obj")), "model", extras_json);
        // Distance of the model to the remeshed surface of this building.
        const TriangleSoup& own = building_surfaces[std::size_t(m.id)];
        if (!own.triangles.empty()) {
          DistanceParams dp;
          dp.samples_per_m2 = 20;
          // Walls and roofs only: the ground polygon closes the solid under the building, where
          // the remeshed surface has nothing.
          TriangleSoup visible;
          for (std::size_t p = 0; p < m.polygons.size(); ++p)
            if (p >= m.polygon_types.size() || m.polygon_types[p] != SurfaceType::ground) triangulate_polygon(m.polygons[p], visible);
          SymmetricDistance d = symmetric_distance(visible.triangles.empty() ? m.solid : visible, own, dp);
          const auto stats = [](const DistanceStats& s) {
            return nlohmann::json{{"median", s.median}, {"p90", s.p90}, {"rms", s.rms}, {"p95", s.p95}, {"max", s.max}};
          };
          b["distance_to_remeshed"] = stats(d.a_to_b);
          // The other way (remeshed surface of the building -> model): what the model misses.
          // Walls the capture never saw (occluded, cut by its edge) count only in the first.
          b["distance_from_remeshed"] = stats(d.b_to_a);
          // Model -> capture: from the model's visible samples to every remeshed face near it,
          // whatever its label (the segmentation's labels are judged elsewhere; here only "does
          // the capture have a surface where the model shows one"). Hidden, and not counted:
          // samples under the bare earth (walls extruded to the lowest terrain point of a
          // footprint on a slope) and samples on another model (a shared wall).
          const std::vector<Vec3> pts = surface_samples(visible.triangles.empty() ? m.solid : visible, dp);
          const std::vector<char> hidden = hidden_model_samples(pts, m, res.models, seg.bare_earth);
          std::vector<Vec3> shown;
          for (std::size_t i = 0; i < pts.size(); ++i)
            if (!hidden[i]) shown.push_back(pts[i]);
          nlohmann::json cap = shown.empty() ? nlohmann::json::object()
                                             : stats(distance_to_nearby_faces(shown, mesh, kCaptureMargin, dp));
          cap["hidden_share"] = pts.empty() ? 0.0 : double(pts.size() - shown.size()) / double(pts.size());
          b["distance_to_capture"] = cap;
        }
        b["walls_moved"] = m.walls_moved;
        walls_moved += std::size_t(m.walls_moved);
        b["polygons"] = m.polygons.size();
        b["faces"] = m.solid.num_faces();
        b["volume_m3"] = m.volume;
        b["texture_coverage"] = tm.bake.coverage();
        polygons += m.polygons.size();
      } catch (const std::exception& e) {
        m.status = ModelStatus::failed;
        m.reason = std::string("texture/write: ") + e.what();
        b["status"] = to_string(m.status);
        b["reason"] = m.reason;
      }
    }
    if (m.status == ModelStatus::ok) ++res.ok;
    else if (m.status == ModelStatus::partial) ++res.partial;
    else if (m.status == ModelStatus::fallback) ++res.fallback;
    else ++res.failed;
    if (m.status != ModelStatus::ok)
      timer.report().warnings.push_back("building " + std::to_string(m.id) + ": " + to_string(m.status) + " (" + m.reason + ")");
    buildings.push_back(b);
  }
  write_cityjson(out("buildings.city.json"), res.models, georef);
  for (const std::string& w : timer.report().warnings) log_warning(w);
  timer.report().counts = {{"buildings", res.models.size()}, {"ok", res.ok}, {"partial", res.partial}, {"fallback", res.fallback},
                           {"failed", res.failed}, {"polygons", polygons}, {"walls_moved", walls_moved}};
  report.extra["buildings"] = buildings;
  report.stages.push_back(timer.finish());
  log_info("lod: " + std::to_string(res.ok) + " ok, " + std::to_string(res.partial) + " partial, " +
           std::to_string(res.fallback) + " fallback, " +
           std::to_string(res.failed) + " failed");
  return res;
}

double parse_memory_size(const std::string& text) {
  const char* s = text.c_str();
  char* end = nullptr;
  double v = std::strtod(s, &end);
  if (end == s || !std::isfinite(v) || v <= 0) throw UsageError("--max-memory '" + text + "': expected a size like 8G");
  std::string suffix(end);
  if (!suffix.empty() && (suffix.back() == 'B' || suffix.back() == 'b')) suffix.pop_back();
  double mult = 1;
  if (suffix.empty()) mult = 1;
  else if (suffix.size() == 1) {
    switch (std::toupper(static_cast<unsigned char>(suffix[0]))) {
      case 'K': mult = 1024.0; break;
      case 'M': mult = 1024.0 * 1024; break;
      case 'G': mult = 1024.0 * 1024 * 1024; break;
      case 'T': mult = 1024.0 * 1024 * 1024 * 1024; break;
      default: throw UsageError("--max-memory '" + text + "': unknown unit");
    }
  } else {
    throw UsageError("--max-memory '" + text + "': unknown unit");
  }
  return v * mult;
}

}  // namespace owt
