// Tests of the glTF reader / GLB writer (src/io/gltf.cpp): round trips through write_glb and
// read_gltf (real Helsinki crop and generated meshes), the GLB container layout, a multi-node
// glTF with transforms built here, and bad inputs.
#include <owt/error.hpp>
#include <owt/io.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#if defined(__GNUC__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wunused-function"
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#endif
#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#include <stb/stb_image_write.h>
#if defined(__GNUC__)
#pragma GCC diagnostic pop
#endif

#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace owt;
using nlohmann::json;

namespace {

using owt_test::TempDir;
using owt_test::write_bytes;
using owt_test::slurp;

void png_sink(void* ctx, void* data, int size) { static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), size); }

/// A real 8x4 RGB PNG with a gradient.
std::string tiny_png() {
  std::vector<unsigned char> px;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 8; ++x) {
      px.push_back(static_cast<unsigned char>(x * 30));
      px.push_back(static_cast<unsigned char>(y * 60));
      px.push_back(128);
    }
  std::string out;
  stbi_write_png_to_func(&png_sink, &out, 8, 4, 3, px.data(), 8 * 3);
  return out;
}

uint32_t rd32(const std::string& b, std::size_t at) {
  uint32_t v;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

/// Splits a GLB into its JSON and BIN chunks, checking the container.
std::pair<json, std::string> split_glb(const std::string& b) {
  EXPECT_GE(b.size(), 20u);
  EXPECT_EQ(b.compare(0, 4, "glTF"), 0);
  EXPECT_EQ(rd32(b, 4), 2u);
  EXPECT_EQ(rd32(b, 8), b.size());
  uint32_t jl = rd32(b, 12);
  EXPECT_EQ(jl % 4, 0u);
  EXPECT_EQ(rd32(b, 16), 0x4E4F534Au);
  json doc = json::parse(b.substr(20, jl));
  std::string bin;
  if (20 + jl < b.size()) {
    uint32_t bl = rd32(b, 20 + jl);
    EXPECT_EQ(bl % 4, 0u);
    EXPECT_EQ(rd32(b, 24 + jl), 0x004E4942u);
    EXPECT_EQ(28 + jl + bl, b.size());
    bin = b.substr(28 + jl, bl);
  }
  return {doc, bin};
}

/// Generated soup: a box-like strip of quads far from the origin, two materials + untextured faces.
TriangleSoup generated_soup(const std::string& png) {
  TriangleSoup s;
  for (int i = 0; i <= 10; ++i)
    for (int j = 0; j <= 1; ++j) s.positions.push_back({385000.25 + 1.5 * i, 6672000.75 + 2.0 * j, 20.0 + 0.3 * i});
  for (uint32_t i = 0; i < 10; ++i) {
    uint32_t a = 2 * i, b = 2 * i + 1, c = 2 * i + 2, d = 2 * i + 3;
    s.triangles.push_back({a, c, d});
    s.triangles.push_back({a, d, b});
  }
  for (std::size_t f = 0; f < s.triangles.size(); ++f) {
    s.face_material.push_back(f < 8 ? 0 : f < 16 ? 1 : -1);
    for (int k = 0; k < 3; ++k) {
      const Vec3& p = s.positions[s.triangles[f][k]];
      s.corner_uvs.push_back({static_cast<float>((p.x - 385000.0) / 16.0), static_cast<float>((p.y - 6672000.0) / 3.0)});
    }
  }
  Material m0;
  m0.name = "atlas";
  m0.texture_path = "memory#0";
  m0.texture_data = std::make_shared<const std::string>(png);
  Material m1;
  m1.name = "plain";
  m1.diffuse = {0.5f, 0.25f, 0.125f};
  s.materials = {m0, m1};
  return s;
}

/// Writes `doc` as <dir>/<name>.gltf with its buffer `bin` as <name>.bin.
std::string write_gltf(const TempDir& dir, const std::string& name, json doc, const std::string& bin,
                       const std::string& bin_uri = "") {
  std::string uri = bin_uri.empty() ? name + ".bin" : bin_uri;
  doc["buffers"] = json::array({json{{"uri", uri}, {"byteLength", bin.size()}}});
  if (bin_uri.empty()) write_bytes(dir.file(name + ".bin"), bin);
  std::string path = dir.file(name + ".gltf");
  write_bytes(path, doc.dump(1));
  return path;
}

template <typename T>
void append(std::string& bin, std::initializer_list<T> values) {
  for (T v : values) bin.append(reinterpret_cast<const char*>(&v), sizeof(T));
  while (bin.size() % 4) bin.push_back('\0');
}

/// One triangle (0,0,0),(1,0,0),(0,1,0) with ubyte indices, as a glTF without nodes/scenes.
std::pair<json, std::string> triangle_gltf(int index_ctype = 5121, std::initializer_list<uint32_t> indices = {0, 1, 2}) {
  std::string bin;
  append<float>(bin, {0, 0, 0, 1, 0, 0, 0, 1, 0});
  std::size_t ioff = bin.size();
  for (uint32_t i : indices) {
    if (index_ctype == 5121) bin.push_back(static_cast<char>(i));
    else if (index_ctype == 5123) { uint16_t v = static_cast<uint16_t>(i); bin.append(reinterpret_cast<const char*>(&v), 2); }
    else bin.append(reinterpret_cast<const char*>(&i), 4);
  }
  std::size_t ilen = bin.size() - ioff;
  while (bin.size() % 4) bin.push_back('\0');
  json doc;
  doc["asset"] = {{"version", "2.0"}};
  doc["bufferViews"] = json::array({json{{"buffer", 0}, {"byteOffset", 0}, {"byteLength", 36}},
                                    json{{"buffer", 0}, {"byteOffset", ioff}, {"byteLength", ilen}}});
  doc["accessors"] = json::array(
      {json{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}, {"min", {0, 0, 0}}, {"max", {1, 1, 0}}},
       json{{"bufferView", 1}, {"componentType", index_ctype}, {"count", indices.size()}, {"type", "SCALAR"}}});
  doc["meshes"] = json::array({json{{"primitives", json::array({json{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}})}}});
  return {doc, bin};
}

