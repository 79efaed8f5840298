// Tests of the texture module: packing, LSCM, charts, bake against a procedural true colour,
// scalar vs packet paths, multi-page atlases, the Helsinki real texture, the plane atlas.
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/image.hpp>
#include <owt/texture.hpp>

#include "texture/texture_internal.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>

namespace fs = std::filesystem;
using namespace owt;

namespace {

/// The known true colour of the generated scene (smooth, periods 0.6-0.9 m).
std::array<float, 3> true_colour(const Vec3& p) {
  const double k = 2 * M_PI;
  return {float(0.5 + 0.4 * std::sin(k * p.x / 0.7) * std::cos(k * p.y / 0.9)),
          float(0.5 + 0.4 * std::sin(k * (p.z + 0.5 * p.x) / 0.8)),
          float(0.5 + 0.3 * std::cos(k * (p.y - p.z) / 0.6))};
}

struct Quad {
  Vec3 o, e1, e2;  // corners o, o+e1, o+e1+e2, o+e2 (counter-clockwise seen from outside)
  int cls = 1;     // 0 ground, 1 building
};

/// Ground 12 x 10 m and a 4 x 3 x 3 m box standing on it.
std::vector<Quad> scene_quads() {
  std::vector<Quad> q;
  q.push_back({{-6, -5, 0}, {12, 0, 0}, {0, 10, 0}, 0});
  const double X0 = -2, X1 = 2, Y0 = -1.5, Y1 = 1.5, Z = 3;
  q.push_back({{X0, Y0, 0}, {X1 - X0, 0, 0}, {0, 0, Z}});   // south, normal -y
  q.push_back({{X1, Y0, 0}, {0, Y1 - Y0, 0}, {0, 0, Z}});   // east, +x
  q.push_back({{X1, Y1, 0}, {X0 - X1, 0, 0}, {0, 0, Z}});   // north, +y
  q.push_back({{X0, Y1, 0}, {0, Y0 - Y1, 0}, {0, 0, Z}});   // west, -x
  q.push_back({{X0, Y0, Z}, {X1 - X0, 0, 0}, {0, Y1 - Y0, 0}});  // roof, +z
  return q;
}

/// Source: two triangles per quad with UVs into one atlas rendered from true_colour at `texel`
/// (ground colour replaced by pure green when `green_ground`).
TriangleSoup make_source(double texel, bool green_ground, std::vector<Image>& textures) {
  auto quads = scene_quads();
  // Shelf layout of the quads' rectangles (1 texel padding, rendered beyond the quad too).
  std::vector<std::array<int, 4>> rect;  // x, y, w, h
  int x = 0, y = 0, shelf = 0, W = 0;
  const int maxw = 1024;
  for (auto& q : quads) {
    int w = int(std::ceil(norm(q.e1) / texel)) + 2, h = int(std::ceil(norm(q.e2) / texel)) + 2;
    if (x + w > maxw) x = 0, y += shelf, shelf = 0;
    rect.push_back({x, y, w, h});
    x += w;
    shelf = std::max(shelf, h);
    W = std::max(W, x);
  }
  int H = y + shelf;
  Image img;
  img.width = W;
  img.height = H;
  img.channels = 3;
  img.pixels.assign(std::size_t(W) * H * 3, 0);
  TriangleSoup s;
  for (std::size_t i = 0; i < quads.size(); ++i) {
    const Quad& q = quads[i];
    const auto& r = rect[i];
    Vec3 u = normalized(q.e1), v = normalized(q.e2);
    for (int py = 0; py < r[3]; ++py)
      for (int px = 0; px < r[2]; ++px) {
        Vec3 p = q.o + u * ((px - 0.5) * texel) + v * ((r[3] - 1 - py - 0.5) * texel);
        auto c = (green_ground && q.cls == 0) ? std::array<float, 3>{0, 1, 0} : true_colour(p);
        uint8_t* d = img.at(r[0] + px, r[1] + py);
        for (int k = 0; k < 3; ++k) d[k] = uint8_t(std::lround(std::clamp(c[k], 0.f, 1.f) * 255));
      }
    uint32_t b = uint32_t(s.positions.size());
    Vec3 c[4] = {q.o, q.o + q.e1, q.o + q.e1 + q.e2, q.o + q.e2};
    for (auto& p : c) s.positions.push_back(p);
    auto uv = [&](double a, double bb) {  // a, bb in metres along e1, e2
      double X = r[0] + 1 + a / texel, Y = r[1] + r[3] - 1 - bb / texel;
      return Vec2f{float(X / W), float(1.0 - Y / H)};
    };
    Vec2f t[4] = {uv(0, 0), uv(norm(q.e1), 0), uv(norm(q.e1), norm(q.e2)), uv(0, norm(q.e2))};
    s.triangles.push_back({b, b + 1, b + 2});
    s.triangles.push_back({b, b + 2, b + 3});
    for (int k : {0, 1, 2, 0, 2, 3}) s.corner_uvs.push_back(t[k]);
    s.face_material.push_back(0);
    s.face_material.push_back(0);
  }
  Material m;
  m.name = "src";
  // Also written as a PNG, for the functions that decode the source textures themselves.
  fs::path png = fs::temp_directory_path() /
                 ("owt_test_texture_src_" + std::to_string(int(texel * 1000)) + (green_ground ? "g" : "") + ".png");
  write_image(png.string(), img);
  m.texture_path = png.string();
  s.materials.push_back(m);
  textures.assign(1, img);
  return s;
}

/// Destination: every quad as an n x m grid of triangles (shared vertices), with class and
/// segment (quad index) per face.
TriangleSoup make_destination(double cell, std::vector<int32_t>* cls, std::vector<int32_t>* seg) {
  TriangleSoup d;
  auto quads = scene_quads();
  for (std::size_t i = 0; i < quads.size(); ++i) {
    const Quad& q = quads[i];
    int n = std::max(1, int(std::ceil(norm(q.e1) / cell))), m = std::max(1, int(std::ceil(norm(q.e2) / cell)));
    uint32_t b = uint32_t(d.positions.size());
    for (int j = 0; j <= m; ++j)
      for (int k = 0; k <= n; ++k) d.positions.push_back(q.o + q.e1 * (double(k) / n) + q.e2 * (double(j) / m));
    for (int j = 0; j < m; ++j)
      for (int k = 0; k < n; ++k) {
        uint32_t a = b + uint32_t(j * (n + 1) + k), c = a + 1, e = a + uint32_t(n + 1), f = e + 1;
        bool diag = (j + k) % 2;
        if (diag) {
          d.triangles.push_back({a, c, f});
          d.triangles.push_back({a, f, e});
        } else {
          d.triangles.push_back({a, c, e});
          d.triangles.push_back({c, f, e});
        }
        for (int t = 0; t < 2; ++t) {
          if (cls) cls->push_back(q.cls);
          if (seg) seg->push_back(q.cls == 0 ? -1 : int32_t(i));
        }
      }
  }
  return d;
}

std::function<std::array<float, 3>(const Vec3&, std::size_t)> truth_fn() {
  return [](const Vec3& p, std::size_t) { return true_colour(p); };
}

}  // namespace

