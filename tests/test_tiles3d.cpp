// Cesium 3D Tiles reader: synthetic tilesets written here with known ECEF triangles (b3dm with
// glTF 1.0 + CESIUM_RTC, b3dm with glTF 2.0 + feature-table RTC_CENTER and a tile transform, a
// KHR_mesh_quantization .glb, a Draco .glb, external tilesets, absent children, REPLACE vs ADD),
// bad input, and the real Chongqing export (skipped when absent).
#include <gtest/gtest.h>

#include <owt/error.hpp>
#include <owt/georef.hpp>
#include <owt/io.hpp>
#include <owt/remesh.hpp>
#include <owt/tiles3d.hpp>

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <draco/compression/encode.h>
#include <draco/mesh/triangle_soup_mesh_builder.h>
#include <nlohmann/json.hpp>

#include "test_support.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <functional>
#include <filesystem>
#include <map>
#include <optional>
#include <unordered_map>

namespace fs = std::filesystem;
using nlohmann::json;
using owt::Vec3;
using owt_test::TempDir;

namespace {

// The site: an ENU frame whose latitude/longitude the reader prints exactly (9 decimals) and
// whose height is whole millimetres, so the reader's frame is this one.
constexpr double kLat = 29.3, kLon = 106.5, kH = 300.25;

Vec3 enu_to_ecef(const Vec3& p) {
  static const GeographicLib::LocalCartesian lc(kLat, kLon, kH, GeographicLib::Geocentric::WGS84());
  double lat, lon, h;
  lc.Reverse(p.x, p.y, p.z, lat, lon, h);
  Vec3 e;
  GeographicLib::Geocentric::WGS84().Forward(lat, lon, h, e.x, e.y, e.z);
  return e;
}

Vec3 ecef_to_enu(const Vec3& e) {
  static const GeographicLib::LocalCartesian lc(kLat, kLon, kH, GeographicLib::Geocentric::WGS84());
  double lat, lon, h;
  GeographicLib::Geocentric::WGS84().Reverse(e.x, e.y, e.z, lat, lon, h);
  Vec3 p;
  lc.Forward(lat, lon, h, p.x, p.y, p.z);
  return p;
}

/// A rigid tile transform (column-major 4x4): the ENU frame at `enu_origin` (site coordinates)
/// to ECEF, as exporters write it.
struct Rigid {
  std::array<double, 9> r{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major, local -> ECEF
  Vec3 t;
  Vec3 apply(const Vec3& p) const {
    return {r[0] * p.x + r[1] * p.y + r[2] * p.z + t.x, r[3] * p.x + r[4] * p.y + r[5] * p.z + t.y,
            r[6] * p.x + r[7] * p.y + r[8] * p.z + t.z};
  }
  Vec3 inverse(const Vec3& e) const {
    const Vec3 d = e - t;
    return {r[0] * d.x + r[3] * d.y + r[6] * d.z, r[1] * d.x + r[4] * d.y + r[7] * d.z, r[2] * d.x + r[5] * d.y + r[8] * d.z};
  }
  json column_major() const {
    return json::array({r[0], r[3], r[6], 0, r[1], r[4], r[7], 0, r[2], r[5], r[8], 0, t.x, t.y, t.z, 1});
  }
};

Rigid enu_frame_at(const Vec3& site_point) {
  static const GeographicLib::LocalCartesian lc(kLat, kLon, kH, GeographicLib::Geocentric::WGS84());
  double lat, lon, h;
  lc.Reverse(site_point.x, site_point.y, site_point.z, lat, lon, h);
  std::vector<double> m(9);
  Rigid f;
  GeographicLib::Geocentric::WGS84().Forward(lat, lon, h, f.t.x, f.t.y, f.t.z, m);
  std::copy(m.begin(), m.end(), f.r.begin());
  return f;
}

using Tri3 = std::array<Vec3, 3>;

/// Three triangles of a little "building" in site ENU coordinates around (cx, cy): a roof
/// quad at z (2 triangles, normal up) and one wall triangle facing south.
std::vector<Tri3> shape(double cx, double cy, double z) {
  Vec3 a{cx - 4, cy - 3, z}, b{cx + 4, cy - 3, z}, c{cx + 4, cy + 3, z}, d{cx - 4, cy + 3, z};
  Vec3 w0{cx - 4, cy - 3, z - 6}, w1{cx + 4, cy - 3, z - 6};
  return {{a, b, c}, {a, c, d}, {w0, w1, b}};
}

/// Little-endian bytes of a POD array.
template <typename T>
std::string bytes_of(const std::vector<T>& v) {
  return std::string(reinterpret_cast<const char*>(v.data()), v.size() * sizeof(T));
}

void pad(std::string& s, std::size_t to, char c) {
  while (s.size() % to) s.push_back(c);
}

std::string u32(uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); }

const std::string kFakePng = std::string("\x89PNG\r\n\x1a\n", 8) + std::string(24, '\0');

/// glTF Y-up coordinates of ECEF points, for a content with tile transform `tile` and centre
/// `rtc`: q = tile^-1(e) - rtc (Z up), glTF = (q.x, q.z, -q.y).
std::vector<float> gltf_positions(const std::vector<Tri3>& tris, const Rigid& tile, const Vec3& rtc, const Vec3& node_shift = {}) {
  std::vector<float> out;
  for (const Tri3& t : tris)
    for (const Vec3& p : t) {
      const Vec3 q = tile.inverse(enu_to_ecef(p)) - rtc;
      const Vec3 g{q.x, q.z, -q.y};
      out.push_back(float(g.x - node_shift.x));
      out.push_back(float(g.y - node_shift.y));
      out.push_back(float(g.z - node_shift.z));
    }
  return out;
}

/// A glTF 1.0 binary (KHR_binary_glTF) of the triangles, one textured material named by a
/// technique value "tex" (as ContextCapture writes), CESIUM_RTC centre `rtc`, and a node
/// translation `node_shift` (glTF Y-up).
std::string gltf1(const std::vector<Tri3>& tris, const Rigid& tile, const Vec3& rtc, const Vec3& node_shift = {}) {
  std::vector<float> pos = gltf_positions(tris, tile, rtc, node_shift);
  std::vector<float> uv;
  std::vector<uint16_t> idx;
  for (std::size_t i = 0; i < pos.size() / 3; ++i) {
    uv.push_back(0.25f * float(i % 4));
    uv.push_back(0.125f * float(i % 8));
    idx.push_back(uint16_t(i));
  }
  std::string body = bytes_of(pos);
  const std::size_t uv_at = body.size();
  body += bytes_of(uv);
  const std::size_t idx_at = body.size();
  body += bytes_of(idx);
  pad(body, 4, '\0');
  const std::size_t img_at = body.size();
  body += kFakePng;
  json doc = {
      {"scene", "s"},
      {"scenes", {{"s", {{"nodes", {"n"}}}}}},
      {"nodes", {{"n", {{"meshes", {"m"}}, {"translation", {node_shift.x, node_shift.y, node_shift.z}}}}}},
      {"meshes", {{"m", {{"primitives", {{{"attributes", {{"POSITION", "ap"}, {"TEXCOORD_0", "at"}}}, {"indices", "ai"}, {"material", "mat"}, {"mode", 4}}}}}}}},
      {"accessors",
       {{"ap", {{"bufferView", "bvp"}, {"byteOffset", 0}, {"componentType", 5126}, {"count", pos.size() / 3}, {"type", "VEC3"}}},
        {"at", {{"bufferView", "bvt"}, {"byteOffset", 0}, {"componentType", 5126}, {"count", uv.size() / 2}, {"type", "VEC2"}}},
        {"ai", {{"bufferView", "bvi"}, {"byteOffset", 0}, {"componentType", 5123}, {"count", idx.size()}, {"type", "SCALAR"}}}}},
      {"bufferViews",
       {{"bvp", {{"buffer", "binary_glTF"}, {"byteOffset", 0}, {"byteLength", uv_at}}},
        {"bvt", {{"buffer", "binary_glTF"}, {"byteOffset", uv_at}, {"byteLength", idx_at - uv_at}}},
        {"bvi", {{"buffer", "binary_glTF"}, {"byteOffset", idx_at}, {"byteLength", idx.size() * 2}}},
        {"bvimg", {{"buffer", "binary_glTF"}, {"byteOffset", img_at}, {"byteLength", kFakePng.size()}}}}},
      {"buffers", {{"binary_glTF", {{"byteLength", body.size()}}}}},
      {"materials", {{"mat", {{"technique", "tech"}, {"values", {{"tex", "tx"}}}}}}},
      {"textures", {{"tx", {{"source", "img"}}}}},
      {"images", {{"img", {{"extensions", {{"KHR_binary_glTF", {{"bufferView", "bvimg"}, {"mimeType", "image/png"}}}}}}}}},
      {"extensionsUsed", {"KHR_binary_glTF", "CESIUM_RTC"}},
      {"extensions", {{"CESIUM_RTC", {{"center", {rtc.x, rtc.y, rtc.z}}}}}}};
  std::string js = doc.dump();
  pad(js, 4, ' ');
  return "glTF" + u32(1) + u32(uint32_t(20 + js.size() + body.size())) + u32(uint32_t(js.size())) + u32(0) + js + body;
}

/// A GLB v2 of `doc` and its binary chunk.
std::string glb2(const json& doc, std::string bin) {
  std::string js = doc.dump();
  pad(js, 4, ' ');
  pad(bin, 4, '\0');
  std::string out = "glTF" + u32(2) + u32(uint32_t(12 + 8 + js.size() + (bin.empty() ? 0 : 8 + bin.size()))) +
                    u32(uint32_t(js.size())) + "JSON" + js;
  if (!bin.empty()) out += u32(uint32_t(bin.size())) + std::string("BIN\0", 4) + bin;
  return out;
}

/// A plain glTF 2.0 GLB of the triangles (float positions, uint16 indices, no material).
std::string gltf2(const std::vector<Tri3>& tris, const Rigid& tile, const Vec3& rtc) {
  std::vector<float> pos = gltf_positions(tris, tile, rtc);
  std::vector<uint16_t> idx;
  for (std::size_t i = 0; i < pos.size() / 3; ++i) idx.push_back(uint16_t(i));
  std::string bin = bytes_of(pos) + bytes_of(idx);
  json doc = {{"asset", {{"version", "2.0"}}},
              {"scene", 0},
              {"scenes", {{{"nodes", {0}}}}},
              {"nodes", {{{"mesh", 0}}}},
              {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}}}}}},
              {"accessors", {{{"bufferView", 0}, {"componentType", 5126}, {"count", pos.size() / 3}, {"type", "VEC3"}},
                             {{"bufferView", 1}, {"componentType", 5123}, {"count", idx.size()}, {"type", "SCALAR"}}}},
              {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", pos.size() * 4}},
                               {{"buffer", 0}, {"byteOffset", pos.size() * 4}, {"byteLength", idx.size() * 2}}}},
              {"buffers", {{{"byteLength", bin.size() + (4 - bin.size() % 4) % 4}}}}};
  return glb2(doc, bin);
}

