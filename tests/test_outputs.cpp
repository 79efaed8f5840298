// Viewer outputs: 3D Tiles root transform and tiles, the coarse patch, OpenFlight through OSG,
// the Embree renderer and report.html.
#include "test_support.hpp"

#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/io.hpp>
#include <owt/openflight.hpp>
#include <owt/outputs.hpp>
#include <owt/render.hpp>
#include <owt/report_html.hpp>
#include <owt/run.hpp>
#include <owt/texture.hpp>
#include <owt/tileset.hpp>

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <GeographicLib/UTMUPS.hpp>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <algorithm>
#include <filesystem>
#include <functional>

using namespace owt;
using owt_test::TempDir;
using owt_test::box_soup;

namespace {

// WGS84 geodetic -> ECEF in closed form (independent of GeographicLib).
Vec3 geodetic_to_ecef_closed_form(double lat_deg, double lon_deg, double h) {
  const double a = 6378137.0, f = 1 / 298.257223563, e2 = f * (2 - f);
  const double lat = lat_deg * M_PI / 180, lon = lon_deg * M_PI / 180;
  const double n = a / std::sqrt(1 - e2 * std::sin(lat) * std::sin(lat));
  return {(n + h) * std::cos(lat) * std::cos(lon), (n + h) * std::cos(lat) * std::sin(lon), (n * (1 - e2) + h) * std::sin(lat)};
}

Vec3 utm_to_ecef(int zone, bool north, const Vec3& s) {
  double lat, lon;
  GeographicLib::UTMUPS::Reverse(zone, north, s.x, s.y, lat, lon);
  Vec3 e;
  GeographicLib::Geocentric::WGS84().Forward(lat, lon, s.z, e.x, e.y, e.z);
  return e;
}


// Per-corner UVs from the XY position scaled into [0,1] over `box`.
void planar_uvs(TriangleSoup& s) {
  const Box3 b = s.bbox();
  s.corner_uvs.clear();
  for (std::size_t f = 0; f < s.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      const Vec3 p = s.corner(f, k);
      s.corner_uvs.push_back({float((p.x - b.min.x) / std::max(1e-9, b.extent().x)),
                              float((p.y - b.min.y) / std::max(1e-9, b.extent().y))});
    }
}

Image checker(int w, int h) {
  Image img;
  img.width = w;
  img.height = h;
  img.channels = 3;
  img.pixels.resize(std::size_t(w) * h * 3);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      uint8_t* p = img.at(x, y);
      const bool on = ((x / 8) + (y / 8)) % 2 == 0;
      p[0] = on ? 200 : 40;
      p[1] = on ? 60 : 180;
      p[2] = 90;
    }
  return img;
}

// The first POSITION value of the first primitive of a GLB as stored (glTF frame), plus the
// translation of its node.
Vec3 first_glb_position(const std::string& path) {
  const std::string bytes = owt_test::slurp(path);
  uint32_t json_len;
  std::memcpy(&json_len, bytes.data() + 12, 4);
  const nlohmann::json doc = nlohmann::json::parse(bytes.substr(20, json_len));
  const std::size_t bin = 20 + json_len + 8;
  const auto& acc = doc["accessors"][doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>()];
  const auto& view = doc["bufferViews"][acc["bufferView"].get<int>()];
  const std::size_t off = bin + view.value("byteOffset", 0) + acc.value("byteOffset", 0);
  float v[3];
  std::memcpy(v, bytes.data() + off, 12);
  Vec3 t{0, 0, 0};
  for (const auto& n : doc["nodes"])
    if (n.contains("translation")) t = {n["translation"][0], n["translation"][1], n["translation"][2]};
  return Vec3{v[0], v[1], v[2]} + t;
}

}  // namespace