TEST(TexturePack, NoOverlapAndSeveralPages) {
  std::vector<std::array<int, 2>> sizes;
  for (int i = 0; i < 300; ++i) sizes.push_back({7 + (i * 37) % 60, 5 + (i * 53) % 90});
  sizes.push_back({250, 20});  // needs no rotation
  sizes.push_back({20, 255});
  sizes.push_back({300, 10});  // larger than the page: refused
  std::vector<std::array<int, 2>> used;
  auto r = tex::pack_rectangles(sizes, 256, &used);
  EXPECT_EQ(r.back().page, -1);
  EXPECT_GE(used.size(), 2u);  // ~ 650k texels of rectangles cannot fit one 256² page
  for (std::size_t i = 0; i + 1 < sizes.size(); ++i) {
    ASSERT_GE(r[i].page, 0) << i;
    int w = r[i].rotated ? sizes[i][1] : sizes[i][0], h = r[i].rotated ? sizes[i][0] : sizes[i][1];
    EXPECT_GE(r[i].x, 0);
    EXPECT_GE(r[i].y, 0);
    EXPECT_LE(r[i].x + w, 256);
    EXPECT_LE(r[i].y + h, 256);
    for (std::size_t j = 0; j < i; ++j) {
      if (r[j].page != r[i].page) continue;
      int w2 = r[j].rotated ? sizes[j][1] : sizes[j][0], h2 = r[j].rotated ? sizes[j][0] : sizes[j][1];
      bool disjoint = r[i].x + w <= r[j].x || r[j].x + w2 <= r[i].x || r[i].y + h <= r[j].y || r[j].y + h2 <= r[i].y;
      ASSERT_TRUE(disjoint) << i << " overlaps " << j;
    }
  }
}