/// b3dm v1 around a binary glTF, with an optional feature table (padded to 8 bytes).
std::string b3dm(const std::string& glb, const json& feature_table = json()) {
  std::string ft = feature_table.is_null() ? std::string() : feature_table.dump();
  if (!ft.empty()) {
    while ((28 + ft.size()) % 8) ft.push_back(' ');
  }
  return "b3dm" + u32(1) + u32(uint32_t(28 + ft.size() + glb.size())) + u32(uint32_t(ft.size())) + u32(0) + u32(0) + u32(0) +
         ft + glb;
}

json sphere_volume(const Vec3& site_centre, double r) {
  const Vec3 e = enu_to_ecef(site_centre);
  return {{"sphere", {e.x, e.y, e.z, r}}};
}

/// A tileset JSON with `root` as its root tile.
std::string tileset(const json& root) { return json{{"asset", {{"version", "1.0"}}}, {"geometricError", 100}, {"root", root}}.dump(1); }

json tile_with(const std::string& uri, json children = json::array()) {
  json t = {{"boundingVolume", sphere_volume({0, 0, 0}, 100)}, {"geometricError", 1}, {"content", {{"uri", uri}}}};
  if (!children.empty()) t["children"] = children;
  return t;
}

/// Every truth triangle has a read triangle with the same corners (within tol, any rotation
/// of the corner order) and the same orientation; and the counts agree.
void expect_triangles(const owt::TriangleSoup& soup, const std::vector<Tri3>& truth, double tol) {
  ASSERT_EQ(soup.num_faces(), truth.size());
  std::vector<char> used(soup.num_faces(), 0);
  for (const Tri3& t : truth) {
    bool found = false;
    for (std::size_t f = 0; f < soup.num_faces() && !found; ++f) {
      if (used[f]) continue;
      for (int rot = 0; rot < 3 && !found; ++rot) {
        double worst = 0;
        for (int k = 0; k < 3; ++k) worst = std::max(worst, owt::norm(soup.corner(f, (k + rot) % 3) - t[k]));
        if (worst <= tol) found = used[f] = 1;
      }
    }
    EXPECT_TRUE(found) << "no read triangle matches (" << t[0].x << "," << t[0].y << "," << t[0].z << ") ("
                       << t[1].x << "," << t[1].y << "," << t[1].z << ") (" << t[2].x << "," << t[2].y << "," << t[2].z << ")";
  }
}

