// Tests of the PLY reader/writer (src/io/ply.cpp): the real Helsinki crop, round trips,
// ascii/binary/big-endian equivalence, and one test per kind of bad input.
#include <owt/error.hpp>
#include <owt/io.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <sstream>

#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace owt;

namespace {

using owt_test::TempDir;
using owt_test::write_bytes;
using owt_test::slurp;

/// A (nx x ny) grid of quads split into triangles, far from the origin (float would lose precision).
TriangleSoup grid_soup(int nx, int ny, bool uvs) {
  TriangleSoup s;
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i)
      s.positions.push_back({385123.123456789 + 0.1 * i, 6672000.987654321 + 0.1 * j, 12.3456789 + 0.01 * i * j});
  auto id = [&](int i, int j) { return static_cast<uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      s.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      s.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  if (uvs)
    for (const Tri& t : s.triangles)
      for (uint32_t v : t) {
        const Vec3& p = s.positions[v];
        s.corner_uvs.push_back({static_cast<float>((p.x - 385123.0) / 3.0), static_cast<float>((p.y - 6672000.0) / 3.0)});
      }
  return s;
}

std::string helsinki_ply() { return std::string(OWT_SHARED_DATA_DIR) + "/helsinki-sum-cc/tiny_test_c.ply"; }

const std::vector<int32_t>* find_prop(const PlyMesh& m, const std::string& name) {
  for (const auto& p : m.face_int_properties)
    if (p.first == name) return &p.second;
  return nullptr;
}

std::string expect_input_error(const std::string& bytes, const std::string& dir = ".") {
  try {
    std::vector<std::string> w;
    parse_ply(bytes, "test.ply", dir, &w, false);
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "test.ply");
    return e.problem();
  }
  ADD_FAILURE() << "no InputError thrown";
  return {};
}

template <typename T>
void put_be(std::string& s, T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  for (std::size_t i = 0; i < sizeof(T); ++i) s.push_back(static_cast<char>(b[sizeof(T) - 1 - i]));
}
template <typename T>
void put_le(std::string& s, T v) {
  s.append(reinterpret_cast<const char*>(&v), sizeof(T));
}

}  // namespace