TEST(TextureLSCM, IsometricOnAPlaneAndNoFlipsOnAFold) {
  // A 1 x 1 m grid folded by 30 degrees along x = 0.5.
  TriangleSoup s;
  const int n = 10;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double x = double(i) / n, y = double(j) / n;
      double z = x > 0.5 ? (x - 0.5) * std::tan(30 * M_PI / 180) : 0.0;
      s.positions.push_back({x, y, z});
    }
  std::vector<uint32_t> faces;
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      uint32_t a = uint32_t(j * (n + 1) + i);
      s.triangles.push_back({a, a + 1, a + uint32_t(n + 2)});
      s.triangles.push_back({a, a + uint32_t(n + 2), a + uint32_t(n + 1)});
    }
  for (uint32_t f = 0; f < s.num_faces(); ++f) faces.push_back(f);
  std::vector<uint32_t> weld(s.num_vertices());
  for (uint32_t i = 0; i < weld.size(); ++i) weld[i] = i;
  auto uv = tex::lscm_chart(s, weld, faces);
  ASSERT_EQ(uv.size(), 3 * faces.size());
  double a3 = 0, auv = 0;
  int flipped = 0;
  for (std::size_t f = 0; f < faces.size(); ++f) {
    const auto &A = uv[3 * f], &B = uv[3 * f + 1], &C = uv[3 * f + 2];
    double ar = 0.5 * ((B[0] - A[0]) * (C[1] - A[1]) - (C[0] - A[0]) * (B[1] - A[1]));
    auv += ar;
    a3 += triangle_area(s.corner(f, 0), s.corner(f, 1), s.corner(f, 2));
    if (ar <= 0) ++flipped;
  }
  EXPECT_EQ(flipped, 0);
  // The pins sit at plane-projected positions, so the map is a similarity: the area ratio is
  // the square of the pins' foreshortening (cos 15° for a 30° fold split in the mean plane).
  EXPECT_NEAR(auv / a3, std::pow(std::cos(15 * M_PI / 180), 2), 0.03);
  // A fold is developable: LSCM unfolds it isometrically up to that scale.
  const double scale = std::sqrt(a3 / auv);
  double max_edge_err = 0;
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      double l3 = norm(s.corner(f, (k + 1) % 3) - s.corner(f, k));
      double lu = std::hypot(uv[3 * f + (k + 1) % 3][0] - uv[3 * f + k][0], uv[3 * f + (k + 1) % 3][1] - uv[3 * f + k][1]);
      max_edge_err = std::max(max_edge_err, std::fabs(scale * lu / l3 - 1));
    }
  EXPECT_LT(max_edge_err, 0.01);
}

TEST(TextureCharts, BoxSidesAreSeparateCharts) {
  std::vector<int32_t> cls;
  TriangleSoup d = make_destination(0.5, &cls, nullptr);
  auto chart = make_charts(d);
  ASSERT_EQ(chart.size(), d.num_faces());
  // Every chart lies on one quad (normals 90° apart), and there are at least 6 charts.
  std::set<int32_t> ids(chart.begin(), chart.end());
  EXPECT_GE(ids.size(), 6u);
  std::vector<Vec3> nrm(ids.size() + 1);
  for (std::size_t f = 0; f < d.num_faces(); ++f) {
    Vec3 n = normalized(triangle_area_vector(d.corner(f, 0), d.corner(f, 1), d.corner(f, 2)));
    Vec3& ref = nrm[std::size_t(chart[f])];
    if (norm(ref) == 0) ref = n;
    EXPECT_GT(dot(ref, n), 0.99) << "chart " << chart[f] << " mixes faces of different sides";
  }
}