std::vector<Tri3> concat(std::vector<Tri3> a, const std::vector<Tri3>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

/// The read soup with its positions mapped through the reader's georeference to ECEF and then
/// to the site frame: compares a reader frame centred elsewhere with site coordinates.
owt::TriangleSoup in_site_frame(const owt::Ingested& in) {
  owt::TriangleSoup s = in.soup;
  for (Vec3& p : s.positions) p = ecef_to_enu(owt::local_to_ecef(in.georef, p));
  return s;
}

bool has_warning(const owt::Ingested& in, const std::string& part) {
  for (const std::string& w : in.warnings)
    if (w.find(part) != std::string::npos) return true;
  return false;
}

}  // namespace

// b3dm v1 with glTF 1.0 (KHR_binary_glTF, CESIUM_RTC, a node translation), identity tile
// transform: local coordinates equal the true ENU coordinates within 1 mm, Z up, textured.
TEST(Tiles3d, B3dmGltf1WithRtcIsExactInEnu) {
  TempDir d;
  const std::vector<Tri3> truth = shape(12, -7, 30);
  const Vec3 rtc = enu_to_ecef({10, -5, 25});
  d.write("a.b3dm", b3dm(gltf1(truth, Rigid{}, rtc, {1.5, -2, 0.75})));
  d.write("tileset.json", tileset(tile_with("a.b3dm")));
  owt::Ingested in = owt::read_3dtiles(d.path.string());
  EXPECT_EQ(in.kind, "3dtiles");
  EXPECT_EQ(in.tiles, 1);
  EXPECT_EQ(in.georef.srs, "ENU:29.300000000,106.500000000");
  EXPECT_DOUBLE_EQ(in.georef.origin.z, kH);
  expect_triangles(in.soup, truth, 1e-3);
  // Z up: the roof triangles' normals point up.
  const Vec3 n = owt::triangle_area_vector(in.soup.corner(0, 0), in.soup.corner(0, 1), in.soup.corner(0, 2));
  EXPECT_GT(n.z, 0.99 * owt::norm(n));
  // Georef round trip: local -> ECEF gives the true ECEF point.
  for (const Tri3& t : truth) {
    const Vec3 e = owt::local_to_ecef(in.georef, t[0]);
    EXPECT_LT(owt::norm(e - enu_to_ecef(t[0])), 1e-3);
  }
  // The texture is the embedded image; UVs flipped to the bottom-left origin.
  ASSERT_EQ(in.soup.materials.size(), 1u);
  ASSERT_TRUE(in.soup.materials[0].texture_data);
  EXPECT_EQ(*in.soup.materials[0].texture_data, kFakePng);
  ASSERT_TRUE(in.soup.has_uvs());
  EXPECT_FLOAT_EQ(in.soup.corner_uvs[1].u, 0.25f);
  EXPECT_FLOAT_EQ(in.soup.corner_uvs[1].v, 1.0f - 0.125f);
}

// b3dm with a glTF 2.0 GLB, feature-table RTC_CENTER and a tile transform (ENU at another
// point -> ECEF, as most exporters write): exact within 1 mm.
TEST(Tiles3d, B3dmGltf2WithFeatureTableRtcAndTileTransform) {
  TempDir d;
  const std::vector<Tri3> truth = shape(-20, 15, 8);
  const Rigid tile = enu_frame_at({-30, 40, 2});
  const Vec3 rtc{3, -4, 5};  // in the tile's frame
  d.write("b.b3dm", b3dm(gltf2(truth, tile, rtc), json{{"BATCH_LENGTH", 0}, {"RTC_CENTER", {rtc.x, rtc.y, rtc.z}}}));
  json root = tile_with("b.b3dm");
  root["transform"] = tile.column_major();
  root["boundingVolume"] = {{"sphere", {0, 0, 0, 100}}};  // in the tile frame: centre is tile.t
  d.write("tileset.json", tileset(root));
  owt::Ingested in = owt::read_3dtiles(d.file("tileset.json"));
  ASSERT_EQ(in.tiles, 1);
  expect_triangles(in_site_frame(in), truth, 1e-3);
  // The frame is centred on the root volume's centre, (-30, 40, 2) in site coordinates.
  const Vec3 centre_site{-30, 40, 2};
  // Local coordinates are relative to the root centre: its site point maps to about (0, 0, 0).
  const Vec3 c = owt::geodetic_to_local(in.georef, [&] {
    owt::Geodetic g;
    const GeographicLib::LocalCartesian lc(kLat, kLon, kH, GeographicLib::Geocentric::WGS84());
    lc.Reverse(centre_site.x, centre_site.y, centre_site.z, g.lat_deg, g.lon_deg, g.height_m);
    return g;
  }());
  EXPECT_LT(owt::norm(c), 2e-3);
}