TEST(PlyReader, HelsinkiCropLoadsWithLabelsUvsAndTexture) {
  if (!fs::exists(helsinki_ply())) GTEST_SKIP() << "no Helsinki crop at " << helsinki_ply();
  std::vector<std::string> warnings;
  PlyMesh m = read_ply(helsinki_ply(), &warnings);
  EXPECT_TRUE(warnings.empty()) << warnings.front();
  EXPECT_EQ(m.soup.num_vertices(), 1110u);
  EXPECT_EQ(m.soup.num_faces(), 1973u);
  ASSERT_EQ(m.soup.corner_uvs.size(), 3u * 1973u);
  float umin = 1e9f, umax = -1e9f, vmin = 1e9f, vmax = -1e9f;
  for (const Vec2f& uv : m.soup.corner_uvs) {
    umin = std::min(umin, uv.u); umax = std::max(umax, uv.u);
    vmin = std::min(vmin, uv.v); vmax = std::max(vmax, uv.v);
  }
  // Extremes of the file's texcoord values (SOURCE.md rounds them to [0.04,0.99]x[0.32,0.83]).
  EXPECT_NEAR(umin, 0.037961, 1e-6);
  EXPECT_NEAR(umax, 0.993332, 1e-6);
  EXPECT_NEAR(vmin, 0.315259, 1e-6);
  EXPECT_NEAR(vmax, 0.826027, 1e-6);
  // First face: "3 1 767 174 ... 6 0.736591 0.669415 0.742212 0.666874 0.740476 0.669201"
  EXPECT_EQ(m.soup.triangles[0], (Tri{1, 767, 174}));
  EXPECT_FLOAT_EQ(m.soup.corner_uvs[1].u, 0.742212f);
  EXPECT_FLOAT_EQ(m.soup.corner_uvs[2].v, 0.669201f);
  EXPECT_EQ(m.soup.positions[0], (Vec3{7750.950, 4750.950, 16.62650}));
  Box3 b = m.soup.bbox();
  EXPECT_GE(b.min.x, 7717.0); EXPECT_LE(b.max.x, 7751.0);
  EXPECT_GE(b.min.y, 4728.0); EXPECT_LE(b.max.y, 4751.0);
  EXPECT_GE(b.min.z, 2.1);    EXPECT_LE(b.max.z, 16.7);

  ASSERT_EQ(m.soup.materials.size(), 1u);
  EXPECT_TRUE(m.soup.materials[0].textured());
  EXPECT_EQ(fs::path(m.soup.materials[0].texture_path).filename().string(), "Tile_+1990_+2690_0.jpg");
  EXPECT_TRUE(fs::is_regular_file(m.soup.materials[0].texture_path));
  ASSERT_EQ(m.soup.face_material.size(), 1973u);
  EXPECT_TRUE(std::all_of(m.soup.face_material.begin(), m.soup.face_material.end(), [](int32_t x) { return x == 0; }));

  const auto* label = find_prop(m, "label");
  ASSERT_NE(label, nullptr);
  std::map<int, int> counts;
  for (int32_t l : *label) ++counts[l];
  EXPECT_EQ(counts[1], 793);
  EXPECT_EQ(counts[2], 460);
  EXPECT_EQ(counts[3], 720);
  EXPECT_EQ(counts.size(), 3u);
  const auto* seg = find_prop(m, "face_segment_id");
  ASSERT_NE(seg, nullptr);
  EXPECT_EQ(seg->size(), 1973u);
  const auto* texnumber = find_prop(m, "texnumber");
  ASSERT_NE(texnumber, nullptr);
  EXPECT_TRUE(std::all_of(texnumber->begin(), texnumber->end(), [](int32_t x) { return x == 0; }));
  // red/green/blue are uchar scalars: integer face properties too; label_probabilities (float) is not.
  EXPECT_NE(find_prop(m, "red"), nullptr);
  EXPECT_EQ(find_prop(m, "label_probabilities"), nullptr);
}

TEST(PlyWriter, BinaryRoundTripIsExact) {
  TempDir dir;
  TriangleSoup s = grid_soup(7, 5, true);
  std::vector<FaceIntProperty> props = {{"label", {}}, {"segment", {}}};
  for (std::size_t f = 0; f < s.num_faces(); ++f) {
    props[0].second.push_back(static_cast<int32_t>(f % 3));
    props[1].second.push_back(static_cast<int32_t>(f) * -1000 - 7);
  }
  write_ply(dir.file("grid.ply"), s, props);
  std::vector<std::string> w;
  PlyMesh m = read_ply(dir.file("grid.ply"), &w);
  EXPECT_TRUE(w.empty());
  ASSERT_EQ(m.soup.num_vertices(), s.num_vertices());
  for (std::size_t i = 0; i < s.num_vertices(); ++i) EXPECT_EQ(m.soup.positions[i], s.positions[i]) << i;
  EXPECT_EQ(m.soup.triangles, s.triangles);
  ASSERT_EQ(m.soup.corner_uvs.size(), s.corner_uvs.size());
  for (std::size_t i = 0; i < s.corner_uvs.size(); ++i) {
    EXPECT_EQ(m.soup.corner_uvs[i].u, s.corner_uvs[i].u);
    EXPECT_EQ(m.soup.corner_uvs[i].v, s.corner_uvs[i].v);
  }
  ASSERT_EQ(m.face_int_properties.size(), 2u);
  EXPECT_EQ(m.face_int_properties[0], props[0]);
  EXPECT_EQ(m.face_int_properties[1], props[1]);
  EXPECT_TRUE(m.soup.materials.empty());
  // No temporary file left behind.
  int files = 0;
  for (auto& e : fs::directory_iterator(dir.path)) { (void)e; ++files; }
  EXPECT_EQ(files, 1);
}