TEST(TextureBake, ProceduralSceneMeetsPsnrAndCoverage) {
  std::vector<Image> src_tex;
  TriangleSoup src = make_source(0.01, false, src_tex);
  TriangleSoup dst = make_destination(0.37, nullptr, nullptr);  // re-triangulated copy
  TextureParams p;
  p.texel_size = 0.02;
  std::vector<std::array<int, 2>> sizes;
  std::size_t charts = 0;
  TriangleSoup uv = make_atlas_uvs(dst, p, nullptr, &sizes, &charts);
  ASSERT_EQ(uv.corner_uvs.size(), 3 * dst.num_faces());
  for (auto& t : uv.corner_uvs) {
    EXPECT_GE(t.u, 0.f);
    EXPECT_LE(t.u, 1.f);
    EXPECT_GE(t.v, 0.f);
    EXPECT_LE(t.v, 1.f);
  }
  // Texel size: UV area in texels ~ 3D area / texel².
  double texels = 0;
  for (std::size_t f = 0; f < uv.num_faces(); ++f) {
    const Vec2f* t = &uv.corner_uvs[3 * f];
    auto& ps = sizes[std::size_t(uv.face_material[f])];
    texels += 0.5 * std::fabs(((t[1].u - t[0].u) * (t[2].v - t[0].v) - (t[2].u - t[0].u) * (t[1].v - t[0].v))) *
              ps[0] * ps[1];
  }
  EXPECT_NEAR(texels / (dst.area() / (0.02 * 0.02)), 1.0, 0.05);
  BakeStats st;
  const Source source(src, src_tex);
  auto pages = bake(uv, sizes, source, p, &st);
  EXPECT_GE(st.coverage(), 0.99);
  TextureScore sc = texture_score(uv, pages, truth_fn(), 20000, 7);
  EXPECT_GE(sc.coverage, 0.99);
  EXPECT_GE(sc.psnr, 30.0) << "mae " << sc.mae;
  // The scalar single-ray path gives the same image as the packets.
  TextureParams ps = p;
  ps.packets = false;
  ps.threads = 1;
  auto pages1 = bake(uv, sizes, source, ps, nullptr);
  ASSERT_EQ(pages1.size(), pages.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < pages.size(); ++i)
    for (std::size_t k = 0; k < pages[i].pixels.size(); ++k) differ += pages[i].pixels[k] != pages1[i].pixels[k];
  EXPECT_LE(differ, pages[0].pixels.size() / 10000);
}

TEST(TextureBake, OffsetSurfaceAndSeveralPages) {
  std::vector<Image> src_tex;
  TriangleSoup src = make_source(0.02, false, src_tex);
  TriangleSoup dst = make_destination(0.5, nullptr, nullptr);
  // Move the copy 6 cm off the source along each face normal's axis (outwards for walls/roof,
  // i.e. rays must search both ways): shift the whole copy by (0.06, -0.06, 0.06).
  for (auto& q : dst.positions) q += Vec3{0.06, -0.06, 0.06};
  TextureParams p;
  p.texel_size = 0.03;
  p.page_size = 256;
  p.ray_distance = 0.2;
  TexturedMesh tm = retexture(dst, Source(src), p);
  EXPECT_GE(tm.pages.size(), 3u);  // ~ 200 m² / 0.03² = 220k texels > one 256² page
  EXPECT_EQ(tm.soup.materials.size(), tm.pages.size());
  for (auto& im : tm.pages) {
    EXPECT_LE(im.width, 256);
    EXPECT_LE(im.height, 256);
  }
  EXPECT_GE(tm.bake.coverage(), 0.97);  // texels over the box's edge overhang find nothing
  // Colour compared with the truth at the source point the normal ray reaches (the shift's
  // normal component undone).
  const TriangleSoup& ts = tm.soup;
  auto truth = [&ts](const Vec3& q, std::size_t f) {
    Vec3 n = normalized(triangle_area_vector(ts.corner(f, 0), ts.corner(f, 1), ts.corner(f, 2)));
    return true_colour(q - n * dot(n, Vec3{0.06, -0.06, 0.06}));
  };
  TextureScore sc = texture_score(tm.soup, tm.pages, truth, 20000, 3);
  EXPECT_GE(sc.psnr, 25.0) << "coverage " << sc.coverage;
  fs::path dir = fs::temp_directory_path() / "owt_test_texture_pages";
  fs::remove_all(dir);
  write_textured_mesh(tm, dir.string(), "textured");
  EXPECT_TRUE(fs::exists(dir / "textured.obj"));
  EXPECT_TRUE(fs::exists(dir / "textured.glb"));
  EXPECT_TRUE(fs::exists(dir / "textured_atlas0.png"));
  std::vector<std::string> warn;
  TriangleSoup back = read_obj((dir / "textured.obj").string(), &warn);
  ASSERT_EQ(back.num_faces(), tm.soup.num_faces());
  auto back_tex = load_textures(back);
  const TriangleSoup& bs = back;
  auto truth_back = [&bs](const Vec3& q, std::size_t f) {
    Vec3 n = normalized(triangle_area_vector(bs.corner(f, 0), bs.corner(f, 1), bs.corner(f, 2)));
    return true_colour(q - n * dot(n, Vec3{0.06, -0.06, 0.06}));
  };
  TextureScore sb = texture_score(back, back_tex, truth_back, 5000, 3);
  EXPECT_NEAR(sb.psnr, sc.psnr, 1.5);
  fs::remove_all(dir);
}