// .glb content (3D Tiles 1.1) with KHR_mesh_quantization: normalized int16 positions with the
// node's dequantizing scale and translation, normalized uint16 UVs.
TEST(Tiles3d, GlbWithMeshQuantization) {
  TempDir d;
  const std::vector<int16_t> q = {-32767, -20000, 1000, 30000, -20000, 1000, 30000, 32767, -5000, -32767, 32767, -5000};
  std::vector<int16_t> pos;  // 4 vertices, padded to 8 bytes each (byteStride 8)
  for (int v = 0; v < 4; ++v) {
    for (int c = 0; c < 3; ++c) pos.push_back(q[3 * v + c]);
    pos.push_back(0);
  }
  const std::vector<uint16_t> uv = {0, 0, 65535, 0, 65535, 65535, 0, 65535};
  const std::vector<uint16_t> idx = {0, 1, 2, 0, 2, 3};
  const std::array<double, 3> scale{8.0, 3.0, 6.0}, shift{-2.0, 10.0, 4.0};
  std::string bin = bytes_of(pos) + bytes_of(uv) + bytes_of(idx);
  json doc = {{"asset", {{"version", "2.0"}}},
              {"extensionsUsed", {"KHR_mesh_quantization"}},
              {"extensionsRequired", {"KHR_mesh_quantization"}},
              {"scene", 0},
              {"scenes", {{{"nodes", {0}}}}},
              {"nodes", {{{"mesh", 0}, {"scale", scale}, {"translation", shift}}}},
              {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}, {"TEXCOORD_0", 1}}}, {"indices", 2}}}}}}},
              {"accessors",
               {{{"bufferView", 0}, {"componentType", 5122}, {"normalized", true}, {"count", 4}, {"type", "VEC3"},
                 {"min", {-32767, -20000, -5000}}, {"max", {30000, 32767, 1000}}},
                {{"bufferView", 1}, {"componentType", 5123}, {"normalized", true}, {"count", 4}, {"type", "VEC2"}},
                {{"bufferView", 2}, {"componentType", 5123}, {"count", 6}, {"type", "SCALAR"}}}},
              {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 32}, {"byteStride", 8}},
                               {{"buffer", 0}, {"byteOffset", 32}, {"byteLength", 16}},
                               {{"buffer", 0}, {"byteOffset", 48}, {"byteLength", 12}}}},
              {"buffers", {{{"byteLength", 60}}}}};
  d.write("q.glb", glb2(doc, bin));
  const Rigid tile = enu_frame_at({5, 5, 0});
  json root = tile_with("q.glb");
  root["transform"] = tile.column_major();
  root["boundingVolume"] = {{"box", {-5, -5, 0, 100, 0, 0, 0, 100, 0, 0, 0, 100}}};  // centre = site origin
  d.write("tileset.json", tileset(root));
  // Truth from the quantized integers: glTF = shift + scale * i / 32767; Z up; tile transform.
  auto truth_vertex = [&](int v) {
    Vec3 g;
    for (int c = 0; c < 3; ++c) g[c] = shift[c] + scale[c] * std::max(q[3 * v + c] / 32767.0, -1.0);
    return ecef_to_enu(tile.apply({g.x, -g.z, g.y}));
  };
  const std::vector<Tri3> truth = {{truth_vertex(0), truth_vertex(1), truth_vertex(2)}, {truth_vertex(0), truth_vertex(2), truth_vertex(3)}};
  owt::Ingested in = owt::read_3dtiles(d.path.string());
  expect_triangles(in_site_frame(in), truth, 1e-3);
  ASSERT_TRUE(in.soup.has_uvs());
  EXPECT_FLOAT_EQ(in.soup.corner_uvs[1].u, 1.0f);  // corner 1 of face 0 is vertex 1: (1, 0) -> v flipped to 1
  EXPECT_FLOAT_EQ(in.soup.corner_uvs[1].v, 1.0f);
}