std::string expect_input_error(const std::string& path) {
  try {
    std::vector<std::string> w;
    read_gltf(path, &w);
  } catch (const InputError& e) {
    return e.problem();
  }
  ADD_FAILURE() << "no InputError for " << path;
  return {};
}

}  // namespace

TEST(GltfWriter, HelsinkiRoundTripKeepsPositionsUvsAndTextureBytes) {
  TempDir dir;
  const std::string data = std::string(OWT_SHARED_DATA_DIR) + "/helsinki-sum-cc/";
  if (!std::filesystem::exists(data + "tiny_test_c.ply")) GTEST_SKIP() << "no Helsinki crop in " << data;
  PlyMesh ply = read_ply(data + "tiny_test_c.ply", nullptr);
  const TriangleSoup& s = ply.soup;
  const Vec3 offset{7700.0, 4700.0, 0.0};
  write_glb(dir.file("h.glb"), s, R"({"srs":"EPSG:3879","origin":[25496000.5,6672000.25,0]})", offset);

  std::vector<std::string> w;
  TriangleSoup g = read_gltf(dir.file("h.glb"), &w);
  EXPECT_TRUE(w.empty()) << w.front();
  ASSERT_EQ(g.num_faces(), s.num_faces());
  EXPECT_LT(g.num_vertices(), 3 * s.num_faces());  // corners sharing position and UV are merged
  ASSERT_EQ(g.corner_uvs.size(), s.corner_uvs.size());
  double max_err = 0, max_uv_err = 0;
  for (std::size_t f = 0; f < s.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      max_err = std::max(max_err, norm(g.corner(f, k) - s.corner(f, k)));
      max_uv_err = std::max(max_uv_err, double(std::fabs(g.corner_uvs[3 * f + k].u - s.corner_uvs[3 * f + k].u)));
      max_uv_err = std::max(max_uv_err, double(std::fabs(g.corner_uvs[3 * f + k].v - s.corner_uvs[3 * f + k].v)));
    }
  // Coordinates relative to the offset are < 60 m: float spacing there is < 4e-6 m.
  EXPECT_LT(max_err, 1e-5);
  EXPECT_LT(max_uv_err, 1e-6);
  // Winding is kept: same area vectors.
  for (std::size_t f = 0; f < s.num_faces(); f += 97) {
    Vec3 a = triangle_area_vector(s.corner(f, 0), s.corner(f, 1), s.corner(f, 2));
    Vec3 b = triangle_area_vector(g.corner(f, 0), g.corner(f, 1), g.corner(f, 2));
    EXPECT_LT(norm(a - b), 1e-3 * (norm(a) + 1e-3));
  }
  ASSERT_EQ(g.materials.size(), 1u);
  ASSERT_TRUE(g.materials[0].texture_data);
  EXPECT_EQ(*g.materials[0].texture_data, slurp(data + "Tile_+1990_+2690_0.jpg"));
  EXPECT_EQ(g.face_material, std::vector<int32_t>(s.num_faces(), 0));

  auto [doc, bin] = split_glb(slurp(dir.file("h.glb")));
  EXPECT_EQ(doc["asset"]["version"], "2.0");
  EXPECT_EQ(doc["asset"]["extras"]["srs"], "EPSG:3879");
  EXPECT_EQ(doc["scenes"][0]["extras"]["origin"][0].get<double>(), 25496000.5);
  EXPECT_EQ(doc["buffers"][0]["byteLength"].get<std::size_t>(), bin.size());
  // Node translation carries the offset (glTF Y up: local (x, y, z) -> (x, z, -y)).
  EXPECT_EQ(doc["nodes"][0]["translation"], json::array({7700.0, 0.0, -4700.0}));
  EXPECT_EQ(doc["images"][0]["mimeType"], "image/jpeg");
  for (const auto& v : doc["bufferViews"]) {
    EXPECT_EQ(v["byteOffset"].get<std::size_t>() % 4, 0u);
    EXPECT_LE(v["byteOffset"].get<std::size_t>() + v["byteLength"].get<std::size_t>(), bin.size());
  }
  EXPECT_EQ(doc["materials"][0]["pbrMetallicRoughness"]["metallicFactor"], 0.0);
  EXPECT_EQ(doc["materials"][0]["pbrMetallicRoughness"]["roughnessFactor"], 1.0);
  // POSITION min/max equal the stored floats' extremes.
  const auto& prim = doc["meshes"][0]["primitives"][0];
  const auto& acc = doc["accessors"][prim["attributes"]["POSITION"].get<int>()];
  const auto& view = doc["bufferViews"][acc["bufferView"].get<int>()];
  EXPECT_EQ(view["target"], 34962);
  std::size_t n = acc["count"], off = view["byteOffset"];
  for (int c = 0; c < 3; ++c) {
    float mn = INFINITY, mx = -INFINITY;
    for (std::size_t i = 0; i < n; ++i) {
      float v;
      std::memcpy(&v, bin.data() + off + 12 * i + 4 * c, 4);
      mn = std::min(mn, v);
      mx = std::max(mx, v);
    }
    EXPECT_EQ(acc["min"][c].get<float>(), mn);
    EXPECT_EQ(acc["max"][c].get<float>(), mx);
  }
  EXPECT_EQ(doc["bufferViews"][doc["accessors"][prim["indices"].get<int>()]["bufferView"].get<int>()]["target"], 34963);
}