TEST(TextureBake, RejectsBadInput) {
  std::vector<Image> src_tex;
  TriangleSoup src = make_source(0.05, false, src_tex);
  TriangleSoup dst = make_destination(1.0, nullptr, nullptr);
  TextureParams p;
  p.texel_size = 0;
  const Source source(src, src_tex);
  EXPECT_THROW(retexture(dst, source, p), UsageError);
  EXPECT_THROW(retexture(TriangleSoup{}, source, TextureParams{}), UsageError);
  EXPECT_THROW(bake(dst, {{64, 64}}, source), UsageError);  // no UVs
  EXPECT_THROW(Source(src, std::vector<Image>{}), UsageError);  // textures do not match materials
  std::vector<int32_t> short_seg(3, 0);
  EXPECT_THROW(make_charts(dst, TextureParams{}, &short_seg), UsageError);
}

TEST(TexturePlanes, WallsAndRoofNeverGround) {
  std::vector<Image> src_tex;
  TriangleSoup src = make_source(0.02, true, src_tex);  // ground pure green in the source
  std::vector<int32_t> cls, seg;
  TriangleSoup dst = make_destination(0.5, &cls, &seg);
  // Put the ground faces in a segment too: they must still never be rendered.
  for (std::size_t f = 0; f < seg.size(); ++f)
    if (cls[f] == 0) seg[f] = 99;
  PlaneAtlasParams pp;
  auto planes = major_planes(dst, cls, seg, nullptr, pp);
  ASSERT_EQ(planes.size(), 5u);
  int roofs = 0, walls = 0;
  for (auto& p : planes) {
    roofs += p.type == owt::PlaneType::roof;
    walls += p.type == owt::PlaneType::wall;
    EXPECT_NE(p.id, 99);
  }
  EXPECT_EQ(roofs, 1);
  EXPECT_EQ(walls, 4);
  // Even when a plane lists ground faces, they are not rendered.
  planes[0].faces.push_back(0);
  ASSERT_EQ(cls[0], 0);
  PlaneAtlas at = render_plane_atlas(dst, cls, planes, Source(src, src_tex), pp);
  ASSERT_EQ(at.planes.size(), 5u);
  ASSERT_EQ(at.image.channels, 4);
  std::size_t opaque = 0, green = 0;
  for (int y = 0; y < at.image.height; ++y)
    for (int x = 0; x < at.image.width; ++x) {
      const uint8_t* px = at.image.at(x, y);
      if (px[3] == 0) continue;
      ++opaque;
      // Pure ground green (0,255,0) and its bilinear blends; the true colour never has g > 0.9.
      if (px[1] > 235 && px[0] < 40 && px[2] < 40) ++green;
    }
  EXPECT_EQ(green, 0u);
  double area = 2 * (4 + 3) * 3 + 12;  // walls + roof, m²
  EXPECT_NEAR(double(opaque) * 0.02 * 0.02 / area, 1.0, 0.05);
  // Texel centres map back onto the planes and carry the true colour.
  double se = 0;
  std::size_t n = 0;
  for (auto& e : at.planes) {
    Vec3 O{e.origin[0], e.origin[1], e.origin[2]}, U{e.u[0], e.u[1], e.u[2]}, V{e.v[0], e.v[1], e.v[2]};
    for (int y = e.y; y < e.y + e.h; y += 7)
      for (int x = e.x; x < e.x + e.w; x += 7) {
        const uint8_t* px = at.image.at(x, y);
        if (px[3] == 0) continue;
        Vec3 q = O + U * ((x - e.x + 0.5) * 0.02) + V * ((y - e.y + 0.5) * 0.02);
        EXPECT_NEAR(dot(q, Vec3{e.plane.plane[0], e.plane.plane[1], e.plane.plane[2]}) + e.plane.plane[3], 0, 1e-6);
        auto c = true_colour(q);
        for (int k = 0; k < 3; ++k) se += std::pow(px[k] - 255.0 * c[k], 2);
        n += 3;
      }
  }
  ASSERT_GT(n, 0u);
  EXPECT_GE(10 * std::log10(255.0 * 255.0 / (se / double(n))), 30.0);
  auto j = nlohmann::json::parse(plane_atlas_json(at));
  EXPECT_EQ(j["planes"].size(), 5u);
  EXPECT_EQ(j["planes"][0]["rect"].size(), 4u);
}