TEST(PlyWriter, RejectsFacePropertyOfWrongLength) {
  TempDir dir;
  TriangleSoup s = grid_soup(2, 2, false);
  std::vector<FaceIntProperty> props = {{"label", std::vector<int32_t>(s.num_faces() - 1, 0)}};
  EXPECT_THROW(write_ply(dir.file("x.ply"), s, props), std::invalid_argument);
  EXPECT_FALSE(fs::exists(dir.file("x.ply")));
}

TEST(PlyWriter, CopiesTextureBesideThePly) {
  if (!fs::exists(helsinki_ply())) GTEST_SKIP() << "no Helsinki crop at " << helsinki_ply();
  TempDir dir;
  PlyMesh src = read_ply(helsinki_ply(), nullptr);
  const auto* label = find_prop(src, "label");
  ASSERT_NE(label, nullptr);
  write_ply(dir.file("copy.ply"), src.soup, {{"label", *label}});
  EXPECT_TRUE(fs::is_regular_file(dir.file("Tile_+1990_+2690_0.jpg")));
  EXPECT_EQ(fs::file_size(dir.file("Tile_+1990_+2690_0.jpg")), fs::file_size(src.soup.materials[0].texture_path));
  std::vector<std::string> w;
  PlyMesh back = read_ply(dir.file("copy.ply"), &w);
  EXPECT_TRUE(w.empty());
  ASSERT_EQ(back.soup.materials.size(), 1u);
  EXPECT_TRUE(fs::equivalent(back.soup.materials[0].texture_path, dir.file("Tile_+1990_+2690_0.jpg")));
  EXPECT_EQ(back.soup.num_faces(), 1973u);
  EXPECT_EQ(*find_prop(back, "label"), *label);
  // Writing again beside the texture that is already there keeps it (no self-copy).
  auto before = fs::last_write_time(dir.file("Tile_+1990_+2690_0.jpg"));
  write_ply(dir.file("copy2.ply"), back.soup);
  EXPECT_EQ(fs::last_write_time(dir.file("Tile_+1990_+2690_0.jpg")), before);
}

TEST(PlyReader, AsciiAndBinaryGiveTheSameMesh) {
  TempDir dir;
  TriangleSoup s = grid_soup(4, 3, true);
  std::vector<FaceIntProperty> props = {{"label", {}}};
  for (std::size_t f = 0; f < s.num_faces(); ++f) props[0].second.push_back(static_cast<int32_t>(f * 7 % 5) - 2);
  write_ply(dir.file("b.ply"), s, props);

  std::ostringstream a;
  a.precision(17);
  a << "ply\r\nformat ascii 1.0\r\ncomment made by hand\r\nelement vertex " << s.num_vertices()
    << "\r\nproperty double x\r\nproperty double y\r\nproperty double z\r\nelement face " << s.num_faces()
    << "\r\nproperty list uchar int vertex_indices\r\nproperty int label\r\nproperty list uchar float texcoord\r\nend_header\r\n";
  for (const Vec3& p : s.positions) a << p.x << " " << p.y << "  " << p.z << "\r\n";
  for (std::size_t f = 0; f < s.num_faces(); ++f) {
    a << "3 " << s.triangles[f][0] << " " << s.triangles[f][1] << " " << s.triangles[f][2] << " " << props[0].second[f] << " 6";
    for (int k = 0; k < 3; ++k) a << " " << s.corner_uvs[3 * f + k].u << " " << s.corner_uvs[3 * f + k].v;
    a << "\r\n";
  }
  PlyMesh ma = parse_ply(a.str(), "a.ply", dir.path.string(), nullptr, false);
  PlyMesh mb = read_ply(dir.file("b.ply"), nullptr);
  ASSERT_EQ(ma.soup.num_vertices(), mb.soup.num_vertices());
  for (std::size_t i = 0; i < ma.soup.num_vertices(); ++i) EXPECT_EQ(ma.soup.positions[i], mb.soup.positions[i]);
  EXPECT_EQ(ma.soup.triangles, mb.soup.triangles);
  ASSERT_EQ(ma.soup.corner_uvs.size(), mb.soup.corner_uvs.size());
  for (std::size_t i = 0; i < ma.soup.corner_uvs.size(); ++i) {
    EXPECT_EQ(ma.soup.corner_uvs[i].u, mb.soup.corner_uvs[i].u);
    EXPECT_EQ(ma.soup.corner_uvs[i].v, mb.soup.corner_uvs[i].v);
  }
  EXPECT_EQ(ma.face_int_properties, mb.face_int_properties);
}