TEST(GltfWriter, MaterialsBecomePrimitivesAndUvsAreFlipped) {
  TempDir dir;
  const std::string png = tiny_png();
  TriangleSoup s = generated_soup(png);
  write_glb(dir.file("m.glb"), s, "", {385000.0, 6672000.0, 20.0});
  auto [doc, bin] = split_glb(slurp(dir.file("m.glb")));
  ASSERT_EQ(doc["meshes"][0]["primitives"].size(), 3u);
  EXPECT_EQ(doc["images"].size(), 1u);
  EXPECT_EQ(doc["images"][0]["mimeType"], "image/png");
  EXPECT_EQ(doc["materials"][1]["pbrMetallicRoughness"]["baseColorFactor"][0].get<float>(), 0.5f);
  EXPECT_FALSE(doc["asset"].contains("extras"));
  // The stored V of the first corner is 1 - v.
  const auto& prim0 = doc["meshes"][0]["primitives"][0];
  const auto& tacc = doc["accessors"][prim0["attributes"]["TEXCOORD_0"].get<int>()];
  std::size_t toff = doc["bufferViews"][tacc["bufferView"].get<int>()]["byteOffset"];
  float v0;
  std::memcpy(&v0, bin.data() + toff + 4, 4);
  EXPECT_FLOAT_EQ(v0, 1.0f - s.corner_uvs[0].v);

  std::vector<std::string> w;
  TriangleSoup g = read_gltf(dir.file("m.glb"), &w);
  EXPECT_TRUE(w.empty());
  ASSERT_EQ(g.num_faces(), s.num_faces());
  ASSERT_EQ(g.materials.size(), 2u);
  EXPECT_EQ(g.materials[0].name, "atlas");
  ASSERT_TRUE(g.materials[0].texture_data);
  EXPECT_EQ(*g.materials[0].texture_data, png);
  EXPECT_FALSE(g.materials[1].textured());
  EXPECT_FLOAT_EQ(g.materials[1].diffuse[1], 0.25f);
  // Faces were already grouped by material (0, 1, then -1), so the order is kept.
  EXPECT_EQ(g.face_material, s.face_material);
  for (std::size_t f = 0; f < s.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT(norm(g.corner(f, k) - s.corner(f, k)), 1e-5);
      EXPECT_NEAR(g.corner_uvs[3 * f + k].u, s.corner_uvs[3 * f + k].u, 1e-6);
      EXPECT_NEAR(g.corner_uvs[3 * f + k].v, s.corner_uvs[3 * f + k].v, 1e-6);
    }
}

