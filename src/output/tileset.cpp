// 3D Tiles 1.1 tileset of a run: root transform from the georeference, building and patch tiles,
// tile metadata; and the coarse (height field) level of the retextured patch.
#include <owt/error.hpp>
#include <owt/raycast.hpp>
#include <owt/render.hpp>
#include <owt/texture.hpp>
#include <owt/tileset.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace owt {

Vec3 transform_point(const Mat4& m, const Vec3& p) {
  return {m[0] * p.x + m[4] * p.y + m[8] * p.z + m[12], m[1] * p.x + m[5] * p.y + m[9] * p.z + m[13],
          m[2] * p.x + m[6] * p.y + m[10] * p.z + m[14]};
}

Mat4 local_to_ecef_matrix(const Georef& g, const Vec3& centre) {
  if (!g.known()) throw UsageError("3D Tiles: the input has no georeference (no SRS), so the site cannot be placed");
  validate_srs(g.srs);
  const Vec3 e0 = local_to_ecef(g, centre);
  Mat4 m{};
  if (g.srs.rfind("ENU:", 0) == 0) {
    // LocalCartesian is affine: its rotation has the east, north and up unit vectors of the
    // tangent point as columns (validate_srs accepted "ENU:lat,lon").
    const std::string rest = g.srs.substr(4);
    const double lat = std::stod(rest.substr(0, rest.find(','))) * M_PI / 180;
    const double lon = std::stod(rest.substr(rest.find(',') + 1)) * M_PI / 180;
    const Vec3 east{-std::sin(lon), std::cos(lon), 0};
    const Vec3 north{-std::sin(lat) * std::cos(lon), -std::sin(lat) * std::sin(lon), std::cos(lat)};
    const Vec3 up{std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat)};
    int c = 0;
    for (const Vec3& col : {east, north, up}) {
      m[std::size_t(4 * c)] = col.x;
      m[std::size_t(4 * c + 1)] = col.y;
      m[std::size_t(4 * c + 2)] = col.z;
      ++c;
    }
  } else {
    // UTM: Jacobian by central differences. A 10 m step keeps the rounding error of the ~6e6 m
    // ECEF values (1e-9 m) below 1e-10 per metre and the truncation error (h^2 / 6R^2) below 1e-12.
    const double h = 10.0;
    for (int c = 0; c < 3; ++c) {
      Vec3 step{0, 0, 0};
      step[c] = h;
      const Vec3 col = (local_to_ecef(g, centre + step) - local_to_ecef(g, centre - step)) / (2 * h);
      m[std::size_t(4 * c)] = col.x;
      m[std::size_t(4 * c + 1)] = col.y;
      m[std::size_t(4 * c + 2)] = col.z;
    }
  }
  // Translation: the exact ECEF point of the centre, reached from the local origin.
  const Vec3 t = e0 - Vec3{m[0] * centre.x + m[4] * centre.y + m[8] * centre.z,
                           m[1] * centre.x + m[5] * centre.y + m[9] * centre.z,
                           m[2] * centre.x + m[6] * centre.y + m[10] * centre.z};
  m[12] = t.x;
  m[13] = t.y;
  m[14] = t.z;
  m[15] = 1.0;
  return m;
}