TEST(Tileset, EnuRootTransformIsExact) {
  Georef g{"ENU:47.3769,8.5417", {12.5, -40.0, 3.0}};
  const Vec3 centre{60, 25, 8};
  const Mat4 m = local_to_ecef_matrix(g, centre);
  GeographicLib::LocalCartesian lc(47.3769, 8.5417, 0.0, GeographicLib::Geocentric::WGS84());
  for (const Vec3& p : {Vec3{0, 0, 0}, Vec3{60, 25, 8}, Vec3{-500, 800, 40}, Vec3{2000, -1500, -20}}) {
    const Vec3 s = g.origin + p;
    double lat, lon, h;
    lc.Reverse(s.x, s.y, s.z, lat, lon, h);
    Vec3 want;
    GeographicLib::Geocentric::WGS84().Forward(lat, lon, h, want.x, want.y, want.z);
    const Vec3 got = transform_point(m, p);
    EXPECT_LT(norm(got - want), 1e-6) << p.x << "," << p.y;
    EXPECT_LT(norm(got - geodetic_to_ecef_closed_form(lat, lon, h)), 1e-5);
  }
  // The columns are orthonormal (a rigid frame: east, north, up).
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) {
      double d = 0;
      for (int k = 0; k < 3; ++k) d += m[std::size_t(4 * a + k)] * m[std::size_t(4 * b + k)];
      EXPECT_NEAR(d, a == b ? 1.0 : 0.0, 1e-12);
    }
}

TEST(Tileset, UtmRootTransformMatchesGeographicLibOverTheSite) {
  // The bundled sample's georeference (EPSG:32633, 15.376 E).
  Georef g{"EPSG:32633", {526520.0, 5623010.0, 0.0}};
  const Vec3 centre{40, 30, 10};
  const Mat4 m = local_to_ecef_matrix(g, centre);
  EXPECT_LT(norm(transform_point(m, centre) - utm_to_ecef(33, true, g.origin + centre)), 1e-6);
  double worst = 0;
  for (double dx : {-100.0, 0.0, 100.0})
    for (double dy : {-100.0, 0.0, 100.0})
      for (double dz : {-20.0, 30.0}) {
        const Vec3 p = centre + Vec3{dx, dy, dz};
        worst = std::max(worst, norm(transform_point(m, p) - utm_to_ecef(33, true, g.origin + p)));
      }
  // Second order in the distance: d^2 / 2R = 3 mm at 141 m.
  EXPECT_LT(worst, 3e-3);
  EXPECT_GT(worst, 0.0);
  // The UTM scale factor is in the transform: one grid metre east is 1/k ground metres on the
  // ellipsoid, times (N + h) / N at height h (N: the prime vertical radius of curvature).
  double lat, lon, gamma, k;
  GeographicLib::UTMUPS::Reverse(33, true, g.origin.x + centre.x, g.origin.y + centre.y, lat, lon, gamma, k);
  const double e2 = (1 / 298.257223563) * (2 - 1 / 298.257223563), sl = std::sin(lat * M_PI / 180);
  const double n_radius = 6378137.0 / std::sqrt(1 - e2 * sl * sl);
  EXPECT_NEAR(std::sqrt(m[0] * m[0] + m[1] * m[1] + m[2] * m[2]), (1.0 / k) * (n_radius + centre.z) / n_radius, 1e-8);
  // A southern zone too.
  Georef s{"EPSG:32756", {334000.0, 6252000.0, 25.0}};  // Sydney
  const Mat4 ms = local_to_ecef_matrix(s, {0, 0, 0});
  EXPECT_LT(norm(transform_point(ms, {50, -70, 5}) - utm_to_ecef(56, false, s.origin + Vec3{50, -70, 5})), 1e-3);
  EXPECT_THROW(local_to_ecef_matrix(Georef{}, {0, 0, 0}), UsageError);
}