TEST(GltfWriter, EmptySoupAndBadExtras) {
  TempDir dir;
  TriangleSoup empty;
  write_glb(dir.file("e.glb"), empty, R"({"a":1})");
  auto [doc, bin] = split_glb(slurp(dir.file("e.glb")));
  EXPECT_TRUE(bin.empty());
  EXPECT_FALSE(doc.contains("buffers"));
  EXPECT_EQ(read_gltf(dir.file("e.glb"), nullptr).num_faces(), 0u);
  EXPECT_THROW(write_glb(dir.file("x.glb"), empty, "[1,2]"), std::invalid_argument);
  EXPECT_THROW(write_glb(dir.file("x.glb"), empty, "{not json"), std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir.file("x.glb")));
}

TEST(GltfReader, MultiNodeTransformsAreApplied) {
  TempDir dir;
  auto [doc, bin] = triangle_gltf();
  const double s45 = std::sqrt(0.5);
  doc["nodes"] = json::array({
      json{{"name", "root"}, {"mesh", 0}, {"children", json::array({1})}, {"matrix", {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 10, 0, 0, 1}}},
      json{{"name", "child"}, {"mesh", 0}, {"translation", {0, 5, 0}}, {"rotation", {0, 0, s45, s45}}},
      json{{"name", "mirror"}, {"mesh", 0}, {"scale", {-1, 1, 1}}},
      json{{"name", "unused"}, {"mesh", 0}, {"translation", {100, 100, 100}}},
  });
  doc["scenes"] = json::array({json{{"nodes", {0, 2}}}, json{{"nodes", json::array({3})}}});
  doc["scene"] = 0;
  std::string path = write_gltf(dir, "multi", doc, bin);
  std::vector<std::string> w;
  TriangleSoup g = read_gltf(path, &w);
  ASSERT_EQ(g.num_faces(), 3u);  // node 3 is not in the default scene
  EXPECT_FALSE(g.has_uvs());
  EXPECT_FALSE(g.has_materials());
  // Expected glTF world corners, converted to the local frame (X, -Z, Y).
  auto local = [](double x, double y, double z) { return Vec3{x, -z, y}; };
  const Vec3 expect[3][3] = {
      {local(10, 0, 0), local(12, 0, 0), local(10, 2, 0)},   // scale 2, translate x 10
      {local(10, 10, 0), local(10, 12, 0), local(8, 10, 0)},  // parent * T(0,5,0) * Rz(90)
      {local(0, 0, 0), local(0, 1, 0), local(-1, 0, 0)},      // mirrored: winding flipped
  };
  for (int f = 0; f < 3; ++f)
    for (int k = 0; k < 3; ++k) EXPECT_LT(norm(g.corner(f, k) - expect[f][k]), 1e-12) << f << " " << k;
  // Every instance keeps the outward normal: glTF +Z is local -Y.
  for (int f = 0; f < 3; ++f) {
    Vec3 n = normalized(triangle_area_vector(g.corner(f, 0), g.corner(f, 1), g.corner(f, 2)));
    EXPECT_LT(norm(n - Vec3{0, -1, 0}), 1e-12) << f;
  }
}

TEST(GltfReader, IndexComponentTypesAndNonIndexedPrimitives) {
  TempDir dir;
  for (int ct : {5121, 5123, 5125}) {
    auto [doc, bin] = triangle_gltf(ct, {2, 1, 0});
    std::string path = write_gltf(dir, "t" + std::to_string(ct), doc, bin);
    TriangleSoup g = read_gltf(path, nullptr);
    ASSERT_EQ(g.num_faces(), 1u);
    EXPECT_EQ(g.corner(0, 0), (Vec3{0, 0, 1}));  // glTF (0,1,0) -> local (0,0,1)
    EXPECT_EQ(g.corner(0, 2), (Vec3{0, 0, 0}));
  }
  auto [doc, bin] = triangle_gltf();
  doc["meshes"][0]["primitives"][0].erase("indices");
  TriangleSoup g = read_gltf(write_gltf(dir, "noidx", doc, bin), nullptr);
  ASSERT_EQ(g.num_faces(), 1u);
  EXPECT_EQ(g.corner(0, 1), (Vec3{1, 0, 0}));
}