namespace {

using nlohmann::json;

Box3 padded(Box3 b, double pad) {
  b.min -= Vec3{pad, pad, pad};
  b.max += Vec3{pad, pad, pad};
  return b;
}

json box_json(const Box3& b) {
  const Vec3 c = (b.min + b.max) * 0.5, h = (b.max - b.min) * 0.5;
  return json::array({c.x, c.y, c.z, h.x, 0.0, 0.0, 0.0, h.y, 0.0, 0.0, 0.0, h.z});
}

void extend(Box3& a, const Box3& b) {
  if (b.empty()) return;
  a.extend(b.min);
  a.extend(b.max);
}

json schema() {
  auto scalar = [](const char* type, const char* description) {
    return json{{"type", "SCALAR"}, {"componentType", type}, {"description", description}};
  };
  auto str = [](const char* description) { return json{{"type", "STRING"}, {"description", description}}; };
  json building = {
      {"name", "Building"},
      {"description", "A low-poly building model of the run (report.json 'buildings')"},
      {"properties",
       {{"id", scalar("INT32", "building instance id of the segmentation")},
        {"status", str("ok, fallback (footprint prism) or failed")},
        {"reason", str("why the stitched model was rejected, empty when ok")},
        {"polygons", scalar("UINT32", "planar polygons of the model")},
        {"faces", scalar("UINT32", "triangles of the model")},
        {"volume_m3", scalar("FLOAT64", "volume of the closed solid (m3)")},
        {"texture_coverage", scalar("FLOAT64", "share of texels whose bake ray hit the source")},
        {"distance_rms", scalar("FLOAT64", "RMS distance model -> remeshed building surface (m)")},
        {"distance_p95", scalar("FLOAT64", "95th percentile of that distance (m)")},
        {"distance_max", scalar("FLOAT64", "maximum of that distance (m)")}}}};
  json patch = {{"name", "Patch"},
                {"description", "The retextured surface of the run (textured.glb) and its coarse level"},
                {"properties",
                 {{"level", str("coarse (height field) or full")},
                  {"faces", scalar("UINT32", "triangles of the content")},
                  {"geometric_error_m", scalar("FLOAT64", "vertical error against the full surface (m)")}}}};
  return {{"id", "owtbuild"}, {"name", "owtbuild run outputs"}, {"classes", {{"building", building}, {"patch", patch}}}};
}

}  // namespace

json make_tileset(const TilesetInput& in) {
  const double pad = 0.01;
  Box3 all;
  for (const TilesetBuilding& b : in.buildings) extend(all, b.box);
  if (in.patch) {
    extend(all, in.patch->fine_box);
    extend(all, in.patch->coarse_box);
  }
  if (all.empty()) throw UsageError("3D Tiles: no content with a bounding box");
  const Vec3 centre = (all.min + all.max) * 0.5;
  const Mat4 m = local_to_ecef_matrix(in.georef, centre);
  // How far the affine root transform is from the exact georeference over the site's box.
  double lin_error = 0;
  for (int k = 0; k < 8; ++k) {
    const Vec3 p{k & 1 ? all.max.x : all.min.x, k & 2 ? all.max.y : all.min.y, k & 4 ? all.max.z : all.min.z};
    lin_error = std::max(lin_error, norm(transform_point(m, p) - local_to_ecef(in.georef, p)));
  }
  const double diag = norm(all.extent());

  json children = json::array();
  if (in.patch) {
    const TilesetPatch& p = *in.patch;
    json fine = {{"boundingVolume", {{"box", box_json(padded(p.fine_box, pad))}}},
                 {"geometricError", 0.0},
                 {"content", {{"uri", p.fine_uri}}},
                 {"metadata", {{"class", "patch"}, {"properties", {{"level", "full"}, {"faces", p.fine_faces}}}}}};
    Box3 both = p.fine_box;
    extend(both, p.coarse_box);
    json coarse = {{"boundingVolume", {{"box", box_json(padded(both, pad))}}},
                   {"geometricError", std::max(p.coarse_error, 0.01)},
                   {"refine", "REPLACE"},
                   {"content", {{"uri", p.coarse_uri}}},
                   {"metadata",
                    {{"class", "patch"},
                     {"properties", {{"level", "coarse"}, {"faces", p.coarse_faces}, {"geometric_error_m", p.coarse_error}}}}},
                   {"children", json::array({fine})}};
    children.push_back(coarse);
  }
  for (const TilesetBuilding& b : in.buildings) {
    if (b.box.empty() || b.uri.empty()) continue;
    json props = {{"id", b.id}, {"status", b.status}, {"reason", b.reason}};
    const json& f = b.figures;
    for (const char* k : {"polygons", "faces", "volume_m3", "texture_coverage"})
      if (f.contains(k) && f[k].is_number()) props[k] = f[k];
    if (f.contains("distance_to_remeshed") && f["distance_to_remeshed"].is_object())
      for (const char* k : {"rms", "p95", "max"})
        if (f["distance_to_remeshed"].contains(k) && f["distance_to_remeshed"][k].is_number())
          props[std::string("distance_") + k] = f["distance_to_remeshed"][k];
    children.push_back({{"boundingVolume", {{"box", box_json(padded(b.box, pad))}}},
                        {"geometricError", 0.0},
                        {"content", {{"uri", b.uri}}},
                        {"metadata", {{"class", "building"}, {"properties", props}}}});
  }
  double child_error = 0;
  for (const json& c : children) child_error = std::max(child_error, c["geometricError"].get<double>());
  const double root_error = std::max(diag, 2 * child_error);
  const Geodetic geo = local_to_geodetic(in.georef, centre);
  json root = {{"transform", json::array()},
               {"boundingVolume", {{"box", box_json(padded(all, pad))}}},
               {"geometricError", root_error},
               {"refine", "ADD"},
               {"children", children}};
  for (double v : m) root["transform"].push_back(v);
  json doc = {{"asset",
               {{"version", "1.1"},
                {"generator", "owtbuild"},
                {"extras",
                 {{"srs", in.georef.srs},
                  {"srs_origin", {in.georef.origin.x, in.georef.origin.y, in.georef.origin.z}},
                  {"transform_centre_local", {centre.x, centre.y, centre.z}},
                  {"transform_centre_lat_lon_height", {geo.lat_deg, geo.lon_deg, geo.height_m}},
                  {"transform_max_error_m", lin_error}}}}},
              {"schema", schema()},
              {"geometricError", root_error},
              {"root", root}};
  return doc;
}