TEST(TextureHelsinki, BakedColoursMatchTheSourceTexture) {
  std::string path = std::string(OWT_SHARED_DATA_DIR) + "/helsinki-sum-cc/tiny_test_c.ply";
  if (!fs::exists(path)) GTEST_SKIP() << "no " << path;
  std::vector<std::string> warn;
  PlyMesh ply = read_ply(path, &warn);
  const TriangleSoup& src = ply.soup;
  ASSERT_TRUE(src.has_uvs());
  auto src_tex = load_textures(src);
  ASSERT_FALSE(src_tex.empty());
  ASSERT_FALSE(src_tex[0].empty());
  // The source itself, re-parameterised (no UVs) and baked from the source.
  TriangleSoup dst;
  dst.positions = src.positions;
  dst.triangles = src.triangles;
  TextureParams p;
  p.texel_size = 0.03;
  p.page_size = 2048;
  TexturedMesh tm = retexture(dst, Source(src), p);
  EXPECT_GE(tm.bake.coverage(), 0.98);
  // Compare colours at area-uniform points of the surface: source vs baked.
  std::size_t faces = src.num_faces();
  std::vector<double> cum(faces);
  double tot = 0;
  for (std::size_t f = 0; f < faces; ++f) cum[f] = tot += triangle_area(src.corner(f, 0), src.corner(f, 1), src.corner(f, 2));
  uint64_t s = 12345;
  auto rnd = [&] {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return double(s >> 11) / double(1ull << 53);
  };
  double se = 0, ae = 0;
  std::size_t n = 0;
  for (int i = 0; i < 20000; ++i) {
    std::size_t f = std::size_t(std::lower_bound(cum.begin(), cum.end(), rnd() * tot) - cum.begin());
    if (f >= faces) f = faces - 1;
    double r1 = std::sqrt(rnd()), r2 = rnd();
    std::array<double, 3> b{1 - r1, r1 * (1 - r2), r1 * r2};
    auto a = sample_texture(src, src_tex, f, b);
    auto c = sample_texture(tm.soup, tm.pages, f, b);
    for (int k = 0; k < 3; ++k) {
      double d = 255.0 * (a[k] - c[k]);
      se += d * d;
      ae += std::fabs(d);
    }
    n += 3;
  }
  double psnr = 10 * std::log10(255.0 * 255.0 / (se / double(n)));
  std::printf("helsinki: %zu charts, %zu pages, coverage %.4f, PSNR %.2f dB, MAE %.2f\n", tm.charts, tm.pages.size(),
              tm.bake.coverage(), psnr, ae / double(n));
  EXPECT_GE(psnr, 25.0);
  EXPECT_LE(ae / double(n), 6.0);
}

namespace {

/// A w x h m grid in the plane z = 0.3 x + 0.2 y (tilted), cells of `cell` metres, vertices
/// displaced along z by a deterministic pseudo-random `noise` (metres; 0 = planar).
TriangleSoup tilted_grid(double w, double h, double cell, double noise) {
  TriangleSoup s;
  const int nx = int(std::lround(w / cell)), ny = int(std::lround(h / cell));
  uint64_t state = 12345;
  auto rnd = [&state] {  // in [-1, 1]
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(state >> 11) / double(1ull << 53) * 2.0 - 1.0;
  };
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      double x = i * cell, y = j * cell;
      s.positions.push_back({x, y, 0.3 * x + 0.2 * y + noise * rnd()});
    }
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      uint32_t a = uint32_t(j * (nx + 1) + i), b = a + 1, c = a + uint32_t(nx + 1), d = c + 1;
      s.triangles.push_back({a, b, d});
      s.triangles.push_back({a, d, c});
    }
  return s;
}

}  // namespace