TEST(GltfReader, ExternalImageBesideTheFileIsUsed) {
  TempDir dir;
  write_bytes(dir.file("tex.png"), tiny_png());
  auto [doc, bin] = triangle_gltf();
  std::size_t uoff = bin.size();
  append<float>(bin, {0, 0, 1, 0, 0, 1});
  doc["bufferViews"].push_back(json{{"buffer", 0}, {"byteOffset", uoff}, {"byteLength", 24}});
  doc["accessors"].push_back(json{{"bufferView", 2}, {"componentType", 5126}, {"count", 3}, {"type", "VEC2"}});
  doc["meshes"][0]["primitives"][0]["attributes"]["TEXCOORD_0"] = 2;
  doc["meshes"][0]["primitives"][0]["material"] = 0;
  doc["materials"] = json::array({json{{"name", "m"}, {"pbrMetallicRoughness", {{"baseColorTexture", {{"index", 0}}}}}}});
  doc["textures"] = json::array({json{{"source", 0}}});
  doc["images"] = json::array({json{{"uri", "tex.png"}}});
  std::vector<std::string> w;
  TriangleSoup g = read_gltf(write_gltf(dir, "img", doc, bin), &w);
  EXPECT_TRUE(w.empty()) << w.front();
  ASSERT_EQ(g.materials.size(), 1u);
  EXPECT_TRUE(fs::equivalent(g.materials[0].texture_path, dir.file("tex.png")));
  ASSERT_EQ(g.corner_uvs.size(), 3u);
  EXPECT_FLOAT_EQ(g.corner_uvs[1].u, 1.0f);
  EXPECT_FLOAT_EQ(g.corner_uvs[1].v, 1.0f);  // glTF v 0 -> 1
  EXPECT_FLOAT_EQ(g.corner_uvs[2].v, 0.0f);

  // A missing image is a warning naming it; the material stays, untextured.
  doc["images"][0]["uri"] = "missing.png";
  w.clear();
  g = read_gltf(write_gltf(dir, "img2", doc, bin), &w);
  ASSERT_EQ(g.materials.size(), 1u);
  EXPECT_FALSE(g.materials[0].textured());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("missing.png"), std::string::npos);

  // An image outside the folder is refused.
  fs::create_directories(dir.path / "sub");
  doc["images"][0]["uri"] = "../tex.png";
  write_bytes(dir.file("sub/img3.bin"), bin);
  json d3 = doc;
  d3["buffers"] = json::array({json{{"uri", "img3.bin"}, {"byteLength", bin.size()}}});
  write_bytes(dir.file("sub/img3.gltf"), d3.dump());
  EXPECT_NE(expect_input_error(dir.file("sub/img3.gltf")).find("outside"), std::string::npos);
}

TEST(GltfReader, BufferOutsideTheFolderIsRefused) {
  TempDir dir;
  auto [doc, bin] = triangle_gltf();
  fs::create_directories(dir.path / "sub");
  write_bytes(dir.file("secret.bin"), bin);
  doc["buffers"] = json::array({json{{"uri", "../secret.bin"}, {"byteLength", bin.size()}}});
  write_bytes(dir.file("sub/x.gltf"), doc.dump());
  EXPECT_NE(expect_input_error(dir.file("sub/x.gltf")).find("outside"), std::string::npos);
}

TEST(GltfReader, TruncatedGlbIsAnError) {
  TempDir dir;
  write_glb(dir.file("m.glb"), generated_soup(tiny_png()));
  std::string b = slurp(dir.file("m.glb"));
  for (std::size_t cut : {b.size() - 1, b.size() - 100, std::size_t(30), std::size_t(10)}) {
    write_bytes(dir.file("cut.glb"), b.substr(0, cut));
    std::string problem = expect_input_error(dir.file("cut.glb"));
    EXPECT_NE(problem.find("truncated"), std::string::npos) << cut << ": " << problem;
  }
}