// .glb with KHR_draco_mesh_compression (encoded here with the Draco encoder, 16-bit positions).
TEST(Tiles3d, GlbWithDracoCompression) {
  TempDir d;
  const std::vector<Tri3> truth = concat(shape(0, 0, 10), shape(9, 2, 14));
  std::vector<float> pos = gltf_positions(truth, Rigid{}, enu_to_ecef({0, 0, 0}));
  draco::TriangleSoupMeshBuilder builder;
  builder.Start(int(truth.size()));
  const int att = builder.AddAttribute(draco::GeometryAttribute::POSITION, 3, draco::DT_FLOAT32);
  for (std::size_t f = 0; f < truth.size(); ++f)
    builder.SetAttributeValuesForFace(att, draco::FaceIndex(uint32_t(f)), &pos[9 * f], &pos[9 * f + 3], &pos[9 * f + 6]);
  std::unique_ptr<draco::Mesh> mesh = builder.Finalize();
  ASSERT_TRUE(mesh);
  const int uid = int(mesh->attribute(att)->unique_id());
  draco::Encoder enc;
  enc.SetAttributeQuantization(draco::GeometryAttribute::POSITION, 16);
  draco::EncoderBuffer buf;
  ASSERT_TRUE(enc.EncodeMeshToBuffer(*mesh, &buf).ok());
  std::string bin(buf.data(), buf.size());
  json doc = {{"asset", {{"version", "2.0"}}},
              {"extensionsUsed", {"KHR_draco_mesh_compression"}},
              {"extensionsRequired", {"KHR_draco_mesh_compression"}},
              {"scene", 0},
              {"scenes", {{{"nodes", {0}}}}},
              {"nodes", {{{"mesh", 0}}}},
              {"meshes", {{{"primitives", {{{"attributes", {{"POSITION", 0}}}, {"indices", 1},
                                            {"extensions", {{"KHR_draco_mesh_compression", {{"bufferView", 0}, {"attributes", {{"POSITION", uid}}}}}}}}}}}}},
              {"accessors", {{{"componentType", 5126}, {"count", mesh->num_points()}, {"type", "VEC3"}},
                             {{"componentType", 5125}, {"count", 3 * truth.size()}, {"type", "SCALAR"}}}},
              {"bufferViews", {{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", bin.size()}}}},
              {"buffers", {{{"byteLength", bin.size() + (4 - bin.size() % 4) % 4}}}}};
  d.write("dr.glb", glb2(doc, bin));
  json root = tile_with("dr.glb");
  root["transform"] = Rigid{{1, 0, 0, 0, 1, 0, 0, 0, 1}, enu_to_ecef({0, 0, 0})}.column_major();  // a translation to the site origin
  root["boundingVolume"] = {{"sphere", {0, 0, 0, 50}}};
  d.write("tileset.json", tileset(root));
  // The glb holds positions relative to the site origin's ECEF point, the transform adds it back.
  owt::Ingested in = owt::read_3dtiles(d.path.string());
  expect_triangles(in_site_frame(in), truth, 1e-3);
  expect_triangles(in.soup, truth, 1e-3);  // the root centre is the site origin: the same frame
}

// External tilesets, an absent child, REPLACE (finest level only) vs ADD (every content).
TEST(Tiles3d, RefinementExternalTilesetsAndAbsentChildren) {
  TempDir d;
  const std::vector<Tri3> coarse = shape(0, 0, 5), fine_a = shape(-10, 0, 6), fine_b = shape(10, 0, 7), lone = shape(0, 30, 8);
  const Vec3 rtc = enu_to_ecef({0, 0, 0});
  d.write("coarse.b3dm", b3dm(gltf1(coarse, Rigid{}, rtc)));
  d.write("sub/fine_a.b3dm", b3dm(gltf1(fine_a, Rigid{}, rtc)));
  d.write("sub/fine_b.b3dm", b3dm(gltf1(fine_b, Rigid{}, rtc)));
  d.write("lone_parent.b3dm", b3dm(gltf1(lone, Rigid{}, rtc)));
  // sub/ext.json: its content paths are relative to sub/.
  d.write("sub/ext.json", tileset(tile_with("fine_a.b3dm", json::array({tile_with("fine_b.b3dm")}))));
  for (const std::string refine : {"REPLACE", "ADD"}) {
    json root = tile_with("coarse.b3dm", json::array({tile_with("sub/ext.json"), tile_with("missing.b3dm")}));
    root["refine"] = refine;
    // A tile whose only child is absent is read itself (REPLACE has nothing finer).
    root["children"].push_back(tile_with("lone_parent.b3dm", json::array({tile_with("gone/child.json")})));
    d.write("tileset.json", tileset(root));
    owt::Ingested in = owt::read_3dtiles(d.file("tileset.json"));
    if (refine == "REPLACE") {
      // sub/ext.json's root fine_a is replaced by its child fine_b; coarse by its children.
      EXPECT_EQ(in.tiles, 2);
      expect_triangles(in.soup, concat(fine_b, lone), 1e-3);
    } else {
      EXPECT_EQ(in.tiles, 4);
      expect_triangles(in.soup, concat(concat(concat(coarse, fine_a), fine_b), lone), 1e-3);
    }
    int absent = 0;
    for (const std::string& w : in.warnings) absent += w.find("not found; skipped") != std::string::npos;
    EXPECT_EQ(absent, 2) << refine;  // missing.b3dm and gone/child.json, one warning each
    EXPECT_TRUE(has_warning(in, "'missing.b3dm' not found"));
  }
}

// Cycles between external tilesets are errors; a second non-cyclic reference is read once.
TEST(Tiles3d, ExternalTilesetCycleIsAnError) {
  TempDir d;
  d.write("a.b3dm", b3dm(gltf1(shape(0, 0, 0), Rigid{}, enu_to_ecef({0, 0, 0}))));
  d.write("tileset.json", tileset(tile_with("x.json")));
  d.write("x.json", tileset(tile_with("a.b3dm", json::array({tile_with("y.json")}))));
  d.write("y.json", tileset(tile_with("x.json")));
  try {
    owt::read_3dtiles(d.path.string());
    FAIL() << "cycle not detected";
  } catch (const owt::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("cycle"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("x.json"), std::string::npos) << e.what();
  }
  // ADD root naming y.json twice (no cycle): read once, a warning for the second.
  d.write("y.json", tileset(tile_with("a.b3dm")));
  json root = tile_with("y.json", json::array({tile_with("y.json")}));
  root["refine"] = "ADD";
  d.write("tileset.json", tileset(root));
  owt::Ingested in = owt::read_3dtiles(d.path.string());
  EXPECT_EQ(in.tiles, 1);
  EXPECT_TRUE(has_warning(in, "referenced a second time"));
}

// Contents outside the tileset folder (.., absolute, symlink), URLs and data: URIs are skipped
// with a warning each; nothing outside is read.
TEST(Tiles3d, EscapingPathsAreSkipped) {
  TempDir d;
  const std::string outside = d.write("outside.b3dm", b3dm(gltf1(shape(0, 0, 0), Rigid{}, enu_to_ecef({0, 0, 0}))));
  d.write("set/in.b3dm", b3dm(gltf1(shape(5, 5, 5), Rigid{}, enu_to_ecef({0, 0, 0}))));
  fs::create_symlink(outside, d.path / "set" / "link.b3dm");
  json root = tile_with("in.b3dm");
  root["refine"] = "ADD";
  for (const std::string& uri : {std::string("../outside.b3dm"), outside, std::string("link.b3dm"),
                                 std::string("http://example.com/t.b3dm"), std::string("data:application/octet-stream;base64,AAAA")})
    root["children"].push_back(tile_with(uri));
  d.write("set/tileset.json", tileset(root));
  owt::Ingested in = owt::read_3dtiles(d.file("set/tileset.json"));
  EXPECT_EQ(in.tiles, 1);
  expect_triangles(in.soup, shape(5, 5, 5), 1e-3);
  int skipped = 0;
  for (const std::string& w : in.warnings) skipped += w.find("skipped") != std::string::npos;
  EXPECT_EQ(skipped, 5);
  EXPECT_TRUE(has_warning(in, "outside the tileset folder"));
  EXPECT_TRUE(has_warning(in, "URL or data URI"));
}

// read_input routes tileset files and folders (also a folder with a root tileset of another
// name beside a metadata.xml without SRS, as ContextCapture writes), AOI and threads apply.
TEST(Tiles3d, ReadInputDispatchAoiAndThreads) {
  TempDir d;
  d.write("Scene/Data/a.b3dm", b3dm(gltf1(concat(shape(-10, 0, 0), shape(10, 0, 0)), Rigid{}, enu_to_ecef({0, 0, 0}))));
  d.write("Scene/Production_1.json", tileset(tile_with("Data/a.b3dm")));
  d.write("Scene/metadata.xml", "<?xml version=\"1.0\"?><ModelMetadata version=\"1\"></ModelMetadata>");
  EXPECT_EQ(owt::find_tileset_json(d.file("Scene")), d.file("Scene/Production_1.json"));
  owt::Ingested a = owt::read_input(d.file("Scene"));
  EXPECT_EQ(a.kind, "3dtiles");
  EXPECT_EQ(a.soup.num_faces(), 6u);
  owt::Ingested b = owt::read_input(d.file("Scene/Production_1.json"));
  EXPECT_EQ(b.soup.num_faces(), 6u);
  owt::IngestParams p;
  p.aoi = std::array<double, 4>{0, -10, 20, 10};
  p.threads = 1;
  owt::Ingested c = owt::read_input(d.file("Scene"), p);
  EXPECT_EQ(c.soup.num_faces(), 3u);
  EXPECT_EQ(c.faces_cropped, 3u);
  for (const Vec3& v : c.soup.positions) EXPECT_GT(v.x, 0);
}

namespace {
/// Expects an InputError whose message starts with `file`.
void expect_input_error(const std::string& bytes, const std::string& what) {
  try {
    std::vector<std::string> w;
    owt::parse_tile_content(bytes, "bad.b3dm", "/nonexistent", &w);
    ADD_FAILURE() << what << ": no error";
  } catch (const owt::InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("bad.b3dm: ", 0), 0u) << what << ": " << e.what();
  }
}
}  // namespace

// Malformed contents: one-line InputError naming the file, never a crash.
TEST(Tiles3d, BadContentIsAnInputError) {
  const Vec3 rtc = enu_to_ecef({0, 0, 0});
  const std::string g1 = gltf1(shape(0, 0, 0), Rigid{}, rtc);
  const std::string good = b3dm(g1);
  {
    std::vector<std::string> w;
    EXPECT_EQ(owt::parse_tile_content(good, "bad.b3dm", "/nonexistent", &w).soup.num_faces(), 3u);
  }
  for (std::size_t cut : {std::size_t(10), std::size_t(27), std::size_t(40), good.size() / 2, good.size() - 1})
    expect_input_error(good.substr(0, cut), "truncated at " + std::to_string(cut));
  std::string s = good;
  s.replace(0, 4, "b3dx");
  expect_input_error(s, "wrong magic");
  s = good;
  s.replace(4, 4, u32(2));
  expect_input_error(s, "wrong version");
  s = good;
  s.replace(8, 4, u32(uint32_t(good.size() + 100)));
  expect_input_error(s, "byteLength past the end");
  s = good;
  s.replace(12, 4, u32(1000000));  // feature table past the end
  expect_input_error(s, "tables past the end");
  s = good;
  s.replace(28 + 4, 4, u32(7));  // embedded binary glTF version 7
  expect_input_error(s, "embedded glTF version");
  // JSON errors inside the glTF 1.0 content.
  s = good;
  const std::size_t js = s.find("{\"");
  s[js + 1] = '#';
  expect_input_error(s, "JSON syntax");
  // Accessor range past the buffer, index out of range, NaN position.
  auto edit_json = [&](const std::function<void(json&)>& f) {
    const uint32_t clen = [&] { uint32_t v; std::memcpy(&v, g1.data() + 12, 4); return v; }();
    json doc = json::parse(g1.substr(20, clen));
    std::string body = g1.substr(20 + clen);
    f(doc);
    std::string j = doc.dump();
    pad(j, 4, ' ');
    return b3dm("glTF" + u32(1) + u32(uint32_t(20 + j.size() + body.size())) + u32(uint32_t(j.size())) + u32(0) + j + body);
  };
  expect_input_error(edit_json([](json& doc) { doc["accessors"]["ap"]["count"] = 1000; }), "accessor past its bufferView");
  expect_input_error(edit_json([](json& doc) { doc["bufferViews"]["bvp"]["byteLength"] = 100000; }), "bufferView past the body");
  expect_input_error(edit_json([](json& doc) { doc["meshes"]["m"]["primitives"][0]["attributes"]["POSITION"] = "nope"; }), "dangling id");
  expect_input_error(edit_json([](json& doc) { doc["accessors"]["ai"]["byteOffset"] = 2; doc["accessors"]["ai"]["count"] = 9; }),
                     "indices past the view");
  {
    // Index 9 (of 9 vertices) in the last slot.
    const uint32_t clen = [&] { uint32_t v; std::memcpy(&v, g1.data() + 12, 4); return v; }();
    std::string g = g1;
    const std::size_t idx_at = 20 + clen + 9 * 3 * 4 + 9 * 2 * 4;
    const uint16_t bad = 9;
    std::memcpy(&g[idx_at + 8 * 2], &bad, 2);
    expect_input_error(b3dm(g), "index out of range");
    std::string h = g1;
    const float nan = std::nanf("");
    std::memcpy(&h[20 + clen + 4], &nan, 4);
    expect_input_error(b3dm(h), "NaN position");
  }
  expect_input_error(std::string("junk that is no tile"), "unknown content");
  expect_input_error(b3dm(g1, json{{"RTC_CENTER", {1, 2}}}), "short RTC_CENTER");
  expect_input_error("cmpt" + u32(1) + u32(16 + 12) + u32(1) + "b3dm" + u32(1) + u32(500), "cmpt inner past the end");
}

// Bad tilesets: errors name the tileset file.
TEST(Tiles3d, BadTilesetIsAnInputError) {
  TempDir d;
  d.write("tileset.json", "{\"asset\": {\"version\": \"1.0\"}, \"root\": {\"content\": {\"uri\": 5}}}");
  EXPECT_THROW(owt::read_3dtiles(d.path.string()), owt::InputError);
  d.write("tileset.json", "{\"asset\": {\"version\": \"1.0\"}, \"root\": {\"transform\": [1, 2, 3]}}");
  EXPECT_THROW(owt::read_3dtiles(d.path.string()), owt::InputError);
  d.write("tileset.json", "{\"asset\": {\"version\": \"1.0\"}, \"root\": {\"refine\": \"SOMETIMES\"}}");
  EXPECT_THROW(owt::read_3dtiles(d.path.string()), owt::InputError);
  d.write("tileset.json", "{\"asset\": {\"version\": \"1.0\"}, \"root\": ");
  try {
    owt::read_3dtiles(d.path.string());
    FAIL();
  } catch (const owt::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("tileset.json: "), std::string::npos) << e.what();
  }
  // A truncated content is reported with its own file name.
  const std::string good = b3dm(gltf1(shape(0, 0, 0), Rigid{}, enu_to_ecef({0, 0, 0})));
  d.write("t.b3dm", good.substr(0, good.size() - 7));
  d.write("tileset.json", tileset(tile_with("t.b3dm")));
  try {
    owt::read_3dtiles(d.path.string());
    FAIL();
  } catch (const owt::InputError& e) {
    EXPECT_NE(std::string(e.what()).find("t.b3dm: "), std::string::npos) << e.what();
  }
}

namespace {
const std::string kChongqing = std::string(OWT_SHARED_DATA_DIR) + "/real-chongqing-3dtiles/Scene";

/// The Chongqing faces of each of the two tile folders (the slabs), by texture path.
std::array<std::vector<std::size_t>, 2> slab_faces(const owt::TriangleSoup& s) {
  std::array<std::vector<std::size_t>, 2> out;
  for (std::size_t f = 0; f < s.num_faces(); ++f) {
    const std::string& t = s.materials.at(std::size_t(s.face_material.at(f))).texture_path;
    if (t.find("Tile_p002_p002_p000") != std::string::npos) out[0].push_back(f);
    else if (t.find("Tile_p002_p002_p001") != std::string::npos) out[1].push_back(f);
  }
  return out;
}

double point_triangle_distance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  // Closest point by region tests (Ericson, Real-Time Collision Detection 5.1.5).
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = owt::dot(ab, ap), d2 = owt::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return owt::norm(p - a);
  const Vec3 bp = p - b;
  const double d3 = owt::dot(ab, bp), d4 = owt::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return owt::norm(p - b);
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return owt::norm(p - (a + ab * (d1 / (d1 - d3))));
  const Vec3 cp = p - c;
  const double d5 = owt::dot(ab, cp), d6 = owt::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return owt::norm(p - c);
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return owt::norm(p - (a + ac * (d2 / (d2 - d6))));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return owt::norm(p - (b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))));
  const double den = 1 / (va + vb + vc);
  return owt::norm(p - (a + ab * (vb * den) + ac * (vc * den)));
}
}  // namespace