TEST(TextureLSCM, PlaneProjectionIsIsometricAndEqualsLscmUpToSimilarityOnAPlanarChart) {
  TriangleSoup s = tilted_grid(2.0, 1.5, 0.1, 0.0);
  std::vector<uint32_t> faces(s.num_faces());
  for (uint32_t f = 0; f < faces.size(); ++f) faces[f] = f;
  std::vector<uint32_t> weld(s.num_vertices());
  for (uint32_t i = 0; i < weld.size(); ++i) weld[i] = i;
  auto proj = tex::project_chart(s, weld, faces);
  auto lscm = tex::lscm_chart(s, weld, faces);
  ASSERT_EQ(proj.size(), 3 * faces.size());
  ASSERT_EQ(lscm.size(), proj.size());
  // Projection onto the chart's own plane: every edge keeps its length (zero stretch).
  double max_err = 0;
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      double l3 = norm(s.corner(f, (k + 1) % 3) - s.corner(f, k));
      const auto &a = proj[3 * f + k], &b = proj[3 * f + (k + 1) % 3];
      max_err = std::max(max_err, std::fabs(std::hypot(b[0] - a[0], b[1] - a[1]) / l3 - 1));
    }
  EXPECT_LT(max_err, 1e-9);
  // LSCM = projection up to a similarity (possibly mirrored): least-squares fit of
  // q = [a -b; b a] p + t (and of the mirrored form), residual relative to the chart size.
  auto fit = [&](bool mirror) {
    double sp[2] = {0, 0}, sq[2] = {0, 0};
    const double n = double(proj.size());
    for (std::size_t i = 0; i < proj.size(); ++i) {
      double px = mirror ? -proj[i][0] : proj[i][0];
      sp[0] += px, sp[1] += proj[i][1], sq[0] += lscm[i][0], sq[1] += lscm[i][1];
    }
    double num_a = 0, num_b = 0, den = 0;
    for (std::size_t i = 0; i < proj.size(); ++i) {
      double px = (mirror ? -proj[i][0] : proj[i][0]) - sp[0] / n, py = proj[i][1] - sp[1] / n;
      double qx = lscm[i][0] - sq[0] / n, qy = lscm[i][1] - sq[1] / n;
      num_a += px * qx + py * qy;
      num_b += px * qy - py * qx;
      den += px * px + py * py;
    }
    double a = num_a / den, b = num_b / den, worst = 0;
    for (std::size_t i = 0; i < proj.size(); ++i) {
      double px = (mirror ? -proj[i][0] : proj[i][0]) - sp[0] / n, py = proj[i][1] - sp[1] / n;
      double qx = lscm[i][0] - sq[0] / n, qy = lscm[i][1] - sq[1] / n;
      worst = std::max(worst, std::hypot(a * px - b * py - qx, b * px + a * py - qy));
    }
    return worst / (std::sqrt(a * a + b * b) * 2.5);  // relative to the chart diagonal
  };
  EXPECT_LT(std::min(fit(false), fit(true)), 1e-6);
}

TEST(TextureAtlas, VoxelNoiseIsNotReadAsDistortion) {
  // A tilted 4 x 3 m plane of 5 cm cells whose vertices carry +-2 cm noise along z (faces tilt
  // by up to ~40° against the plane, like marching-cubes faces on noisy photogrammetry). Per
  // face the area stretch of any flattening is large; over 8-texel blocks it is not. The
  // default (block) test keeps one chart without a solve; the per-face test splits it.
  TriangleSoup s = tilted_grid(4.0, 3.0, 0.05, 0.02);
  TextureParams p;
  std::vector<std::array<int, 2>> sizes;
  std::size_t charts = 0, splits = 0;
  TriangleSoup uv = make_atlas_uvs(s, p, nullptr, &sizes, &charts, &splits);
  EXPECT_EQ(charts, 1u);
  EXPECT_EQ(splits, 0u);
  TextureParams per_face = p;
  per_face.stretch_block = 0;
  std::size_t charts_pf = 0, splits_pf = 0;
  std::vector<std::array<int, 2>> sizes_pf;
  make_atlas_uvs(s, per_face, nullptr, &sizes_pf, &charts_pf, &splits_pf);
  EXPECT_GT(splits_pf, 0u);
  // The accepted single chart has no flipped triangle and the uniform texel density.
  double texels = 0;
  for (std::size_t f = 0; f < uv.num_faces(); ++f) {
    const Vec2f* t = &uv.corner_uvs[3 * f];
    double a = 0.5 * ((t[1].u - t[0].u) * (t[2].v - t[0].v) - (t[2].u - t[0].u) * (t[1].v - t[0].v));
    EXPECT_GT(a, 0.0) << "face " << f;
    texels += a * sizes[0][0] * sizes[0][1];
  }
  EXPECT_NEAR(texels / (s.area() / (p.texel_size * p.texel_size)), 1.0, 0.02);
}