TEST(Tileset, GltfYUpContentLandsAtTheRightEcefPoint) {
  // A model vertex at a known local point, written the way the run writes models.
  TempDir dir;
  Georef g{"EPSG:32633", {526520.0, 5623010.0, 0.0}};
  const Vec3 p{17.25, -8.5, 6.75};
  TriangleSoup s;
  s.positions = {p, p + Vec3{3, 0, 0}, p + Vec3{0, 4, 0}};
  s.triangles = {{0, 1, 2}};
  write_glb(dir.file("m.glb"), s);
  const Vec3 gl = first_glb_position(dir.file("m.glb"));
  EXPECT_NEAR(gl.x, p.x, 1e-5);
  EXPECT_NEAR(gl.y, p.z, 1e-5);
  EXPECT_NEAR(gl.z, -p.y, 1e-5);
  // 3D Tiles: glTF Y-up -> Z-up is a +90 degree rotation about X: (x, y, z) -> (x, -z, y).
  const Vec3 zup{gl.x, -gl.z, gl.y};
  TilesetInput in;
  in.georef = g;
  TilesetBuilding b;
  b.id = 0;
  b.status = "ok";
  b.uri = "m.glb";
  b.box = s.bbox();
  in.buildings.push_back(b);
  const nlohmann::json ts = make_tileset(in);
  Mat4 m{};
  for (int i = 0; i < 16; ++i) m[std::size_t(i)] = ts["root"]["transform"][i].get<double>();
  const Vec3 want = utm_to_ecef(33, true, g.origin + p);
  EXPECT_LT(norm(transform_point(m, zup) - want), 1e-4);
  // And that ECEF point has the latitude/longitude of the UTM point.
  double lat, lon;
  GeographicLib::UTMUPS::Reverse(33, true, g.origin.x + p.x, g.origin.y + p.y, lat, lon);
  double glat, glon, gh;
  const Vec3 e = transform_point(m, zup);
  GeographicLib::Geocentric::WGS84().Reverse(e.x, e.y, e.z, glat, glon, gh);
  EXPECT_NEAR(glat, lat, 1e-9);
  EXPECT_NEAR(glon, lon, 1e-9);
  EXPECT_NEAR(gh, p.z, 1e-4);
}

TEST(Tileset, DocumentHasTilesMetadataAndBoxesThatHoldTheContent) {
  TempDir dir;
  Georef g{"ENU:50.0,15.0", {0, 0, 0}};
  TilesetInput in;
  in.georef = g;
  const TriangleSoup a = box_soup({0, 0, 0}, {10, 8, 6}), c = box_soup({20.123456, 3, 0}, {31, 9.5, 12.25});
  write_glb(dir.file("a.glb"), a);
  write_glb(dir.file("c.glb"), c);
  int id = 0;
  for (const TriangleSoup* s : {&a, &c}) {
    TilesetBuilding b;
    b.id = id++;
    b.status = id == 1 ? "ok" : "fallback";
    b.reason = id == 1 ? "" : "not closed";
    b.uri = id == 1 ? "a.glb" : "c.glb";
    b.box = s->bbox();
    b.figures = {{"id", b.id}, {"polygons", 6}, {"faces", 12}, {"texture_coverage", 0.8},
                 {"distance_to_remeshed", {{"rms", 0.02}, {"p95", 0.04}, {"max", 0.3}}}};
    in.buildings.push_back(b);
  }
  TilesetPatch p;
  p.fine_uri = "../textured.glb";
  p.coarse_uri = "patch_coarse.glb";
  p.fine_box.extend({-5, -5, -1});
  p.fine_box.extend({40, 30, 12});
  p.coarse_box = p.fine_box;
  p.coarse_error = 4.5;
  p.fine_faces = 1000;
  p.coarse_faces = 50;
  in.patch = p;
  const nlohmann::json ts = make_tileset(in);
  EXPECT_EQ(ts["asset"]["version"], "1.1");
  ASSERT_EQ(ts["root"]["transform"].size(), 16u);
  EXPECT_EQ(ts["root"]["refine"], "ADD");
  ASSERT_EQ(ts["root"]["children"].size(), 3u);
  const auto& coarse = ts["root"]["children"][0];
  EXPECT_EQ(coarse["content"]["uri"], "patch_coarse.glb");
  EXPECT_EQ(coarse["refine"], "REPLACE");
  EXPECT_DOUBLE_EQ(coarse["geometricError"].get<double>(), 4.5);
  EXPECT_EQ(coarse["children"][0]["content"]["uri"], "../textured.glb");
  EXPECT_EQ(coarse["children"][0]["geometricError"], 0.0);
  EXPECT_GE(ts["geometricError"].get<double>(), 2 * 4.5);
  EXPECT_TRUE(ts["schema"]["classes"].contains("building"));
  for (int i = 0; i < 2; ++i) {
    const auto& t = ts["root"]["children"][std::size_t(i) + 1];
    EXPECT_EQ(t["metadata"]["class"], "building");
    EXPECT_EQ(t["metadata"]["properties"]["id"], i);
    EXPECT_EQ(t["metadata"]["properties"]["status"], i == 0 ? "ok" : "fallback");
    EXPECT_DOUBLE_EQ(t["metadata"]["properties"]["distance_p95"].get<double>(), 0.04);
    for (const auto& [name, _] : t["metadata"]["properties"].items())
      EXPECT_TRUE(ts["schema"]["classes"]["building"]["properties"].contains(name)) << name;
    // Every vertex of the written GLB, read back into the Z-up frame, lies in the tile's box.
    const auto& bx = t["boundingVolume"]["box"];
    const TriangleSoup back = read_gltf(dir.file(t["content"]["uri"].get<std::string>()), nullptr);
    ASSERT_GT(back.num_vertices(), 0u);
    for (const Vec3& v : back.positions) {
      EXPECT_LE(std::fabs(v.x - bx[0].get<double>()), bx[3].get<double>());
      EXPECT_LE(std::fabs(v.y - bx[1].get<double>()), bx[7].get<double>());
      EXPECT_LE(std::fabs(v.z - bx[2].get<double>()), bx[11].get<double>());
    }
    // The root box holds the tile's box.
    const auto& rb = ts["root"]["boundingVolume"]["box"];
    for (int k = 0; k < 3; ++k)
      EXPECT_LE(std::fabs(bx[k].get<double>() - rb[k].get<double>()) + bx[3 + 4 * k].get<double>(),
                rb[3 + 4 * k].get<double>() + 1e-9);
  }
  EXPECT_THROW(make_tileset(TilesetInput{Georef{"ENU:50,15", {}}, {}, std::nullopt}), UsageError);
}