// The real ContextCapture export: 37 leaves, 248,879 triangles, the frame at the root volume's
// centre (about 29.29376 N, 106.53068 E), about 100 x 100 m with about 45 m of relief, one
// warning per absent tileset.
TEST(Tiles3d, RealChongqingSample) {
  if (!fs::exists(kChongqing)) GTEST_SKIP() << kChongqing << " not present";
  owt::Ingested in = owt::read_input(kChongqing);
  EXPECT_EQ(in.kind, "3dtiles");
  EXPECT_EQ(in.tiles, 37);
  EXPECT_EQ(in.soup.num_faces(), 248879u);
  int absent = 0;
  for (const std::string& w : in.warnings) absent += w.find("not found; skipped") != std::string::npos;
  EXPECT_EQ(absent, 29);  // the root names 31 tile tilesets, 2 are present
  const owt::Geodetic c = owt::local_to_geodetic(in.georef, {0, 0, 0});
  EXPECT_NEAR(c.lat_deg, 29.29376, 2e-4);
  EXPECT_NEAR(c.lon_deg, 106.53068, 2e-4);
  const owt::Box3 box = in.soup.bbox();
  EXPECT_NEAR(box.extent().x, 102, 5);
  EXPECT_NEAR(box.extent().y, 102, 5);
  std::vector<double> z;
  for (const Vec3& p : in.soup.positions) z.push_back(p.z);
  std::sort(z.begin(), z.end());
  const double relief = z[z.size() * 99 / 100] - z[z.size() / 100];
  EXPECT_NEAR(relief, 45, 5);
  // Z up: the area-weighted mean normal of the whole capture points up.
  Vec3 n;
  for (std::size_t f = 0; f < in.soup.num_faces(); ++f)
    n += owt::triangle_area_vector(in.soup.corner(f, 0), in.soup.corner(f, 1), in.soup.corner(f, 2));
  EXPECT_GT(n.z, 0.8 * owt::norm(n));
}