TEST(TextureAtlas, LargeCurvedChartsAreSplitBeforeSolving) {
  // A 120° cylinder sector (radius 2 m, 3 m long): its plane projection fails the stretch test,
  // and with max_chart_faces below its face count it is split without an LSCM solve of the
  // whole; the pieces are accepted (no flips) and keep the texel density.
  TriangleSoup s;
  const int na = 60, nl = 30;
  for (int j = 0; j <= nl; ++j)
    for (int i = 0; i <= na; ++i) {
      double a = (-60.0 + 120.0 * i / na) * M_PI / 180.0;
      s.positions.push_back({2.0 * std::sin(a), 3.0 * j / nl, 2.0 * std::cos(a)});
    }
  for (int j = 0; j < nl; ++j)
    for (int i = 0; i < na; ++i) {
      uint32_t a = uint32_t(j * (na + 1) + i), b = a + 1, c = a + uint32_t(na + 1), d = c + 1;
      s.triangles.push_back({a, b, d});
      s.triangles.push_back({a, d, c});
    }
  TextureParams p;
  p.chart_angle_deg = 80;  // one initial chart over the whole sector
  p.max_chart_faces = 500;
  std::vector<std::array<int, 2>> sizes;
  std::size_t charts = 0, splits = 0;
  TriangleSoup uv = make_atlas_uvs(s, p, nullptr, &sizes, &charts, &splits);
  EXPECT_GT(splits, 0u);
  EXPECT_GE(charts, 2u);
  double texels = 0;
  for (std::size_t f = 0; f < uv.num_faces(); ++f) {
    const Vec2f* t = &uv.corner_uvs[3 * f];
    const auto& ps = sizes[std::size_t(uv.face_material[f])];
    double a = 0.5 * ((t[1].u - t[0].u) * (t[2].v - t[0].v) - (t[2].u - t[0].u) * (t[1].v - t[0].v));
    EXPECT_GT(a, 0.0);
    texels += a * ps[0] * ps[1];
  }
  EXPECT_NEAR(texels / (s.area() / (p.texel_size * p.texel_size)), 1.0, 0.05);
}

TEST(TextureBake, ParallelDilationFillsRingsWithTheMeanOfFilledNeighbours) {
  Image im;
  im.width = 40;
  im.height = 30;
  im.channels = 3;
  im.pixels.assign(std::size_t(40) * 30 * 3, 0);
  std::vector<uint8_t> mask(std::size_t(40) * 30, 0);
  auto set = [&](int x, int y, uint8_t r, uint8_t g, uint8_t b) {
    uint8_t* q = im.at(x, y);
    q[0] = r, q[1] = g, q[2] = b;
    mask[std::size_t(y) * 40 + x] = 1;
  };
  set(10, 10, 200, 100, 50);  // one seed: 2 passes fill the 5 x 5 square around it with its colour
  set(30, 20, 10, 20, 30);
  set(31, 20, 30, 40, 50);  // two seeds: the texel below both gets their mean
  std::size_t filled = tex::dilate(im, mask, 2);
  for (int y = 8; y <= 12; ++y)
    for (int x = 8; x <= 12; ++x) {
      EXPECT_EQ(mask[std::size_t(y) * 40 + x], 1);
      EXPECT_EQ(im.at(x, y)[0], 200);
      EXPECT_EQ(im.at(x, y)[2], 50);
    }
  EXPECT_EQ(mask[std::size_t(7) * 40 + 10], 0);  // 3 rings away: untouched
  EXPECT_EQ(mask[std::size_t(10) * 40 + 13], 0);
  EXPECT_EQ(im.at(30, 21)[0], 20);  // (10 + 30) / 2
  EXPECT_EQ(im.at(31, 21)[1], 30);  // (20 + 40) / 2
  // 24 around the single seed; 5 x 6 - 2 around the pair (rows 18..22, columns 28..33).
  EXPECT_EQ(filled, 24u + 28u);
}

TEST(TextureScore, PsnrFromMseIsCappedAt99) {
  EXPECT_DOUBLE_EQ(owt::psnr_from_mse(0), 99.0);             // exact
  EXPECT_DOUBLE_EQ(owt::psnr_from_mse(1e-12), 99.0);         // above 99 dB: capped
  EXPECT_NEAR(owt::psnr_from_mse(255.0 * 255.0), 0.0, 1e-12);  // an error of full scale
  EXPECT_NEAR(owt::psnr_from_mse(65.025), 30.0, 1e-9);       // 255² / 10³
  EXPECT_NEAR(owt::psnr_from_mse(1.0), 20 * std::log10(255.0), 1e-9);
}
