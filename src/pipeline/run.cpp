// The `run` composition (owt/run.hpp): every stage in order over one Source and one remeshed
// surface, outputs staged in the output folder and moved into place only when all succeeded.
#include <owt/run.hpp>

#include <owt/checks.hpp>
#include <owt/diagnose.hpp>
#include <owt/error.hpp>
#include <owt/georef.hpp>
#include <owt/json_text.hpp>
#include <owt/log.hpp>
#include <owt/output.hpp>
#include <owt/pipeline.hpp>
#include <owt/site.hpp>
#include <owt/source.hpp>
#include <owt/surface.hpp>

#include <chrono>
#include <fstream>
#include <stdexcept>

namespace owt {

namespace {

/// Copies the run-wide thread count into every stage's parameters.
RunParams with_threads(RunParams p) {
  p.ingest.threads = p.remesh.threads = p.segment.threads = p.texture.threads = p.threads;
  p.simplify.threads = p.threads;
  p.simplify.voxel_size = p.remesh.voxel_size;
  return p;
}

/// The georeference as glTF/3D Tiles extras: SRS, origin and the origin's latitude/longitude/height.
nlohmann::json georeference_extras(const Georef& georef) {
  if (!georef.known()) return nlohmann::json::object();
  const Geodetic g = local_to_geodetic(georef, {0, 0, 0});
  return {{"srs", georef.srs},
          {"srs_origin", {georef.origin.x, georef.origin.y, georef.origin.z}},
          {"origin_lat_lon_height", {g.lat_deg, g.lon_deg, g.height_m}}};
}

}  // namespace

nlohmann::json run_parameters_json(const RunParams& p) {
  nlohmann::json aoi = nullptr;
  if (p.ingest.aoi) aoi = {(*p.ingest.aoi)[0], (*p.ingest.aoi)[1], (*p.ingest.aoi)[2], (*p.ingest.aoi)[3]};
  const RemeshParams& r = p.remesh;
  const SegmentParams& s = p.segment;
  const TextureParams& t = p.texture;
  const LodParams& l = p.lod;
  nlohmann::json own = nullptr;
  if (p.own_xy) own = {(*p.own_xy)[0], (*p.own_xy)[1], (*p.own_xy)[2], (*p.own_xy)[3]};
  return {{"input", p.input},
          {"aoi", aoi},
          {"formats", formats_string(p.formats)},
          {"own_xy", own},
          {"threads", p.threads},
          {"remesh",
           {{"voxel", r.voxel_size},
            {"sign", to_string(r.sign)},
            {"plane_fit", to_string(r.plane_fit)},
            {"band", to_string(r.band)},
            {"sign_neighbours", r.sign_neighbours},
            {"surface_gate", r.surface_gate},
            {"outlier_angle_deg", r.outlier_angle_deg},
            {"keep_components_above", r.keep_components_above},
            {"max_memory_bytes", r.max_memory_bytes}}},
          {"simplify",
           {{"enabled", p.simplify_enabled},
            {"max_error", p.simplify.max_error > 0 ? p.simplify.max_error : 0.5 * r.voxel_size},
            {"min_angle_deg", p.simplify.min_angle_deg},
            {"max_normal_change_deg", p.simplify.max_normal_change_deg},
            {"crease_angle_deg", p.simplify.crease_angle_deg},
            {"prevent_self_intersections", p.simplify.prevent_self_intersections},
            {"rms_per_block", p.simplify.rms_per_block},
            {"keep_dense", p.keep_dense}}},
          {"segment",
           {{"bare_earth", p.bare_earth.empty() ? std::string("estimated") : p.bare_earth},
            {"refine", to_string(s.refine)},
            {"plane_distance", s.plane_distance},
            {"plane_angle_deg", s.plane_angle_deg},
            {"min_plane_area", s.min_plane_area},
            {"wall_max_nz", s.wall_max_nz},
            {"clutter_max_radius", s.clutter_max_radius},
            {"clutter_max_area", s.clutter_max_area},
            {"clutter_flat_roof_share", s.clutter_flat_roof_share},
            {"building_min_area", s.building_min_area},
            {"building_min_height", s.building_min_height},
            {"building_wall_height", s.building_wall_height},
            {"building_min_roof_area", s.building_min_roof_area},
            {"capture_edge_margin", s.capture_edge_margin},
            {"tank_max_radius", s.tank_max_radius},
            {"vegetation_max_share", s.vegetation_max_share},
            {"split_min_roof_area", s.split_min_roof_area},
            {"bare_earth_cell", s.bare_earth.cell}}},
          {"texture",
           {{"texel", t.texel_size},
            {"page_size", t.page_size},
            {"gutter", t.gutter},
            {"chart_angle_deg", t.chart_angle_deg},
            {"max_stretch", t.max_stretch},
            {"ray_distance", t.ray_distance}}},
          {"lod",
           {{"coplanar_angle_deg", l.coplanar_angle_deg},
            {"coplanar_distance", l.coplanar_distance},
            {"vertical_wall_deg", l.vertical_wall_deg},
            {"min_run_length", l.min_run_length},
            {"ground_quantile", l.ground_quantile},
            {"corner_merge_distance", l.corner_merge_distance},
            {"max_corner_shift", l.max_corner_shift},
            {"planarity_tolerance", l.planarity_tolerance},
            {"stitch", l.stitch},
            {"roof_driven", l.roof_driven},
            {"wall_snap", l.wall_snap},
            {"wall_snap_max_inward", l.wall_snap_max_inward},
            {"wall_snap_max_outward", l.wall_snap_max_outward},
            {"wall_snap_min_area", l.wall_snap_min_area},
            {"bbox_tolerance", l.bbox_tolerance},
            {"partial_margin", l.partial_margin},
            {"texture_ray_distance", l.texture_ray_distance},
            {"fallback", l.fallback}}}};
}

RunOutcome run_pipeline(const RunParams& given) {
  const RunParams params = with_threads(given);
  if (params.output_dir.empty()) throw UsageError("run: the output folder (-o) is empty");
  // Every location before the first stage: the input, the bare earth, then the output folder
  // (locked and staged now, so a second run into it fails at once).
  check_input_location(params.input, "input");
  if (!params.bare_earth.empty()) check_input_file(params.bare_earth, "--bare-earth");
  OutputDir out(params.output_dir, params.overwrite);
  const std::size_t caster_builds_before = RayCaster::builds();
  RunOutcome outcome;
  RunReport& report = outcome.report;
  report.command = "run";
  report.parameters = run_parameters_json(params);

  Ingested in = ingest_stage(params.input, params.ingest, report);
  diagnose_stage(in, params.threads, report);
  // The dense remesh is simplified at once; the Surface (remeshed.ply) is the simplified mesh
  // and the dense one is kept only when asked for (remeshed_dense.ply).
  TriangleSoup dense_kept;
  TriangleSoup remeshed = [&] {
    TriangleSoup dense = remesh_stage(in.soup, params.remesh, report);
    check_remeshed(dense.num_faces(), params.input, params.remesh.voxel_size);
    if (!params.simplify_enabled) return dense;
    TriangleSoup simplified = simplify_stage(dense, params.simplify, report);
    if (params.keep_dense) dense_kept = std::move(dense);
    return simplified;
  }();
  // One Surface for every stage after the remesh: its adjacency is built once, segmentation
  // annotates it, texture / plane atlas / low-poly read those annotations.
  Surface surface = make_surface(std::move(remeshed), params.threads);
  // One Source for every stage that reads the input (the segmentation's vegetation rule, the
  // textures, the models): textures decoded once, one ray caster.
  const Georef georef = in.georef;
  const Source source(std::move(in.soup), georef, params.threads);
  segment_stage(surface, params.bare_earth, params.segment, report, &source);
  TexturedMesh textured = texture_stage(surface, source, params.texture, report);

  StageTimer write_timer("write");
  auto timed = [&](const char* name, const auto& fn) {
    const auto t0 = std::chrono::steady_clock::now();
    fn();
    write_timer.report().counts[std::string("seconds_") + name] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  };
  timed("remeshed_ply", [&] { write_ply(out.path("remeshed.ply"), surface.mesh); });
  if (params.keep_dense && params.simplify_enabled)
    timed("remeshed_dense_ply", [&] { write_ply(out.path("remeshed_dense.ply"), dense_kept); });
  timed("segmented_ply", [&] { write_segmented_ply(out.path("segmented.ply"), surface.mesh, surface.segmentation); });
  const nlohmann::json extras = georeference_extras(georef);
  if (!extras.empty()) report.extra["georeference"] = extras;
  timed("textured", [&] { write_textured_mesh(textured, out.staging_dir(), "textured", dump_json(extras)); });
  report.stages.push_back(write_timer.finish());

  // Site tile: only the buildings whose footprint centre lies in the tile's own square.
  std::vector<char> owned;
  if (params.own_xy) {
    owned = owned_buildings(surface.mesh, surface.segmentation, *params.own_xy, params.ingest.aoi, 1.0, &outcome.cut_owned);
    std::size_t kept = 0;
    for (char c : owned) kept += c ? 1 : 0;
    report.extra["site_tile"] = {{"own_xy", *params.own_xy}, {"buildings_seen", owned.size()},
                                 {"buildings_owned", kept}, {"owned_cut_by_halo", outcome.cut_owned}};
  }
  const std::vector<char>* keep = params.own_xy ? &owned : nullptr;
  auto out_path = [&](const std::string& rel) { return out.path(rel); };
  PlaneAtlasParams atlas_params;
  atlas_params.texel_size = params.texture.texel_size;
  atlas_params.threads = params.threads;
  plane_atlas_stage(surface, source, atlas_params, out_path, report, keep);
  LodStageResult lod =
      lod_stage(surface, source, georef, params.lod, params.texture, dump_json(extras), out_path, report, keep);
  outcome.buildings = lod.models.size();
  outcome.ok = lod.ok;
  outcome.partial = lod.partial;
  outcome.fallback = lod.fallback;
  outcome.failed = lod.failed;
  if (outcome.failed > 0 && outcome.ok + outcome.partial + outcome.fallback == 0) {
    std::string why;
    for (const std::string& w : report.stages.back().warnings)
      if (why.empty()) why = w;
    throw InputError(params.input, "every one of the " + std::to_string(outcome.failed) +
                                       " buildings failed, nothing written (first: " + why + ")");
  }
  report.extra["source_ray_caster_builds"] = source.caster_builds();
  report.extra["ray_caster_builds"] = RayCaster::builds() - caster_builds_before;
  report.extra["source_ray_caster_seconds"] = source.caster_seconds();
  // 3D Tiles, OpenFlight, report.html, and the removal of formats not asked for (their own ray
  // casters, over the textured patch and each model, are counted in their stages' counts).
  write_viewer_outputs(params.formats, georef, lod.models, &textured, source, out.staging_dir(), out_path,
                       params.threads, report);
  write_json_file(out.path("report.json"), report.to_json());
  out.commit();
  return outcome;
}

}  // namespace owt