// The footprint is split in height across two tile folders; both land in one frame and meet.
// The lower slab's top rim (its boundary vertices near its highest level) lies on the upper
// slab's surface within photogrammetric noise (the slabs overlap by about a metre: ContextCapture
// meshes each with its own vertices). And a coarse remesh of a crop across the seam is one
// connected surface spanning heights only the lower and only the upper slab reach.
TEST(Tiles3d, RealChongqingSlabsMergeWithoutSeam) {
  if (!fs::exists(kChongqing)) GTEST_SKIP() << kChongqing << " not present";
  owt::Ingested in = owt::read_input(kChongqing);
  const owt::TriangleSoup& s = in.soup;
  const auto slabs = slab_faces(s);
  ASSERT_GT(slabs[0].size(), 100000u);
  ASSERT_GT(slabs[1].size(), 100000u);
  double lower_top = -1e9, upper_bottom = 1e9;
  for (std::size_t f : slabs[0])
    for (int k = 0; k < 3; ++k) lower_top = std::max(lower_top, s.corner(f, k).z);
  for (std::size_t f : slabs[1])
    for (int k = 0; k < 3; ++k) upper_bottom = std::min(upper_bottom, s.corner(f, k).z);
  EXPECT_LT(upper_bottom, lower_top);  // they overlap in height
  EXPECT_GT(upper_bottom, lower_top - 3);

  // Boundary vertices of the lower slab (edges used once, each content is its own mesh) on its rim.
  std::map<std::pair<uint32_t, uint32_t>, int> edges;
  for (std::size_t f : slabs[0])
    for (int k = 0; k < 3; ++k) {
      uint32_t a = s.triangles[f][k], b = s.triangles[f][(k + 1) % 3];
      ++edges[{std::min(a, b), std::max(a, b)}];
    }
  std::vector<Vec3> rim;
  std::vector<char> taken(s.num_vertices(), 0);
  for (const auto& [e, n] : edges)
    if (n == 1)
      for (uint32_t v : {e.first, e.second})
        if (!taken[v] && s.positions[v].z > lower_top - 0.3) {
          taken[v] = 1;
          rim.push_back(s.positions[v]);
        }
  ASSERT_GT(rim.size(), 1000u);
  // Distance of each rim vertex to the upper slab's surface (triangles binned by XY).
  const double cell = 1.0;
  std::unordered_map<int64_t, std::vector<std::size_t>> grid;
  auto key = [&](double x, double y) { return int64_t(std::floor(x / cell)) * 1000003 + int64_t(std::floor(y / cell)); };
  for (std::size_t f : slabs[1]) {
    const Vec3 c = (s.corner(f, 0) + s.corner(f, 1) + s.corner(f, 2)) / 3;
    grid[key(c.x, c.y)].push_back(f);
  }
  std::vector<double> gap;
  for (const Vec3& p : rim) {
    double best = 1e9;
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy) {
        auto it = grid.find(key(p.x + dx * cell, p.y + dy * cell));
        if (it == grid.end()) continue;
        for (std::size_t f : it->second) best = std::min(best, point_triangle_distance(p, s.corner(f, 0), s.corner(f, 1), s.corner(f, 2)));
      }
    gap.push_back(best);
  }
  std::sort(gap.begin(), gap.end());
  const double median = gap[gap.size() / 2], p90 = gap[gap.size() * 9 / 10];
  RecordProperty("rim_vertices", int(gap.size()));
  std::printf("lower slab rim: %zu vertices, gap to the upper slab median %.3f m, 90th percentile %.3f m\n", gap.size(), median, p90);
  EXPECT_LT(median, 0.08);
  EXPECT_LT(p90, 0.25);

  // A 12 x 12 m crop across the seam, remeshed at 0.2 m: the largest component reaches below
  // the upper slab and above the lower slab, so the two slabs form one connected surface.
  owt::IngestParams ip;
  ip.aoi = std::array<double, 4>{24, 72, 36, 84};
  owt::Ingested crop = owt::read_input(kChongqing, ip);
  const auto cs = slab_faces(crop.soup);
  ASSERT_GT(cs[0].size(), 1000u);
  ASSERT_GT(cs[1].size(), 1000u);
  owt::RemeshParams rp;
  rp.voxel_size = 0.2;
  owt::RemeshResult r = owt::remesh(crop.soup, rp);
  double zmin = 1e9, zmax = -1e9, area = 0;
  for (auto v : r.mesh.vertices()) {
    zmin = std::min(zmin, r.mesh.point(v)[2]);
    zmax = std::max(zmax, r.mesh.point(v)[2]);
  }
  for (auto f : r.mesh.faces()) {
    auto h = r.mesh.halfedge_handle(f);
    const auto a = r.mesh.point(r.mesh.from_vertex_handle(h)), b = r.mesh.point(r.mesh.to_vertex_handle(h)),
               c = r.mesh.point(r.mesh.to_vertex_handle(r.mesh.next_halfedge_handle(h)));
    area += 0.5 * ((b - a) % (c - a)).norm();
  }
  std::printf("seam crop: %zu input faces, remeshed %zu faces in the largest of %zu components, z %.2f..%.2f, area %.1f of %.1f m2\n",
              crop.soup.num_faces(), r.faces, r.components_before, zmin, zmax, area, crop.soup.area());
  EXPECT_LT(zmin, upper_bottom - 0.5);
  EXPECT_GT(zmax, lower_top + 0.5);
  // And it holds most of the crop's surface (the input counts the overlap band twice).
  EXPECT_GT(area, 0.8 * crop.soup.area());
}