TEST(Tileset, CoarsePatchOfAFlatGroundIsExactAndABuildingSetsTheError) {
  TriangleSoup ground;
  ground.positions = {{0, 0, 2}, {40, 0, 2}, {40, 30, 2}, {0, 30, 2}};
  ground.triangles = {{0, 1, 2}, {0, 2, 3}};
  planar_uvs(ground);
  ground.face_material = {0, 0};
  ground.materials.push_back(Material{});
  ground.materials[0].name = "g";
  ground.materials[0].texture_path = "mem";
  std::vector<Image> tex{checker(64, 64)};
  CoarsePatchParams cp;
  cp.spacing = 2.0;
  cp.texel = 0.5;
  const CoarsePatch flat = make_coarse_patch(ground, tex, cp);
  EXPECT_EQ(flat.soup.num_faces(), std::size_t(20 * 15 * 2));
  EXPECT_LT(flat.error, 1e-3);
  EXPECT_EQ(flat.image.width, 80);
  EXPECT_EQ(flat.image.height, 60);
  for (const Vec3& v : flat.soup.positions) EXPECT_NEAR(v.z, 2.0, 1e-3);
  // The image is the ground's texture seen from above: its top-left texel is the texture's
  // top-left colour (v up: texture row 0 is at y = 30).
  EXPECT_EQ(int(flat.image.at(0, 0)[0]), 200);
  EXPECT_TRUE(flat.soup.materials[0].texture_data && !flat.soup.materials[0].texture_data->empty());
  // A 7 m high block on the ground: the grid drapes over it, the error is near its height.
  TriangleSoup scene = ground;
  TriangleSoup block = box_soup({10.3, 10.3, 2}, {19.7, 17.7, 9});
  block.face_material.assign(block.num_faces(), 0);
  block.materials = ground.materials;
  planar_uvs(block);
  append_soup(scene, block);
  const CoarsePatch draped = make_coarse_patch(scene, tex, cp);
  EXPECT_GT(draped.error, 3.0);
  EXPECT_LE(draped.error, 7.0 + 1e-3);
  EXPECT_THROW(make_coarse_patch(TriangleSoup{}, tex, cp), UsageError);
}