TEST(GltfReader, GarbageIsAnError) {
  TempDir dir;
  write_bytes(dir.file("g.glb"), "\x01\x02garbage that is not glTF at all");
  EXPECT_NE(expect_input_error(dir.file("g.glb")).find("neither"), std::string::npos);
  write_bytes(dir.file("g.gltf"), "{ \"asset\": {\"version\": \"2.0\"}, \"meshes\": [ {{{ ");
  EXPECT_NE(expect_input_error(dir.file("g.gltf")).find("invalid glTF"), std::string::npos);
  // Random byte flips in a valid GLB: always InputError or a valid soup, never a crash.
  write_glb(dir.file("m.glb"), generated_soup(tiny_png()));
  const std::string good = slurp(dir.file("m.glb"));
  std::mt19937 rng(99);
  int rejected = 0;
  for (int trial = 0; trial < 150; ++trial) {
    std::string b = good;
    for (int e = 0; e < 3; ++e) b[rng() % b.size()] = static_cast<char>(rng());
    write_bytes(dir.file("f.glb"), b);
    try {
      TriangleSoup s = read_gltf(dir.file("f.glb"), nullptr);
      for (const Tri& t : s.triangles)
        for (uint32_t v : t) ASSERT_LT(v, s.num_vertices());
    } catch (const InputError&) {
      ++rejected;
    }
  }
  EXPECT_GT(rejected, 0);
}

TEST(GltfReader, IndexOutOfRangeIsAnError) {
  TempDir dir;
  auto [doc, bin] = triangle_gltf(5121, {0, 1, 7});
  std::string problem = expect_input_error(write_gltf(dir, "oor", doc, bin));
  EXPECT_NE(problem.find("index 7 out of range (3 vertices)"), std::string::npos) << problem;
}

TEST(GltfReader, AccessorBeyondItsBufferViewIsAnError) {
  TempDir dir;
  auto [doc, bin] = triangle_gltf();
  doc["accessors"][0]["count"] = 4;  // 48 bytes in a 36-byte view
  EXPECT_NE(expect_input_error(write_gltf(dir, "acc", doc, bin)).find("exceed bufferView"), std::string::npos);
  auto [doc2, bin2] = triangle_gltf();
  doc2["bufferViews"][0]["byteLength"] = 4000;  // view beyond the buffer
  std::string problem = expect_input_error(write_gltf(dir, "bv", doc2, bin2));
  EXPECT_FALSE(problem.empty());
}

TEST(GltfReader, NonFinitePositionIsAnError) {
  TempDir dir;
  auto [doc, bin] = triangle_gltf();
  float nan = std::nanf("");
  std::memcpy(&bin[16], &nan, 4);  // vertex 1, y
  EXPECT_NE(expect_input_error(write_gltf(dir, "nan", doc, bin)).find("non-finite"), std::string::npos);
}

TEST(GltfReader, NodeCycleIsAnError) {
  TempDir dir;
  auto [doc, bin] = triangle_gltf();
  doc["nodes"] = json::array({json{{"mesh", 0}, {"children", json::array({1})}}, json{{"children", json::array({0})}}});
  doc["scenes"] = json::array({json{{"nodes", json::array({0})}}});
  std::string problem = expect_input_error(write_gltf(dir, "cyc", doc, bin));
  EXPECT_FALSE(problem.empty());
}

TEST(GltfReader, InstancingBombIsRefused) {
  TempDir dir;
  auto [doc, bin] = triangle_gltf();
  // A POSITION accessor without bufferView (all zeros) and 2^22 vertices: nothing in the file backs it.
  doc["accessors"][0].erase("bufferView");
  doc["accessors"][0]["count"] = 1 << 22;
  doc["meshes"][0]["primitives"][0].erase("indices");
  EXPECT_NE(expect_input_error(write_gltf(dir, "zeros", doc, bin)).find("absurd count"), std::string::npos);
  // 200 nodes instancing a 20000-vertex mesh exceed max(2^20, 16 x file bytes) vertices.
  doc["accessors"][0]["count"] = 20000;
  doc["nodes"] = json::array();
  for (int i = 0; i < 200; ++i) doc["nodes"].push_back(json{{"mesh", 0}});
  std::string problem = expect_input_error(write_gltf(dir, "bomb", doc, bin));
  EXPECT_NE(problem.find("after instancing"), std::string::npos) << problem;
  // 20 instances are fine: 20 x 6666 triangles.
  doc["nodes"] = json::array();
  for (int i = 0; i < 20; ++i) doc["nodes"].push_back(json{{"mesh", 0}});
  EXPECT_EQ(read_gltf(write_gltf(dir, "ok", doc, bin), nullptr).num_faces(), 20u * 6666u);
}