// `owtbuild info --json` on the real sample against scripts/independent_info.py's 3dtiles mode
// (its own tileset / b3dm / glTF 1.0 parsing in Python + numpy).
TEST(Tiles3d, InfoAgreesWithIndependentCounterOnRealSample) {
  if (!fs::exists(kChongqing)) GTEST_SKIP() << kChongqing << " not present";
  const std::string python = "/usr/bin/python3";
  if (std::system((python + " -c 'import numpy' 2>/dev/null").c_str()) != 0) GTEST_SKIP() << "python3-numpy is missing";
  const std::string script = std::string(OWT_DATA_DIR) + "/../scripts/independent_info.py";
  auto run = [](const std::string& cmd) {
    std::string text;
    FILE* p = popen(cmd.c_str(), "r");
    if (!p) return text;
    char buf[4096];
    std::size_t k;
    while ((k = fread(buf, 1, sizeof buf, p)) > 0) text.append(buf, k);
    if (pclose(p) != 0) text.clear();
    return text;
  };
  const std::string ours = run(std::string(OWT_BINARY) + " info --json --no-self-intersections --quiet " + kChongqing + " 2>/dev/null");
  const std::string theirs = run(python + " " + script + " 3dtiles " + kChongqing);
  ASSERT_FALSE(ours.empty());
  ASSERT_FALSE(theirs.empty());
  const json a = json::parse(ours), b = json::parse(theirs);
  for (const char* key : {"vertices", "faces", "boundary_edges", "nonmanifold_edges", "inconsistent_edges", "degenerate_faces",
                          "duplicate_faces", "components", "largest_component_faces", "unreferenced_vertices"})
    EXPECT_EQ(a[key], b[key]) << key;
  EXPECT_NEAR(a["area_m2"].get<double>(), b["area_m2"].get<double>(), 1e-6 * b["area_m2"].get<double>());
  EXPECT_EQ(b["leaves"], 37);
  EXPECT_EQ(b["faces"], 248879);
  // The same frame: the SRS names the root volume centre the script computes on its own.
  const std::string srs = a["srs"];
  EXPECT_NEAR(std::stod(srs.substr(4)), b["lat"].get<double>(), 1e-8);
  EXPECT_NEAR(std::stod(srs.substr(srs.find(',') + 1)), b["lon"].get<double>(), 1e-8);
  EXPECT_NEAR(a["srs_origin"][2].get<double>(), b["height"].get<double>(), 1e-3);
}