TEST(OpenFlight, ModelAndSiteReadBackInOsg) {
  TempDir dir;
  write_image(dir.file("atlas.png"), checker(32, 32));
  TriangleSoup a = box_soup({0, 0, 0}, {10, 8, 6});
  planar_uvs(a);
  a.face_material.assign(a.num_faces(), 0);
  Material m;
  m.name = "atlas";
  m.texture_path = dir.file("atlas.png");
  a.materials.push_back(m);
  std::filesystem::create_directories(dir.path / "b0");
  std::filesystem::create_directories(dir.path / "b1");
  write_openflight(dir.file("b0/model.flt"), a);
  // The texture is copied beside the model and named by file name only; its OpenFlight
  // attribute file goes beside it, never into the working directory.
  EXPECT_TRUE(std::filesystem::exists(dir.file("b0/atlas.png")));
  EXPECT_TRUE(std::filesystem::exists(dir.file("b0/atlas.png.attr")));
  EXPECT_FALSE(std::filesystem::exists("atlas.png.attr"));
  EXPECT_EQ(owt_test::slurp(dir.file("b0/model.flt")).find(dir.path.string()), std::string::npos);
  const OpenFlightCounts c0 = read_openflight_counts(dir.file("b0/model.flt"));
  EXPECT_EQ(c0.polygons, a.num_faces());
  EXPECT_EQ(c0.vertices, 3 * a.num_faces());
  ASSERT_EQ(c0.textures.size(), 1u);
  EXPECT_EQ(c0.textures[0], "atlas.png");
  // An untextured second building, and the site referencing both.
  TriangleSoup b = box_soup({20, 0, 0}, {24, 4, 9});
  write_openflight(dir.file("b1/model.flt"), b);
  const OpenFlightCounts c1 = read_openflight_counts(dir.file("b1/model.flt"));
  EXPECT_EQ(c1.polygons, b.num_faces());
  EXPECT_TRUE(c1.textures.empty());
  write_openflight_site(dir.file("site.flt"), {"b0/model.flt", "b1/model.flt"});
  const OpenFlightCounts site = read_openflight_counts(dir.file("site.flt"));
  EXPECT_EQ(site.external_refs, 2u);
  EXPECT_EQ(site.polygons, a.num_faces() + b.num_faces());
  EXPECT_EQ(site.vertices, 3 * (a.num_faces() + b.num_faces()));
  EXPECT_THROW(read_openflight_counts(dir.write("bad.flt", "not an openflight file")), InputError);
}

TEST(Render, TexturedQuadInFrontOfTheCamera) {
  TriangleSoup q;
  q.positions = {{-1, 0, -1}, {1, 0, -1}, {1, 0, 1}, {-1, 0, 1}};
  q.triangles = {{0, 1, 2}, {0, 2, 3}};
  q.face_material = {0, 0};
  Material m;
  m.diffuse = {1.f, 0.f, 0.f};
  q.materials.push_back(m);
  RayCaster scene(q);
  Camera cam;
  cam.eye = {0, -5, 0};
  cam.target = {0, 0, 0};
  cam.width = 64;
  cam.height = 48;
  RenderParams rp;
  rp.light = {0, -1, 0};
  const Image img = render_view(scene, q, {Image{}}, cam, rp);
  ASSERT_EQ(img.width, 64);
  const uint8_t* c = img.at(32, 24);
  EXPECT_EQ(int(c[0]), 255);
  EXPECT_EQ(int(c[1]), 0);
  const uint8_t* corner = img.at(0, 0);
  EXPECT_EQ(int(corner[0]), int(rp.background[0]));
  EXPECT_EQ(int(corner[2]), int(rp.background[2]));
  // The quad spans 2 m at 5 m: tan(half) = 0.2 against tan(20 deg) = 0.364 of the view.
  int red_rows = 0;
  for (int y = 0; y < img.height; ++y) red_rows += img.at(32, y)[1] == 0;
  EXPECT_NEAR(red_rows, 48 * 0.2 / std::tan(20 * M_PI / 180), 2.0);
  const std::string png = encode_png(img);
  EXPECT_EQ(png.substr(1, 3), "PNG");
  const std::vector<Camera> cams = views_around(q.bbox(), 3);
  ASSERT_EQ(cams.size(), 3u);
  for (const Camera& v : cams) EXPECT_GT(v.eye.z, 0.0);
}