TEST(PlyReader, BigEndianWithMixedTypesAndUnknownProperties) {
  // vertex: float x, uchar junk, list int short extra, double y, float z, float s, float t
  // face: int count vertex_index (uint), short label, list uchar double junk; plus an unknown element.
  std::string b =
      "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty float x\nproperty uchar junk\n"
      "property list int short extra\nproperty double y\nproperty float z\nproperty float s\nproperty float t\n"
      "element edge 2\nproperty list uchar uint ends\nproperty ushort w\n"
      "element face 1\nproperty list int uint vertex_index\nproperty short label\nproperty list uchar double junk\n"
      "end_header\n";
  const float xs[4] = {0.f, 1.f, 1.f, 0.f};
  const double ys[4] = {0.0, 0.0, 2.5, 2.5};
  for (int i = 0; i < 4; ++i) {
    put_be<float>(b, xs[i]);
    put_be<uint8_t>(b, 200);
    put_be<int32_t>(b, i);  // i shorts follow
    for (int k = 0; k < i; ++k) put_be<int16_t>(b, static_cast<int16_t>(-k));
    put_be<double>(b, ys[i]);
    put_be<float>(b, 3.0f + i);
    put_be<float>(b, xs[i]);
    put_be<float>(b, static_cast<float>(ys[i] / 2.5));
  }
  for (int e = 0; e < 2; ++e) {
    put_be<uint8_t>(b, 2);
    put_be<uint32_t>(b, 0);
    put_be<uint32_t>(b, 1);
    put_be<uint16_t>(b, 9);
  }
  put_be<int32_t>(b, 4);
  for (uint32_t v : {0u, 1u, 2u, 3u}) put_be<uint32_t>(b, v);
  put_be<int16_t>(b, -42);
  put_be<uint8_t>(b, 2);
  put_be<double>(b, 1.0);
  put_be<double>(b, 2.0);

  std::vector<std::string> w;
  PlyMesh m = parse_ply(b, "be.ply", ".", &w, false);
  ASSERT_EQ(m.soup.num_vertices(), 4u);
  for (int i = 0; i < 4; ++i) EXPECT_EQ(m.soup.positions[i], (Vec3{xs[i], ys[i], 3.0 + i}));
  // The quad is fan-triangulated; per-vertex s,t become corner UVs.
  ASSERT_EQ(m.soup.num_faces(), 2u);
  EXPECT_EQ(m.soup.triangles[0], (Tri{0, 1, 2}));
  EXPECT_EQ(m.soup.triangles[1], (Tri{0, 2, 3}));
  ASSERT_EQ(m.soup.corner_uvs.size(), 6u);
  EXPECT_EQ(m.soup.corner_uvs[4].u, 1.f);  // triangle 1, corner 1 = vertex 2
  EXPECT_EQ(m.soup.corner_uvs[4].v, 1.f);
  EXPECT_EQ(m.soup.corner_uvs[5].u, 0.f);  // vertex 3
  EXPECT_EQ(m.soup.corner_uvs[5].v, 1.f);
  ASSERT_EQ(m.face_int_properties.size(), 1u);
  EXPECT_EQ(m.face_int_properties[0].first, "label");
  EXPECT_EQ(m.face_int_properties[0].second, (std::vector<int32_t>{-42, -42}));
}

