// 3MX reader: synthetic exports written here (OpenCTM through libopenctm, JSON headers by hand)
// with known triangles, bad-input cases, the real Map Ta Phut sample, and the OBJ production's
// tile-folder naming.
#include "io/threemx.hpp"
#include "test_support.hpp"

#include <owt/diagnose.hpp>
#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/io.hpp>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>
#include <openctm.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

namespace fs = std::filesystem;
using owt_test::TempDir;
using json = nlohmann::json;

namespace {

CTMuint CTMCALL append_bytes(const void* buf, CTMuint n, void* user) {
  static_cast<std::string*>(user)->append(static_cast<const char*>(buf), n);
  return n;
}

// An OpenCTM buffer of the mesh (RAW or MG1: both store floats losslessly).
std::string make_ctm(const std::vector<float>& xyz, const std::vector<CTMuint>& idx, const std::vector<float>& uv,
                     CTMenum method) {
  CTMcontext c = ctmNewContext(CTM_EXPORT);
  ctmCompressionMethod(c, method);
  ctmDefineMesh(c, xyz.data(), CTMuint(xyz.size() / 3), idx.data(), CTMuint(idx.size() / 3), nullptr);
  if (!uv.empty()) ctmAddUVMap(c, uv.data(), "Diffuse color", nullptr);
  std::string out;
  ctmSaveCustom(c, append_bytes, &out);
  EXPECT_EQ(ctmGetError(c), CTM_NONE);
  ctmFreeContext(c);
  return out;
}

void put32(std::string& s, uint32_t v) {
  for (int k = 0; k < 4; ++k) s.push_back(char((v >> (8 * k)) & 0xff));
}

// A .3mxb: magic, header size, JSON header, buffers in order.
std::string make_3mxb(const json& header, const std::vector<std::string>& buffers) {
  std::string h = header.dump();
  std::string out = "3MXBO";
  put32(out, uint32_t(h.size()));
  out += h;
  for (const std::string& b : buffers) out += b;
  return out;
}

json geometry(const std::string& id, std::size_t size, const std::string& texture = "") {
  json r = {{"type", "geometryBuffer"}, {"format", "ctm"}, {"id", id}, {"size", size}};
  if (!texture.empty()) r["texture"] = texture;
  return r;
}
json texture(const std::string& id, const std::string& format, std::size_t size) {
  return {{"type", "textureBuffer"}, {"format", format}, {"id", id}, {"size", size}};
}
json node(const std::string& id, const std::vector<std::string>& children, const std::vector<std::string>& resources) {
  return {{"id", id}, {"bbMin", {0, 0, 0}}, {"bbMax", {1, 1, 1}}, {"maxScreenDiameter", 100},
          {"children", children}, {"resources", resources}};
}

std::string layer_json(const std::string& root, const std::string& srs = "ENU:47.5,8.5") {
  json j = {{"3mxVersion", 1},
            {"name", "synthetic"},
            {"layers", {{{"type", "meshPyramid"}, {"id", "mesh0"}, {"SRS", srs}, {"SRSOrigin", {10, 20, 30}}, {"root", root}}}}};
  return j.dump();
}

std::string image_bytes(const std::string& ext, uint8_t red) {
  TempDir d;
  owt::Image img;
  img.width = img.height = 4;
  img.channels = 3;
  img.pixels.assign(48, red);
  owt::write_image(d.file("t" + ext), img);
  return owt_test::slurp(d.file("t" + ext));
}

// A triangle (3 corners, each x y z u v), comparable up to rotation of its corners.
using Corner = std::array<float, 5>;
using Triangle = std::array<Corner, 3>;
Triangle canonical(Triangle t) {
  std::size_t m = std::min_element(t.begin(), t.end()) - t.begin();
  std::rotate(t.begin(), t.begin() + m, t.end());
  return t;
}
std::vector<Triangle> triangles_of(const owt::TriangleSoup& s) {
  std::vector<Triangle> out;
  for (std::size_t f = 0; f < s.num_faces(); ++f) {
    Triangle t;
    for (int k = 0; k < 3; ++k) {
      owt::Vec3 p = s.corner(f, k);
      owt::Vec2f uv = s.has_uvs() ? s.corner_uvs[3 * f + k] : owt::Vec2f{0, 0};
      t[k] = {float(p.x), float(p.y), float(p.z), uv.u, uv.v};
    }
    out.push_back(canonical(t));
  }
  std::sort(out.begin(), out.end());
  return out;
}
std::vector<Triangle> triangles_of(const std::vector<float>& xyz, const std::vector<CTMuint>& idx,
                                   const std::vector<float>& uv) {
  std::vector<Triangle> out;
  for (std::size_t f = 0; f < idx.size() / 3; ++f) {
    Triangle t;
    for (int k = 0; k < 3; ++k) {
      CTMuint v = idx[3 * f + k];
      t[k] = {xyz[3 * v], xyz[3 * v + 1], xyz[3 * v + 2], uv.empty() ? 0.f : uv[2 * v], uv.empty() ? 0.f : uv[2 * v + 1]};
    }
    out.push_back(canonical(t));
  }
  return out;
}

// The synthetic export: Production.3mx -> Data/root.3mxb (a coarse node whose children are
// A/a.3mxb and the absent Missing/m.3mxb) -> A/a.3mxb (leaves leaf0 (MG1, JPEG), leaf1 (RAW,
// untextured), an empty leaf, and node mid with a coarse geometry and child b.3mxb) -> A/b.3mxb
// (leaf2, MG1, PNG). Only leaf0, leaf1 and leaf2 carry geometry that must be read.
struct Synthetic {
  std::vector<float> xyz0 = {0, 0, 0, 2, 0, 0, 2, 1.5f, 0, 0, 1.5f, 0.25f};
  std::vector<CTMuint> idx0 = {0, 1, 2, 0, 2, 3};
  std::vector<float> uv0 = {0, 0, 1, 0, 1, 1, 0, 1};
  std::vector<float> xyz1 = {-5.5f, 3, 1, -4.5f, 3, 1, -5, 4, 7.125f};
  std::vector<CTMuint> idx1 = {0, 1, 2};
  std::vector<float> xyz2 = {10, 10, 2, 11, 10, 2, 11, 11, 3, 10, 11, 3.5f, 10.5f, 10.5f, 4};
  std::vector<CTMuint> idx2 = {0, 1, 4, 2, 3, 4};
  std::vector<float> uv2 = {0.125f, 0.25f, 0.5f, 0.25f, 0.5f, 0.75f, 0.125f, 0.75f, 0.3f, 0.5f};
  std::string jpg = image_bytes(".jpg", 200), png = image_bytes(".png", 40);