TEST(ReportHtml, OneCardPerBuildingWithPicturesAndEscapedText) {
  TempDir dir;
  TriangleSoup src = box_soup({0, 0, 0}, {10, 8, 6});
  TriangleSoup model = box_soup({0.2, 0.2, 0}, {9.8, 7.8, 5.9});
  write_glb(dir.file("b0.glb"), model);
  nlohmann::json report = {
      {"parameters", {{"input", "site<1>"}}},
      {"georeference", {{"srs", "EPSG:32633"}, {"origin_lat_lon_height", {50.7, 15.3, 0.0}}}},
      {"stages", {{{"name", "remesh"}, {"seconds", 1.5}, {"peak_memory_mb", 100}, {"warnings", {"hole <near> wall"}}}}},
      {"buildings",
       {{{"id", 0}, {"status", "ok"}, {"reason", ""}, {"polygons", 6}, {"faces", 12}, {"texture_coverage", 0.9}},
        {{"id", 1}, {"status", "failed"}, {"reason", "<script>alert(1)</script>"}}}}};
  PictureParams pp;
  pp.views = 3;
  pp.width = 80;
  pp.height = 60;
  const Source source(src);
  const auto pics = render_building_pictures(source, report["buildings"],
                                             [&](int id) { return id == 0 ? dir.file("b0.glb") : dir.file("none.glb"); }, pp);
  ASSERT_EQ(pics.size(), 1u);
  EXPECT_EQ(pics[0].source_png.size(), 3u);
  EXPECT_EQ(pics[0].model_png.size(), 3u);
  const std::string html = report_html(report, pics);
  auto count = [&](const std::string& what) {
    std::size_t n = 0;
    for (std::size_t p = html.find(what); p != std::string::npos; p = html.find(what, p + 1)) ++n;
    return n;
  };
  EXPECT_EQ(count("class=\"card building\""), 2u);
  EXPECT_EQ(count("<img "), 6u);
  EXPECT_EQ(count("src=\"data:image/png;base64,"), 6u);
  EXPECT_EQ(count("<script>"), 0u);
  EXPECT_EQ(count("&lt;script&gt;"), 1u);
  EXPECT_EQ(count("hole &lt;near&gt; wall"), 1u);
  EXPECT_EQ(count("://"), 0u);  // nothing from the network
}

TEST(ReportHtml, SummaryCountsEveryStatusUnderItsOwnName) {
  nlohmann::json report = {{"buildings",
                            {{{"id", 0}, {"status", "ok"}},
                             {{"id", 1}, {"status", "partial"}},
                             {{"id", 2}, {"status", "partial"}},
                             {{"id", 3}, {"status", "fallback"}},
                             {{"id", 4}, {"status", "failed"}}}}};
  const std::string html = report_html(report, {});
  EXPECT_NE(html.find("5 buildings: 1 ok, 2 partial, 1 fallback, 1 failed."), std::string::npos);
  EXPECT_NE(html.find("<span class=\"badge partial\">partial</span>"), std::string::npos);
}

TEST(Outputs, ParseFormats) {
  const OutputFormats all = parse_formats("all");
  EXPECT_EQ(formats_string(all), "glb,obj,cityjson,3dtiles,flt,html");
  const OutputFormats some = parse_formats("glb,3dtiles");
  EXPECT_TRUE(some.glb && some.tiles);
  EXPECT_FALSE(some.obj || some.cityjson || some.flt || some.html);
  EXPECT_THROW(parse_formats("glb,fbx"), UsageError);
  EXPECT_THROW(parse_formats(""), UsageError);
}