TEST(PlyReader, PentagonWithPerWedgeTexcoordsIsFanned) {
  std::string a =
      "ply\nformat ascii 1.0\nelement vertex 5\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nproperty list uchar float texcoord\nproperty uint id\nend_header\n"
      "0 0 0\n1 0 0\n2 1 0\n1 2 0\n0 1 0\n"
      "5 0 1 2 3 4 10 0.0 0.0 0.1 0.1 0.2 0.2 0.3 0.3 0.4 0.4 77\n"
      "2 0 1 0 5\n";
  std::vector<std::string> w;
  PlyMesh m = parse_ply(a, "p.ply", ".", &w, false);
  ASSERT_EQ(m.soup.num_faces(), 3u);  // pentagon -> 3 triangles; the 2-vertex face is skipped
  EXPECT_EQ(m.soup.triangles[2], (Tri{0, 3, 4}));
  EXPECT_FLOAT_EQ(m.soup.corner_uvs[7].u, 0.3f);
  EXPECT_FLOAT_EQ(m.soup.corner_uvs[8].v, 0.4f);
  EXPECT_EQ(m.face_int_properties[0].second, (std::vector<int32_t>{77, 77, 77}));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("fewer than 3"), std::string::npos);
}

TEST(PlyReader, SeveralTextureFilesUseTexnumber) {
  if (!fs::exists(helsinki_ply())) GTEST_SKIP() << "no Helsinki crop at " << helsinki_ply();
  TempDir dir;
  fs::copy_file(std::string(OWT_SHARED_DATA_DIR) + "/helsinki-sum-cc/Tile_+1990_+2690_0.jpg", dir.file("a.jpg"));
  std::string a =
      "ply\nformat ascii 1.0\ncomment TextureFile a.jpg\ncomment TextureFile b missing.jpg\nelement vertex 3\n"
      "property float x\nproperty float y\nproperty float z\nelement face 3\nproperty list uchar int vertex_indices\n"
      "property int texnumber\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2 1\n3 0 2 1 0\n3 1 2 0 5\n";
  std::vector<std::string> w;
  PlyMesh m = parse_ply(a, dir.file("t.ply"), dir.path.string(), &w, true);
  ASSERT_EQ(m.soup.materials.size(), 2u);
  EXPECT_TRUE(m.soup.materials[0].textured());
  EXPECT_FALSE(m.soup.materials[1].textured());  // "b missing.jpg" (a name with a space) does not exist
  EXPECT_EQ(m.soup.face_material, (std::vector<int32_t>{1, 0, -1}));
  ASSERT_EQ(w.size(), 2u);
  EXPECT_NE(w[0].find("b missing.jpg"), std::string::npos);
}

TEST(PlyReader, MissingTextureIsAWarningNotAnError) {
  TempDir dir;
  std::string a =
      "ply\nformat ascii 1.0\ncomment TextureFile nothere.jpg\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  write_bytes(dir.file("m.ply"), a);
  std::vector<std::string> w;
  PlyMesh m = read_ply(dir.file("m.ply"), &w);
  EXPECT_EQ(m.soup.num_faces(), 1u);
  ASSERT_EQ(m.soup.materials.size(), 1u);
  EXPECT_FALSE(m.soup.materials[0].textured());
  EXPECT_EQ(m.soup.face_material, (std::vector<int32_t>{0}));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("nothere.jpg"), std::string::npos);
  EXPECT_NE(w[0].find(dir.file("m.ply")), std::string::npos);
}

TEST(PlyReader, UnreadableTextureIsAWarning) {
  TempDir dir;
  write_bytes(dir.file("fake.jpg"), "this is not a jpeg");
  std::string a =
      "ply\nformat ascii 1.0\ncomment TextureFile fake.jpg\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  std::vector<std::string> w;
  PlyMesh m = parse_ply(a, "m.ply", dir.path.string(), &w, true);
  ASSERT_EQ(m.soup.materials.size(), 1u);
  EXPECT_FALSE(m.soup.materials[0].textured());
  ASSERT_EQ(w.size(), 1u);
  EXPECT_NE(w[0].find("fake.jpg"), std::string::npos);
}