CoarsePatch make_coarse_patch(const TriangleSoup& fine, const std::vector<Image>& textures,
                              const CoarsePatchParams& params) {
  if (fine.num_faces() == 0) throw UsageError("coarse patch: empty mesh");
  if (!(params.spacing > 0) || !(params.texel > 0)) throw UsageError("coarse patch: spacing and texel must be > 0");
  const Box3 box = fine.bbox();
  const Vec3 ext = box.extent();
  const double top = box.max.z + 1.0, depth = ext.z + 2.0;
  const int nx = std::max(2, int(std::ceil(ext.x / params.spacing)) + 1);
  const int ny = std::max(2, int(std::ceil(ext.y / params.spacing)) + 1);
  const double sx = ext.x / (nx - 1), sy = ext.y / (ny - 1);
  double texel = params.texel;
  const int max_side = 4096;
  texel = std::max({texel, ext.x / max_side, ext.y / max_side});
  const int w = std::max(1, int(std::ceil(ext.x / texel))), h = std::max(1, int(std::ceil(ext.y / texel)));

  RayCaster scene(fine);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> z(std::size_t(nx) * ny, nan);
  std::vector<double> ztex(std::size_t(w) * h, nan);
  CoarsePatch out;
  out.image.width = w;
  out.image.height = h;
  out.image.channels = 3;
  out.image.pixels.assign(std::size_t(w) * h * 3, 128);
  const int threads = params.threads > 0 ? params.threads : tbb::info::default_concurrency();
  tbb::task_arena arena(std::max(1, threads));
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, ny), [&](const tbb::blocked_range<int>& r) {
      std::vector<Vec3> o(static_cast<std::size_t>(nx)), d(static_cast<std::size_t>(nx), Vec3{0, 0, -1});
      std::vector<RayHit> hit(static_cast<std::size_t>(nx));
      for (int j = r.begin(); j < r.end(); ++j) {
        for (int i = 0; i < nx; ++i) o[std::size_t(i)] = {box.min.x + i * sx, box.min.y + j * sy, top};
        scene.first_hits(o.data(), d.data(), o.size(), depth, hit.data());
        for (int i = 0; i < nx; ++i)
          if (hit[std::size_t(i)].face >= 0) z[std::size_t(j) * nx + i] = top - hit[std::size_t(i)].t;
      }
    });
    tbb::parallel_for(tbb::blocked_range<int>(0, h), [&](const tbb::blocked_range<int>& r) {
      std::vector<Vec3> o(static_cast<std::size_t>(w)), d(static_cast<std::size_t>(w), Vec3{0, 0, -1});
      std::vector<RayHit> hit(static_cast<std::size_t>(w));
      for (int row = r.begin(); row < r.end(); ++row) {
        const double y = box.min.y + (h - row - 0.5) * texel;  // top row first
        for (int i = 0; i < w; ++i) o[std::size_t(i)] = {box.min.x + (i + 0.5) * texel, y, top};
        scene.first_hits(o.data(), d.data(), o.size(), depth, hit.data());
        for (int i = 0; i < w; ++i) {
          const RayHit& s = hit[std::size_t(i)];
          if (s.face < 0) continue;
          ztex[std::size_t(row) * w + i] = top - s.t;
          const std::array<float, 3> c = sample_texture(fine, textures, std::size_t(s.face), {1.0 - s.b1 - s.b2, double(s.b1), double(s.b2)});
          uint8_t* px = out.image.at(i, row);
          for (int k = 0; k < 3; ++k) px[k] = uint8_t(std::clamp(c[std::size_t(k)] * 255.0f + 0.5f, 0.0f, 255.0f));
        }
      }
    });
  });

  // Grid triangles (counter-clockwise seen from above), UVs from the image footprint.
  TriangleSoup& s = out.soup;
  const double uw = w * texel, vh = h * texel;
  std::vector<uint32_t> vid(z.size(), UINT32_MAX);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double zz = z[std::size_t(j) * nx + i];
      if (std::isnan(zz)) continue;
      vid[std::size_t(j) * nx + i] = uint32_t(s.positions.size());
      s.positions.push_back({box.min.x + i * sx, box.min.y + j * sy, zz});
    }
  auto uv_of = [&](uint32_t v) {
    const Vec3& p = s.positions[v];
    return Vec2f{float((p.x - box.min.x) / uw), float((p.y - box.min.y) / vh)};
  };
  auto cell_ok = [&](int i, int j) {
    return vid[std::size_t(j) * nx + i] != UINT32_MAX && vid[std::size_t(j) * nx + i + 1] != UINT32_MAX &&
           vid[std::size_t(j + 1) * nx + i] != UINT32_MAX && vid[std::size_t(j + 1) * nx + i + 1] != UINT32_MAX;
  };
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      if (!cell_ok(i, j)) continue;
      const uint32_t a = vid[std::size_t(j) * nx + i], b = vid[std::size_t(j) * nx + i + 1],
                     c = vid[std::size_t(j + 1) * nx + i + 1], d = vid[std::size_t(j + 1) * nx + i];
      for (const Tri& t : {Tri{a, b, c}, Tri{a, c, d}}) {
        s.triangles.push_back(t);
        for (uint32_t v : t) s.corner_uvs.push_back(uv_of(v));
      }
    }
  if (s.triangles.empty()) throw UsageError("coarse patch: no grid cell hits the surface");
  s.face_material.assign(s.triangles.size(), 0);
  Material mat;
  mat.name = "patch_coarse";
  mat.texture_path = "patch_coarse.png";
  mat.texture_data = std::make_shared<const std::string>(encode_png(out.image));
  s.materials.push_back(mat);

  // Vertical error of the grid against the top of the fine surface, over every texel that hit it
  // and lies in a grid cell that exists. The split (a, b, c) / (a, c, d) runs along s = t.
  for (int row = 0; row < h; ++row)
    for (int i = 0; i < w; ++i) {
      const double zf = ztex[std::size_t(row) * w + i];
      if (std::isnan(zf)) continue;
      const double x = (i + 0.5) * texel / sx, y = (h - row - 0.5) * texel / sy;
      const int ci = std::min(nx - 2, int(x)), cj = std::min(ny - 2, int(y));
      if (ci < 0 || cj < 0 || !cell_ok(ci, cj)) continue;
      const double u = std::clamp(x - ci, 0.0, 1.0), v = std::clamp(y - cj, 0.0, 1.0);
      const double z00 = z[std::size_t(cj) * nx + ci], z10 = z[std::size_t(cj) * nx + ci + 1],
                   z11 = z[std::size_t(cj + 1) * nx + ci + 1], z01 = z[std::size_t(cj + 1) * nx + ci];
      const double zg = u >= v ? z00 + u * (z10 - z00) + v * (z11 - z10) : z00 + v * (z01 - z00) + u * (z11 - z01);
      out.error = std::max(out.error, std::fabs(zf - zg));
    }
  return out;
}

}  // namespace owt