TEST(Outputs, UnselectedFormatsAreRemovedFromTheRunFolder) {
  namespace fs = std::filesystem;
  TempDir dir;
  for (const char* f : {"textured.obj", "textured.mtl", "textured_atlas0.png", "textured.glb", "buildings.city.json",
                        "remeshed.ply", "report.json", "buildings/0/model.obj", "buildings/0/model.mtl",
                        "buildings/0/model_atlas0.png", "buildings/0/model.glb", "buildings/0/model.flt",
                        "buildings/0/planes.png"})
    dir.write(f, "x");
  // glb and OpenFlight only: OBJ files go, the model atlas stays for the .flt.
  remove_unselected_outputs(dir.path.string(), parse_formats("glb,flt"));
  for (const char* gone : {"textured.obj", "textured.mtl", "textured_atlas0.png", "buildings.city.json",
                           "buildings/0/model.obj", "buildings/0/model.mtl"})
    EXPECT_FALSE(fs::exists(dir.path / gone)) << gone;
  for (const char* kept : {"textured.glb", "remeshed.ply", "report.json", "buildings/0/model.glb",
                           "buildings/0/model_atlas0.png", "buildings/0/model.flt", "buildings/0/planes.png"})
    EXPECT_TRUE(fs::exists(dir.path / kept)) << kept;
  remove_unselected_outputs(dir.path.string(), parse_formats("cityjson"));
  EXPECT_FALSE(fs::exists(dir.path / "buildings/0/model.glb"));
  EXPECT_FALSE(fs::exists(dir.path / "buildings/0/model_atlas0.png"));
  EXPECT_FALSE(fs::exists(dir.path / "textured.glb"));
}

TEST(Outputs, RunWithTilesAndHtmlButNoGlbMovesTheContentUnderTiles) {
  namespace fs = std::filesystem;
  const std::string sample = std::string(OWT_DATA_DIR) + "/samples/tiny-1";
  TempDir dir;
  RunParams p;
  p.input = sample + "/production";
  p.output_dir = dir.file("out");
  p.bare_earth = sample + "/bare_earth.obj";
  p.remesh.voxel_size = 0.2;
  p.texture.texel_size = 0.1;
  p.formats = parse_formats("3dtiles,html");
  const RunOutcome r = run_pipeline(p);
  ASSERT_GE(r.ok + r.fallback, 1u);
  const fs::path out = p.output_dir;
  for (const char* kept : {"tiles/tileset.json", "tiles/patch_coarse.glb", "tiles/textured.glb", "tiles/buildings/0.glb",
                           "report.html", "report.json", "remeshed.ply"})
    EXPECT_TRUE(fs::exists(out / kept)) << kept;
  for (const char* gone : {"textured.glb", "textured.obj", "buildings/0/model.glb", "buildings/0/model.obj",
                           "buildings.city.json", "site.flt", "buildings/0/model.flt"})
    EXPECT_FALSE(fs::exists(out / gone)) << gone;
  const nlohmann::json ts = nlohmann::json::parse(owt_test::slurp((out / "tiles/tileset.json").string()));
  std::vector<std::string> uris;
  std::function<void(const nlohmann::json&)> walk = [&](const nlohmann::json& t) {
    if (t.contains("content")) uris.push_back(t["content"]["uri"]);
    if (t.contains("children"))
      for (const auto& c : t["children"]) walk(c);
  };
  walk(ts["root"]);
  for (const std::string& u : uris) EXPECT_TRUE(fs::exists(out / "tiles" / u)) << u;
  EXPECT_NE(std::find(uris.begin(), uris.end(), "buildings/0.glb"), uris.end());
  // The page still has the model's pictures (from the moved GLB).
  const std::string html = owt_test::slurp((out / "report.html").string());
  EXPECT_NE(html.find("class=\"view model\""), std::string::npos);
  const nlohmann::json rep = nlohmann::json::parse(owt_test::slurp((out / "report.json").string()));
  EXPECT_EQ(rep["parameters"]["formats"], "3dtiles,html");
}