TEST(PlyReader, TexturePathEscapingTheFolderIsAnError) {
  TempDir dir;
  fs::create_directories(dir.path / "sub");
  write_bytes(dir.file("x.jpg"), "outside");
  std::string a =
      "ply\nformat ascii 1.0\ncomment TextureFile ../x.jpg\nelement vertex 3\nproperty float x\nproperty float y\n"
      "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  std::string problem = expect_input_error(a, (dir.path / "sub").string());
  EXPECT_NE(problem.find("outside"), std::string::npos) << problem;
  EXPECT_NE(problem.find("../x.jpg"), std::string::npos) << problem;
}

TEST(PlyReader, TruncatedBinaryNamesTheElement) {
  TempDir dir;
  TriangleSoup s = grid_soup(5, 5, true);
  write_ply(dir.file("g.ply"), s);
  std::string bytes = slurp(dir.file("g.ply"));
  std::string problem = expect_input_error(bytes.substr(0, bytes.size() - 10));
  EXPECT_NE(problem.find("truncated"), std::string::npos) << problem;
  EXPECT_NE(problem.find("'face' at entry 49 of 50"), std::string::npos) << problem;
  // Cut in the vertex block: the count check refuses it before reading.
  std::size_t header_end = bytes.find("end_header\n") + 11;
  problem = expect_input_error(bytes.substr(0, header_end + 100));
  EXPECT_NE(problem.find("'vertex'"), std::string::npos) << problem;
}

TEST(PlyReader, TruncatedAsciiNamesTheLine) {
  std::string a =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 2";
  std::string problem = expect_input_error(a);
  EXPECT_NE(problem.find("truncated"), std::string::npos) << problem;
  EXPECT_NE(problem.find("'face' at entry 1 of 2"), std::string::npos) << problem;
  EXPECT_NE(problem.find("line 14"), std::string::npos) << problem;
}

TEST(PlyReader, GarbageIsRejected) {
  EXPECT_NE(expect_input_error("\x7f" "ELF\x02\x01\x01garbage bytes").find("not a PLY"), std::string::npos);
  EXPECT_NE(expect_input_error("").find("not a PLY"), std::string::npos);
  EXPECT_NE(expect_input_error("ply\nformat ascii 1.0\nelement vertex 1\n").find("end_header"), std::string::npos);
  EXPECT_NE(expect_input_error("ply\nformat ascii 1.0\nproperty float x\nend_header\n").find("before any element"),
            std::string::npos);
  EXPECT_NE(expect_input_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty quad x\nend_header\n").find("unknown type"),
            std::string::npos);
  EXPECT_NE(expect_input_error("ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nend_header\n1\n").find("lacks x, y or z"),
            std::string::npos);
  std::string a =
      "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\n"
      "end_header\n0 0 0\n1 zz 0\n";
  std::string problem = expect_input_error(a);
  EXPECT_NE(problem.find("line 9"), std::string::npos) << problem;
  EXPECT_NE(problem.find("'zz'"), std::string::npos) << problem;
  // Random bytes after a valid header never crash: always InputError.
  std::mt19937 rng(7);
  std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 20\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 10\nproperty list int int vertex_indices\nproperty list uchar float texcoord\nend_header\n";
  for (int trial = 0; trial < 200; ++trial) {
    std::string b = header;
    int n = static_cast<int>(rng() % 600);
    for (int i = 0; i < n; ++i) b.push_back(static_cast<char>(rng()));
    try {
      parse_ply(b, "r.ply", ".", nullptr, false);
    } catch (const InputError&) {
    }
  }
}