  std::vector<Triangle> expected() const {
    std::vector<Triangle> t = triangles_of(xyz0, idx0, uv0), t1 = triangles_of(xyz1, idx1, {}),
                          t2 = triangles_of(xyz2, idx2, uv2);
    t.insert(t.end(), t1.begin(), t1.end());
    t.insert(t.end(), t2.begin(), t2.end());
    std::sort(t.begin(), t.end());
    return t;
  }

  void write(const TempDir& d, const std::string& dir = "Scene") const {
    const std::string coarse = make_ctm({0, 0, 100, 1, 0, 100, 0, 1, 100}, {0, 1, 2}, {}, CTM_METHOD_MG1);
    d.write(dir + "/Production.3mx", layer_json("Data/root.3mxb"));
    d.write(dir + "/metadata.xml", "<?xml version=\"1.0\"?>\n<ModelMetadata version=\"1\"></ModelMetadata>\n");
    d.write(dir + "/Data/root.3mxb",
            make_3mxb({{"version", 1},
                       {"nodes", {node("top", {"A/a.3mxb", "Missing/m.3mxb"}, {"g"})}},
                       {"resources", {geometry("g", coarse.size())}}},
                      {coarse}));
    const std::string g0 = make_ctm(xyz0, idx0, uv0, CTM_METHOD_MG1), g1 = make_ctm(xyz1, idx1, {}, CTM_METHOD_RAW);
    d.write(dir + "/Data/A/a.3mxb",
            make_3mxb({{"version", 1},
                       {"nodes",
                        {node("leaf0", {}, {"geometry0"}), node("leaf1", {}, {"geometry1"}), node("empty", {}, {}),
                         node("mid", {"b.3mxb"}, {"coarse"})}},
                       {"resources",
                        {texture("texture0", "jpg", jpg.size()), geometry("geometry0", g0.size(), "texture0"),
                         geometry("geometry1", g1.size()), geometry("coarse", coarse.size())}}},
                      {jpg, g0, g1, coarse}));
    const std::string g2 = make_ctm(xyz2, idx2, uv2, CTM_METHOD_MG1);
    d.write(dir + "/Data/A/b.3mxb",
            make_3mxb({{"version", 1},
                       {"nodes", {node("leaf2", {}, {"geometry0"})}},
                       {"resources", {texture("texture0", "png", png.size()), geometry("geometry0", g2.size(), "texture0")}}},
                      {png, g2}));
  }
};

std::string error_of(const std::string& path, const owt::IngestParams& p = {}) {
  try {
    owt::read_input(path, p);
  } catch (const owt::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

std::string error_of_bytes(const std::string& bytes) {
  try {
    std::vector<std::string> w;
    owt::threemx::NodeFile nf = owt::threemx::parse_3mxb(bytes, "x.3mxb");
    owt::threemx::read_leaves(nf, bytes, "x.3mxb", &w);
  } catch (const owt::InputError& e) {
    return e.what();
  }
  return "(no error)";
}

struct CmdResult {
  int code;
  std::string out;
};
CmdResult run(const std::string& cmd) {
  CmdResult r{0, {}};
  FILE* p = popen((cmd + " 2>/dev/null").c_str(), "r");
  if (!p) return {-1, {}};
  char buf[4096];
  std::size_t k;
  while ((k = fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, k);
  r.code = pclose(p);
  return r;
}

const std::string kSample = std::string(OWT_SHARED_DATA_DIR) + "/real-maptaphut-3mx/Scene";

}  // namespace

TEST(ThreeMx, ReadsOnlyTheLeavesWithExactGeometryAndTextures) {
  TempDir d;
  Synthetic s;
  s.write(d);
  owt::Ingested in = owt::read_input(d.file("Scene/Production.3mx"));
  EXPECT_EQ(in.kind, "3mx");
  EXPECT_EQ(in.georef.srs, "ENU:47.5,8.5");
  EXPECT_EQ(in.georef.origin.x, 10);
  EXPECT_EQ(in.georef.origin.z, 30);
  EXPECT_EQ(in.tiles, 4);  // leaf0, leaf1, the empty leaf, leaf2
  ASSERT_EQ(in.soup.num_faces(), 5u);
  EXPECT_EQ(in.soup.num_vertices(), 4u + 3u + 5u);
  EXPECT_EQ(triangles_of(in.soup), s.expected());
  for (const owt::Vec3& p : in.soup.positions) EXPECT_LT(p.z, 50) << "a coarse (non-leaf) geometry was read";

  // One warning, for the absent child, naming both files.
  ASSERT_EQ(in.warnings.size(), 1u) << in.warnings[0];
  EXPECT_NE(in.warnings[0].find("root.3mxb: node 'top'"), std::string::npos) << in.warnings[0];
  EXPECT_NE(in.warnings[0].find("Missing/m.3mxb, which is absent"), std::string::npos) << in.warnings[0];

  // Textures: the embedded bytes, unchanged, on the faces of their geometry; leaf1 untextured.
  ASSERT_EQ(in.soup.materials.size(), 2u);
  int jpg_faces = 0, png_faces = 0, untextured = 0;
  for (std::size_t f = 0; f < in.soup.num_faces(); ++f) {
    int32_t m = in.soup.material_of(f);
    if (m < 0) {
      ++untextured;
      EXPECT_EQ(in.soup.corner(f, 2).z, 7.125);
      continue;
    }
    const owt::Material& mat = in.soup.materials[m];
    ASSERT_TRUE(mat.texture_data);
    if (*mat.texture_data == s.jpg) ++jpg_faces;
    if (*mat.texture_data == s.png) ++png_faces;
    EXPECT_NE(mat.texture_path.find("#texture0"), std::string::npos);
  }
  EXPECT_EQ(jpg_faces, 2);
  EXPECT_EQ(png_faces, 2);
  EXPECT_EQ(untextured, 1);
  // The embedded PNG decodes (lazily, on demand) to the colour written.
  for (const owt::Material& m : in.soup.materials)
    if (*m.texture_data == s.png) {
      owt::Image img = owt::load_material_texture(m);
      EXPECT_EQ(img.width, 4);
      EXPECT_EQ(img.at(1, 1)[0], 40);
    }
}

TEST(ThreeMx, DispatchAndThreadsAndAoi) {
  TempDir d;
  Synthetic s;
  s.write(d);
  // The Scene folder (metadata.xml but no OBJ tiles) and its parent both reach the 3MX reader.
  for (const std::string& p : {d.file("Scene"), d.file("Scene/metadata.xml"), d.path.string()}) {
    owt::Ingested in = owt::read_input(p);
    EXPECT_EQ(in.kind, "3mx") << p;
    EXPECT_EQ(in.soup.num_faces(), 5u) << p;
  }
  owt::IngestParams one, two;
  one.threads = 1;
  two.threads = 2;
  owt::Ingested a = owt::read_3mx(d.file("Scene"), one), b = owt::read_3mx(d.file("Scene"), two);
  ASSERT_EQ(a.soup.num_vertices(), b.soup.num_vertices());
  for (std::size_t i = 0; i < a.soup.num_vertices(); ++i) EXPECT_EQ(a.soup.positions[i], b.soup.positions[i]);
  EXPECT_EQ(a.soup.triangles, b.soup.triangles);
  EXPECT_EQ(a.warnings, b.warnings);

  owt::IngestParams crop;
  crop.aoi = std::array<double, 4>{-1, -1, 5, 5};  // leaf0 only
  owt::Ingested c = owt::read_input(d.file("Scene"), crop);
  EXPECT_EQ(c.soup.num_faces(), 2u);
  EXPECT_EQ(c.faces_cropped, 3u);
  crop.aoi = std::array<double, 4>{100, 100, 101, 101};
  EXPECT_THROW(owt::read_input(d.file("Scene"), crop), owt::UsageError);
}

TEST(ThreeMx, BadContainersAreOneLineErrorsNamingTheFile) {
  Synthetic s;
  const std::string g = make_ctm(s.xyz1, s.idx1, {}, CTM_METHOD_RAW);
  const json header = {{"version", 1}, {"nodes", {node("n", {}, {"g"})}}, {"resources", {geometry("g", g.size())}}};
  const std::string good = make_3mxb(header, {g});
  EXPECT_EQ(error_of_bytes(good), "(no error)");

  EXPECT_NE(error_of_bytes(good.substr(0, 7)).find("x.3mxb: truncated"), std::string::npos);
  std::string bad = good;
  bad[3] = 'Z';
  EXPECT_NE(error_of_bytes(bad).find("x.3mxb: not a 3MXB file"), std::string::npos);
  bad = good;
  bad[8] = char(0x7f);  // header size past the end
  EXPECT_NE(error_of_bytes(bad).find("header size"), std::string::npos) << error_of_bytes(bad);
  EXPECT_NE(error_of_bytes(good.substr(0, good.size() - 1)).find("runs past the end"), std::string::npos);
  bad = good;
  bad[9] = 'x';  // JSON broken
  EXPECT_NE(error_of_bytes(bad).find("malformed JSON"), std::string::npos) << error_of_bytes(bad);
  json h2 = header;
  h2["nodes"][0]["resources"] = {"nope"};
  EXPECT_NE(error_of_bytes(make_3mxb(h2, {g})).find("unknown resource 'nope'"), std::string::npos);
  h2 = header;
  h2["resources"][0]["size"] = -4;
  EXPECT_NE(error_of_bytes(make_3mxb(h2, {g})).find("\"size\""), std::string::npos);
  h2 = header;
  h2["resources"][0]["texture"] = "t9";
  EXPECT_NE(error_of_bytes(make_3mxb(h2, {g})).find("unknown texture 't9'"), std::string::npos);

  // Geometry: NaN coordinate, out-of-range index (patched into a RAW buffer), truncated MG1,
  // and an MG1 header claiming far more vertices than its packed data can hold.
  const std::size_t indx = 36 + 4, vert = indx + 12 + 4;  // RAW: 36-byte header, INDX, VERT
  std::string nan = g;
  const uint32_t qnan = 0x7fc00000u;
  std::memcpy(&nan[vert], &qnan, 4);
  EXPECT_NE(error_of_bytes(make_3mxb(header, {nan})).find("geometry 'g': invalid mesh"), std::string::npos)
      << error_of_bytes(make_3mxb(header, {nan}));
  std::string oob = g;
  oob[indx + 4] = 99;
  EXPECT_NE(error_of_bytes(make_3mxb(header, {oob})).find("invalid mesh"), std::string::npos);
  const std::string mg1 = make_ctm(s.xyz0, s.idx0, s.uv0, CTM_METHOD_MG1);
  json h3 = {{"version", 1}, {"nodes", {node("n", {}, {"g"})}}, {"resources", {geometry("g", mg1.size() - 9)}}};
  EXPECT_NE(error_of_bytes(make_3mxb(h3, {mg1.substr(0, mg1.size() - 9)})).find("truncated"), std::string::npos);
  std::string huge = mg1;
  const uint32_t many = 50'000'000;
  std::memcpy(&huge[12], &many, 4);  // vertex count
  h3["resources"][0]["size"] = huge.size();
  EXPECT_NE(error_of_bytes(make_3mxb(h3, {huge})).find("corrupt counts"), std::string::npos)
      << error_of_bytes(make_3mxb(h3, {huge}));
  std::string garbage = mg1;
  for (std::size_t i = 60; i < garbage.size(); i += 3) garbage[i] = char(garbage[i] ^ 0x5a);
  EXPECT_NE(error_of_bytes(make_3mxb(h3, {garbage})).find("x.3mxb: node 'n' geometry 'g'"), std::string::npos);
}

TEST(ThreeMx, BadTreesAreRefusedOrWarned) {
  Synthetic s;
  const std::string g = make_ctm(s.xyz1, s.idx1, {}, CTM_METHOD_RAW);
  auto tree = [&](const TempDir& d, const std::vector<std::string>& children) {
    d.write("Scene/L.3mx", layer_json("Data/root.3mxb"));
    d.write("Scene/Data/root.3mxb",
            make_3mxb({{"version", 1}, {"nodes", {node("top", children, {})}}, {"resources", json::array()}}, {}));
    d.write("Scene/Data/leaf.3mxb",
              make_3mxb({{"version", 1}, {"nodes", {node("n", {}, {"g"})}}, {"resources", {geometry("g", g.size())}}}, {g}));
  };
  {  // a child path escaping the export folder
    TempDir d;
    tree(d, {"leaf.3mxb", "../../outside.3mxb"});
    d.write("outside.3mxb", owt_test::slurp(d.file("Scene/Data/leaf.3mxb")));
    std::string e = error_of(d.file("Scene"));
    EXPECT_NE(e.find("root.3mxb: node 'top': child '../../outside.3mxb' lies outside the export folder"), std::string::npos) << e;
  }
  {  // a symlink loop
    TempDir d;
    tree(d, {"leaf.3mxb", "loop.3mxb"});
    fs::create_symlink("loop.3mxb", d.path / "Scene/Data/loop.3mxb");
    std::string e = error_of(d.file("Scene"));
    EXPECT_NE(e.find("loop.3mxb: cannot open"), std::string::npos) << e;
    EXPECT_EQ(e.find('\n'), std::string::npos);
  }
  {  // a node naming its own file, and the same child twice: read once, warned, no hang
    TempDir d;
    tree(d, {"leaf.3mxb", "leaf.3mxb", "root.3mxb"});
    owt::Ingested in = owt::read_input(d.file("Scene"));
    EXPECT_EQ(in.soup.num_faces(), 1u);
    EXPECT_EQ(in.warnings.size(), 2u);
  }
  {  // a corrupt leaf file is an error naming it
    TempDir d;
    tree(d, {"leaf.3mxb"});
    std::string bytes = owt_test::slurp(d.file("Scene/Data/leaf.3mxb"));
    d.write("Scene/Data/leaf.3mxb", bytes.substr(0, bytes.size() - 5));
    std::string e = error_of(d.file("Scene"));
    EXPECT_NE(e.find("Data/leaf.3mxb: resource 'g'"), std::string::npos) << e;
  }
  {  // layer problems: bad JSON, missing root, root outside, unsupported SRS (a warning)
    TempDir d;
    tree(d, {"leaf.3mxb"});
    d.write("Scene/L.3mx", "{\"layers\": [");
    EXPECT_NE(error_of(d.file("Scene/L.3mx")).find("L.3mx: malformed 3MX layer JSON"), std::string::npos);
    d.write("Scene/L.3mx", layer_json("Data/nothere.3mxb"));
    EXPECT_NE(error_of(d.file("Scene")).find("nothere.3mxb: root node file named by"), std::string::npos);
    d.write("Scene/L.3mx", layer_json("../x.3mxb"));
    EXPECT_NE(error_of(d.file("Scene")).find("outside the export folder"), std::string::npos);
    d.write("Scene/L.3mx", layer_json("Data/root.3mxb", "EPSG:2056"));
    owt::Ingested in = owt::read_input(d.file("Scene"));
    EXPECT_TRUE(in.georef.srs.empty());
    ASSERT_EQ(in.warnings.size(), 1u);
    EXPECT_NE(in.warnings[0].find("georeference unknown"), std::string::npos) << in.warnings[0];
  }
}

// scripts/independent_info.py (Python's lzma module, written separately) against `owtbuild info`
// on the synthetic export and, when present, the real sample.
TEST(ThreeMx, InfoAgreesWithIndependentCounter) {
  if (std::system("/usr/bin/python3 -c 'import numpy, lzma' 2>/dev/null") != 0) GTEST_SKIP() << "python3 with numpy absent";
  TempDir d;
  Synthetic s;
  s.write(d);
  std::vector<std::string> inputs = {d.file("Scene")};
  if (fs::exists(kSample)) inputs.push_back(kSample);
  const std::string script = std::string(OWT_DATA_DIR) + "/../scripts/independent_info.py";
  for (const std::string& in : inputs) {
    CmdResult ours = run(std::string(OWT_BINARY) + " info --json --no-self-intersections " + in);
    ASSERT_EQ(ours.code, 0) << in;
    CmdResult theirs = run("/usr/bin/python3 " + script + " " + in);
    ASSERT_EQ(theirs.code, 0) << in;
    json a = json::parse(ours.out), b = json::parse(theirs.out);
    for (const char* key : {"vertices", "faces", "boundary_edges", "nonmanifold_edges", "inconsistent_edges",
                            "degenerate_faces", "duplicate_faces", "components", "largest_component_faces",
                            "unreferenced_vertices"})
      EXPECT_EQ(a[key], b[key]) << in << ": " << key;
    EXPECT_NEAR(a["area_m2"].get<double>(), b["area_m2"].get<double>(), 1e-6 * b["area_m2"].get<double>()) << in;
  }
}

TEST(ThreeMx, RealMapTaPhutSample) {
  if (!fs::exists(kSample)) GTEST_SKIP() << kSample << " absent";
  auto t0 = std::chrono::steady_clock::now();
  owt::Ingested in = owt::read_input(kSample);
  double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[ingest] real-maptaphut-3mx: %zu faces, %zu vertices in %.2f s\n", in.soup.num_faces(),
              in.soup.num_vertices(), secs);
  EXPECT_EQ(in.kind, "3mx");
  EXPECT_EQ(in.soup.num_faces(), 773224u);
  EXPECT_EQ(in.soup.num_vertices(), 529859u);
  EXPECT_EQ(in.tiles, 190);
  EXPECT_EQ(in.georef.srs, "ENU:12.71194,101.12869");
  ASSERT_EQ(in.warnings.size(), 3u);  // Tile_1, Tile_2, Tile_4 named by the root but absent
  for (const char* t : {"Tile_1", "Tile_2", "Tile_4"}) {
    bool found = false;
    for (const std::string& w : in.warnings) found |= w.find(std::string(t) + ".3mxb, which is absent") != std::string::npos;
    EXPECT_TRUE(found) << t;
  }
  owt::Box3 b = in.soup.bbox();
  EXPECT_NEAR(b.max.x - b.min.x, 290, 15);
  EXPECT_NEAR(b.max.y - b.min.y, 325, 15);
  EXPECT_GT(b.max.z - b.min.z, 10);
  EXPECT_LT(b.max.z - b.min.z, 60);
  EXPECT_TRUE(in.soup.has_uvs());
  std::size_t textured = 0;
  for (std::size_t f = 0; f < in.soup.num_faces(); ++f) textured += in.soup.material_of(f) >= 0;
  EXPECT_EQ(textured, in.soup.num_faces());
  for (const owt::Material& m : in.soup.materials) {
    ASSERT_TRUE(m.texture_data);
    EXPECT_EQ(static_cast<unsigned char>((*m.texture_data)[0]), 0xFF);
  }
}

// OBJ productions: 3MX-style tile folder names are tiles; an absurd level number is an error.
TEST(ProductionNaming, ThreeMxStyleTileFoldersAndAbsurdLevels) {
  TempDir d;
  const std::string meta = "<?xml version=\"1.0\"?><ModelMetadata version=\"1\"><SRS>ENU:47,8</SRS></ModelMetadata>";
  d.write("prod/metadata.xml", meta);
  d.write("prod/Data/Tile_p002_p001/Tile_p002_p001_L20_0.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
  d.write("prod/Data/Tile_p002_p001/Tile_p002_p001_L19_0.obj", "v 0 0 5\nv 1 0 5\nv 0 1 5\nf 1 2 3\n");
  d.write("prod/Data/Tile_m002_p001/Tile_m002_p001_L20_0.obj", "v 5 0 0\nv 6 0 0\nv 5 1 0\nf 1 2 3\n");
  d.write("prod/Data/Tile_+002_+001/Tile_+002_+001_L20_0.obj", "v 9 0 0\nv 9 1 0\nv 8 1 0\nf 1 2 3\n");
  owt::Ingested in = owt::read_input(d.file("prod"));
  EXPECT_EQ(in.kind, "production");
  EXPECT_EQ(in.tiles, 3);
  EXPECT_EQ(in.soup.num_faces(), 3u);
  EXPECT_EQ(in.soup.bbox().max.z, 0);  // the coarser _L19 file is not read

  d.write("prod/Data/Tile_m002_p001/Tile_m002_p001_L12345678901234567890123_0.obj", "v 0 0 0\n");
  std::string e = error_of(d.file("prod"));
  EXPECT_NE(e.find("Tile_m002_p001_L12345678901234567890123_0.obj: level of detail"), std::string::npos) << e;
  EXPECT_EQ(e.find('\n'), std::string::npos);
}
