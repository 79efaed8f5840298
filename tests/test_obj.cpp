// OBJ / MTL / metadata.xml / production ingest: correct parsing and one test per bad input.
#include <owt/error.hpp>
#include <owt/io.hpp>

#include <gtest/gtest.h>

#include "test_support.hpp"

#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;
using namespace owt;

namespace {

using owt_test::TempDir;

const char* kMeta = R"(<?xml version="1.0" encoding="utf-8"?>
<ModelMetadata version="1"><SRS>EPSG:32633</SRS><SRSOrigin>500000,4000000,10</SRSOrigin></ModelMetadata>)";

std::string quad_obj(double x0, const std::string& mtl = "") {
  std::string s = mtl.empty() ? "" : "mtllib " + mtl + "\nusemtl m0\n";
  for (int j = 0; j < 2; ++j)
    for (int i = 0; i < 2; ++i)
      s += "v " + std::to_string(x0 + i) + " " + std::to_string(j) + " 0\n";
  s += "vt 0 0\nvt 1 0\nvt 0 1\nvt 1 1\n";
  s += "f 1/1 2/2 4/4\nf 1/1 4/4 3/3\n";
  return s;
}

std::string expect_input_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected InputError";
  return {};
}

}  // namespace

TEST(Obj, ParsesVerticesFacesUvsAndPolygons) {
  std::vector<std::string> warnings;
  TriangleSoup s = parse_obj("# c\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n"
                             "vn 0 0 1\ng x\ns 1\nf 1/1/1 2/2/1 3/3/1 4/4/1\nf -4 -2 -1\n",
                             "t.obj", ".", &warnings);
  ASSERT_EQ(s.num_vertices(), 4u);
  ASSERT_EQ(s.num_faces(), 3u);  // quad fan-triangulated + 1 triangle
  EXPECT_EQ(s.triangles[2], (Tri{0, 2, 3}));  // negative indices relative to the end
  ASSERT_TRUE(s.has_uvs());
  // The quad's two triangles carry, per corner, the vt of that corner (vt i belongs to v i),
  // and cover the quad exactly.
  const Vec2f expected_uv[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  for (int f = 0; f < 2; ++f)
    for (int k = 0; k < 3; ++k) {
      EXPECT_FLOAT_EQ(s.corner_uvs[3 * f + k].u, expected_uv[s.triangles[f][k]].u);
      EXPECT_FLOAT_EQ(s.corner_uvs[3 * f + k].v, expected_uv[s.triangles[f][k]].v);
    }
  EXPECT_NEAR(triangle_area(s.corner(0, 0), s.corner(0, 1), s.corner(0, 2)) +
                  triangle_area(s.corner(1, 0), s.corner(1, 1), s.corner(1, 2)), 1.0, 1e-12);
  EXPECT_NEAR(s.area(), 1.5, 1e-12);
}

TEST(Obj, NumbersParseExactly) {
  TriangleSoup s = parse_obj("v 597400.123456 -3447800.000001 1e-3\nv 0.1 2.5E+2 -0\nv 123456789012345678 1 0.30000000000000004\nf 1 2 3\n",
                             "t.obj", ".", nullptr);
  EXPECT_EQ(s.positions[0].x, 597400.123456);
  EXPECT_EQ(s.positions[0].y, -3447800.000001);
  EXPECT_EQ(s.positions[0].z, 1e-3);
  EXPECT_EQ(s.positions[1].x, 0.1);
  EXPECT_EQ(s.positions[1].y, 250.0);
  EXPECT_EQ(s.positions[2].x, 123456789012345678.0);
  EXPECT_EQ(s.positions[2].z, 0.30000000000000004);
}

TEST(Obj, BadInputsAreOneLineErrorsNamingFileAndLine) {
  struct Case { const char* text; const char* needle; };
  const Case cases[] = {
      {"v 0 0 0\nv 1 0 0\nf 1 2 3\n", "line 3: vertex index 3 out of range"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 0\n", "out of range"},
      {"v 0 0 nan\n", "line 1: vertex coordinate is NaN or infinite"},
      {"v 0 inf 0\n", "NaN or infinite"},
      {"v 0 0\n", "malformed vertex"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2\n", "fewer than 3 vertices"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1/5 2 3\n", "texture index 5 out of range"},
      {"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n", "malformed face"},
      {"\x7f\x45\x4c\x46\x01\x02\x00\x00garbage", "binary data"},
      {"v 1 2 3\nhello world\n", "unknown statement"},
      {"v 1.0 2.0 3.", nullptr},  // truncated but still a valid last vertex: no error
  };
  for (const Case& c : cases) {
    if (!c.needle) {
      EXPECT_NO_THROW(parse_obj(c.text, "bad.obj", ".", nullptr));
      continue;
    }
    std::string msg = expect_input_error([&] { parse_obj(c.text, "bad.obj", ".", nullptr); });
    EXPECT_EQ(msg.rfind("bad.obj: ", 0), 0u) << msg;
    EXPECT_NE(msg.find(c.needle), std::string::npos) << "message '" << msg << "' lacks '" << c.needle << "'";
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
}

TEST(Obj, TruncatedFileMidVertexIsAnError) {
  std::string msg = expect_input_error([&] { parse_obj("v 0 0 0\nv 1 0", "cut.obj", ".", nullptr); });
  EXPECT_NE(msg.find("line 2: malformed vertex"), std::string::npos) << msg;
}

TEST(Obj, MaterialsAndMissingTextureWarn) {
  TempDir d;
  d.write("a.mtl", "newmtl m0\nKd 0.5 0.25 1\nmap_Kd -s 1 1 1 missing.jpg\n");
  std::string obj = d.write("a.obj", quad_obj(0, "a.mtl"));
  std::vector<std::string> warnings;
  TriangleSoup s = read_obj(obj, &warnings);
  ASSERT_EQ(s.materials.size(), 1u);
  EXPECT_EQ(s.materials[0].name, "m0");
  EXPECT_FLOAT_EQ(s.materials[0].diffuse[1], 0.25f);
  EXPECT_TRUE(s.materials[0].texture_path.empty());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("missing.jpg: texture missing"), std::string::npos) << warnings[0];
  EXPECT_EQ(s.face_material, (std::vector<int32_t>{0, 0}));
}

TEST(Obj, CorruptTextureWarnsAndContinuesUntextured) {
  TempDir d;
  d.write("bad.jpg", "this is not a jpeg");
  d.write("a.mtl", "newmtl m0\nmap_Kd bad.jpg\n");
  std::string obj = d.write("a.obj", quad_obj(0, "a.mtl"));
  std::vector<std::string> warnings;
  TriangleSoup s = read_obj(obj, &warnings);
  EXPECT_TRUE(s.materials[0].texture_path.empty());
  ASSERT_EQ(warnings.size(), 1u);
  EXPECT_NE(warnings[0].find("unreadable texture"), std::string::npos) << warnings[0];
}

TEST(Obj, TexturePathOutsideTheFolderIsRefused) {
  TempDir d;
  d.write("outside.jpg", "x");
  d.write("prod/a.mtl", "newmtl m0\nmap_Kd ../outside.jpg\n");
  std::string obj = d.write("prod/a.obj", quad_obj(0, "a.mtl"));
  std::string msg = expect_input_error([&] { read_obj(obj, nullptr); });
  EXPECT_NE(msg.find("points outside the production folder"), std::string::npos) << msg;
  d.write("prod/b.obj", "mtllib /etc/passwd\n");
  msg = expect_input_error([&] { read_obj((d.path / "prod/b.obj").string(), nullptr); });
  EXPECT_NE(msg.find("mtllib '/etc/passwd' points outside"), std::string::npos) << msg;
}

TEST(Metadata, ParsesSrsAndOrigin) {
  Georef g = parse_metadata_xml(kMeta, "metadata.xml");
  EXPECT_EQ(g.srs, "EPSG:32633");
  EXPECT_EQ(g.origin, (Vec3{500000, 4000000, 10}));
  Georef e = parse_metadata_xml("<ModelMetadata><SRS>ENU:60.1,24.9</SRS></ModelMetadata>", "m.xml");
  EXPECT_EQ(e.srs, "ENU:60.1,24.9");
  EXPECT_EQ(e.origin, (Vec3{0, 0, 0}));
}

TEST(Metadata, BadXmlIsAnError) {
  const char* bad[] = {"<ModelMetadata><SRS>EPSG:32633</SRS>", "\x01\x02\x03garbage",
                       "<Other/>", "<ModelMetadata><SRSOrigin>1,2,3</SRSOrigin></ModelMetadata>",
                       "<ModelMetadata><SRS>EPSG:4326</SRS></ModelMetadata>",
                       "<ModelMetadata><SRS>EPSG:32633</SRS><SRSOrigin>1,2</SRSOrigin></ModelMetadata>",
                       "<ModelMetadata><SRS>EPSG:32633</SRS><SRSOrigin>1,nan,2</SRSOrigin></ModelMetadata>"};
  for (const char* x : bad) {
    std::string msg = expect_input_error([&] { parse_metadata_xml(x, "metadata.xml"); });
    EXPECT_EQ(msg.rfind("metadata.xml: ", 0), 0u) << msg;
  }
}

TEST(Production, ReadsAllTilesFinestLevelAndCrops) {
  TempDir d;
  d.write("metadata.xml", kMeta);
  d.write("Data/Tile_+000_+000/Tile_+000_+000.obj", quad_obj(0));
  d.write("Data/Tile_+001_+000/Tile_+001_+000_L15_0.obj", quad_obj(100));  // coarse level: skipped
  d.write("Data/Tile_+001_+000/Tile_+001_+000_L16_0.obj", quad_obj(1));
  d.write("Data/Tile_+001_+000/Tile_+001_+000_L16_1.obj", quad_obj(2));
  d.write("Data/NotATile/x.obj", quad_obj(50));
  Ingested in = read_input(d.path.string());
  EXPECT_EQ(in.kind, "production");
  EXPECT_EQ(in.tiles, 2);
  EXPECT_EQ(in.georef.srs, "EPSG:32633");
  EXPECT_EQ(in.soup.num_faces(), 6u);
  EXPECT_EQ(in.soup.num_vertices(), 12u);
  Box3 b = in.soup.bbox();
  EXPECT_EQ(b.min.x, 0);
  EXPECT_EQ(b.max.x, 3);
  // The metadata.xml path works too, and the AOI keeps faces by centroid.
  IngestParams p;
  p.aoi = std::array<double, 4>{0.9, -1, 2.1, 2};
  Ingested cropped = read_input((d.path / "metadata.xml").string(), p);
  EXPECT_EQ(cropped.soup.num_faces(), 2u);
  EXPECT_EQ(cropped.faces_cropped, 4u);
  for (const Vec3& v : cropped.soup.positions) EXPECT_TRUE(v.x >= 1 && v.x <= 2);
  // Thread count does not change the result.
  IngestParams one;
  one.threads = 1;
  Ingested in1 = read_input(d.path.string(), one);
  EXPECT_EQ(in1.soup.positions.size(), in.soup.positions.size());
  for (std::size_t i = 0; i < in.soup.positions.size(); ++i) EXPECT_EQ(in1.soup.positions[i], in.soup.positions[i]);
}

TEST(Production, EmptyAoiAndMissingMetadataAreErrors) {
  TempDir d;
  d.write("Data/Tile_+000_+000/Tile_+000_+000.obj", quad_obj(0));
  std::string msg = expect_input_error([&] { read_input(d.path.string()); });
  EXPECT_NE(msg.find("metadata.xml: missing metadata.xml"), std::string::npos) << msg;
  d.write("metadata.xml", kMeta);
  IngestParams p;
  p.aoi = std::array<double, 4>{50, 50, 60, 60};
  try {
    read_input(d.path.string(), p);
    ADD_FAILURE() << "expected UsageError";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("contains no face"), std::string::npos) << e.what();
  }
  p.aoi = std::array<double, 4>{5, 0, 1, 1};
  EXPECT_THROW(read_input(d.path.string(), p), UsageError);
}

TEST(Production, BadTileIsAnErrorNamingTheTile) {
  TempDir d;
  d.write("metadata.xml", kMeta);
  d.write("Data/Tile_+000_+000/Tile_+000_+000.obj", quad_obj(0));
  d.write("Data/Tile_+000_+001/Tile_+000_+001.obj", "v 0 0 0\nf 1 2 3\n");
  std::string msg = expect_input_error([&] { read_input(d.path.string()); });
  EXPECT_NE(msg.find("Tile_+000_+001.obj: line 2: vertex index 2 out of range"), std::string::npos) << msg;
}

TEST(Production, TileFolderSymlinkOutsideIsRefused) {
  TempDir d;
  d.write("outside/Tile_+009_+009.obj", quad_obj(0));
  d.write("prod/metadata.xml", kMeta);
  d.write("prod/Data/Tile_+000_+000/Tile_+000_+000.obj", quad_obj(0));
  fs::create_directory_symlink(d.path / "outside", d.path / "prod/Data/Tile_+009_+009");
  std::string msg = expect_input_error([&] { read_input((d.path / "prod").string()); });
  EXPECT_NE(msg.find("outside the production folder"), std::string::npos) << msg;
}

TEST(Obj, WriteReadRoundTrip) {
  TempDir d;
  d.write("a.mtl", "newmtl m0\nKd 1 1 1\n");
  TriangleSoup s = read_obj(d.write("a.obj", quad_obj(0.5, "a.mtl")), nullptr);
  s.positions[0] = {597400.125, 3447800.0625, 120.1};
  std::string out = (d.path / "out/model.obj").string();
  write_obj(out, s);
  TriangleSoup r = read_obj(out, nullptr);
  ASSERT_EQ(r.num_faces(), s.num_faces());
  ASSERT_EQ(r.num_vertices(), s.num_vertices());
  for (std::size_t i = 0; i < s.positions.size(); ++i) EXPECT_EQ(r.positions[i], s.positions[i]);
  ASSERT_EQ(r.corner_uvs.size(), s.corner_uvs.size());
  for (std::size_t i = 0; i < s.corner_uvs.size(); ++i) EXPECT_EQ(r.corner_uvs[i].u, s.corner_uvs[i].u);
  EXPECT_EQ(r.materials.size(), 1u);
  EXPECT_TRUE(fs::exists(d.path / "out/model.mtl"));
  // No temporary files are left behind.
  for (auto& e : fs::directory_iterator(d.path / "out"))
    EXPECT_EQ(e.path().filename().string().find(".owt-tmp"), std::string::npos);
}

TEST(Obj, NonConvexPolygonIsTriangulatedExactly) {
  // L-shaped hexagon of area 3 (a 2x2 square minus a 1x1 corner); a fan from corner 0 would
  // cover the missing corner.
  TriangleSoup s = parse_obj("v 0 0 0\nv 2 0 0\nv 2 1 0\nv 1 1 0\nv 1 2 0\nv 0 2 0\nf 1 2 3 4 5 6\n"
                             "v 0 0 5\nv 1 0 5\nv 1 1 5\nv 0 1 5\nf 7 8 9 10\n",
                             "l.obj", ".", nullptr);
  ASSERT_EQ(s.num_faces(), 6u);
  EXPECT_NEAR(s.area(), 3.0 + 1.0, 1e-12);
  for (std::size_t f = 0; f < s.num_faces(); ++f) {  // orientation kept (+z)
    Vec3 n = triangle_area_vector(s.corner(f, 0), s.corner(f, 1), s.corner(f, 2));
    EXPECT_GT(n.z, 0);
  }
}