TEST(PlyReader, RandomMutationsOnlyEverThrowInputError) {
  TempDir dir;
  TriangleSoup s = grid_soup(3, 3, true);
  write_ply(dir.file("g.ply"), s, {{"label", std::vector<int32_t>(s.num_faces(), 1)}});
  const std::string good = slurp(dir.file("g.ply"));
  std::mt19937 rng(12345);
  int parsed = 0, rejected = 0;
  for (int trial = 0; trial < 3000; ++trial) {
    std::string b = good;
    int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      std::size_t at = rng() % b.size();
      switch (rng() % 3) {
        case 0: b[at] = static_cast<char>(rng()); break;
        case 1: b.erase(at, 1 + rng() % 8); break;
        default: b.insert(at, 1, static_cast<char>(rng())); break;
      }
      if (b.empty()) b = "p";
    }
    try {
      PlyMesh m = parse_ply(b, "mut.ply", dir.path.string(), nullptr, false);
      for (const Tri& t : m.soup.triangles)
        for (uint32_t v : t) ASSERT_LT(v, m.soup.num_vertices());
      for (const Vec3& p : m.soup.positions) ASSERT_TRUE(is_finite(p));
      ++parsed;
    } catch (const InputError&) {
      ++rejected;
    }
  }
  EXPECT_GT(parsed, 0);
  EXPECT_GT(rejected, 0);
}

TEST(PlyReader, IndexOutOfRangeIsAnError) {
  std::string a =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n3 0 1 3\n";
  std::string problem = expect_input_error(a);
  EXPECT_NE(problem.find("vertex index 3 out of range (3 vertices)"), std::string::npos) << problem;
  EXPECT_NE(problem.find("entry 1"), std::string::npos) << problem;
  // Negative index, binary.
  std::string b =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uchar int vertex_indices\nend_header\n";
  for (int i = 0; i < 9; ++i) put_le<float>(b, 1.f * i);
  put_le<uint8_t>(b, 3);
  for (int v : {0, -1, 2}) put_le<int32_t>(b, v);
  EXPECT_NE(expect_input_error(b).find("out of range"), std::string::npos);
  // Faces before vertices are validated after both are read.
  std::string c =
      "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\nelement vertex 3\n"
      "property float x\nproperty float y\nproperty float z\nend_header\n3 0 1 5\n0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_NE(expect_input_error(c).find("vertex index 5 out of range"), std::string::npos);
}

TEST(PlyReader, NonFiniteCoordinateIsAnError) {
  std::string a =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "end_header\n0 0 0\n1 nan 0\n0 1 0\n";
  std::string problem = expect_input_error(a);
  EXPECT_NE(problem.find("non-finite"), std::string::npos) << problem;
  EXPECT_NE(problem.find("entry 1"), std::string::npos) << problem;
  std::string b =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1\nproperty double x\nproperty double y\nproperty double z\n"
      "end_header\n";
  put_le<double>(b, 1.0);
  put_le<double>(b, INFINITY);
  put_le<double>(b, 2.0);
  EXPECT_NE(expect_input_error(b).find("non-finite"), std::string::npos);
}

TEST(PlyReader, AbsurdCountsAreRefusedBeforeAllocating) {
  std::string b =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\nproperty double x\nproperty double y\n"
      "property double z\nelement face 0\nproperty list uchar int vertex_indices\nend_header\n";
  b.append(48, '\0');
  std::string problem = expect_input_error(b);
  EXPECT_NE(problem.find("'vertex' declares 4000000000 entries"), std::string::npos) << problem;
  std::string c =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 18446744073709551615\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n";
  EXPECT_NE(expect_input_error(c).find("absurd"), std::string::npos);
  // A list count far beyond the remaining bytes.
  std::string d =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list uint int vertex_indices\nend_header\n";
  for (int i = 0; i < 9; ++i) put_le<float>(d, 0.f);
  put_le<uint32_t>(d, 0xFFFFFFF0u);
  put_le<int32_t>(d, 0);
  EXPECT_NE(expect_input_error(d).find("truncated"), std::string::npos);
}

TEST(PlyReader, NegativeListCountIsAnError) {
  std::string a =
      "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list char int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n-3 0 1 2\n";
  EXPECT_NE(expect_input_error(a).find("negative list count -3"), std::string::npos);
  std::string b =
      "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
      "element face 1\nproperty list char int vertex_indices\nend_header\n";
  for (int i = 0; i < 9; ++i) put_le<float>(b, 0.f);
  put_le<int8_t>(b, -2);
  b.append(12, '\0');
  EXPECT_NE(expect_input_error(b).find("negative list count -2"), std::string::npos);
}
