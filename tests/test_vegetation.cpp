// The vegetation mask from the source photo texture (owt/vegetation.hpp).
#include <owt/error.hpp>
#include <owt/source.hpp>
#include <owt/vegetation.hpp>

#include <gtest/gtest.h>

namespace {

// A 10 x 10 m grid of 1 m squares at height z, UVs u = x / 10, v = y / 10, one material.
owt::TriangleSoup grid_plane(double z, bool uvs) {
  owt::TriangleSoup s;
  for (int j = 0; j <= 10; ++j)
    for (int i = 0; i <= 10; ++i) s.positions.push_back({double(i), double(j), z});
  for (int j = 0; j < 10; ++j)
    for (int i = 0; i < 10; ++i) {
      const uint32_t a = uint32_t(j * 11 + i), b = a + 1, c = a + 11, d = c + 1;
      s.triangles.push_back({a, b, d});
      s.triangles.push_back({a, d, c});
    }
  if (uvs) {
    for (const owt::Tri& t : s.triangles)
      for (uint32_t v : t) s.corner_uvs.push_back({float(s.positions[v].x / 10), float(s.positions[v].y / 10)});
    s.face_material.assign(s.num_faces(), 0);
    s.materials.resize(1);
    s.materials[0].name = "photo";
  }
  return s;
}

}  // namespace

TEST(Vegetation, PlantGreenIsToldFromRoofColoursAndShadow) {
  EXPECT_TRUE(owt::is_vegetation_colour({0.20f, 0.35f, 0.15f}));   // tree crown
  EXPECT_TRUE(owt::is_vegetation_colour({0.19f, 0.25f, 0.19f}));   // dark crown (Chongqing)
  EXPECT_FALSE(owt::is_vegetation_colour({0.60f, 0.61f, 0.59f}));  // grey metal
  EXPECT_FALSE(owt::is_vegetation_colour({0.59f, 0.38f, 0.44f}));  // red roof
  EXPECT_FALSE(owt::is_vegetation_colour({0.39f, 0.53f, 0.73f}));  // blue roof
  EXPECT_FALSE(owt::is_vegetation_colour({0.54f, 0.52f, 0.42f}));  // brown-beige
  EXPECT_FALSE(owt::is_vegetation_colour({0.03f, 0.06f, 0.02f}));  // green hue, but in shadow
}

TEST(Vegetation, FaceMaskSamplesTheSourceTextureUnderEachFace) {
  // Source: the plane with a texture whose left half (u < 0.5) is green, the right half grey.
  owt::TriangleSoup src = grid_plane(0, true);
  owt::Image tex;
  tex.width = 64;
  tex.height = 64;
  tex.channels = 3;
  tex.pixels.resize(64 * 64 * 3);
  for (int y = 0; y < 64; ++y)
    for (int x = 0; x < 64; ++x) {
      uint8_t* p = tex.at(x, y);
      const bool green = x < 32;
      p[0] = green ? 50 : 150;
      p[1] = green ? 110 : 150;
      p[2] = green ? 40 : 150;
    }
  const owt::Source source(src, std::vector<owt::Image>{tex});
  // Surface: the same plane 0.3 m above it (a remesh is never exactly on its source).
  const owt::TriangleSoup surface = grid_plane(0.3, false);
  const std::vector<uint8_t> veg = owt::face_vegetation(surface, source, 1.0);
  ASSERT_EQ(veg.size(), surface.num_faces());
  for (std::size_t f = 0; f < surface.num_faces(); ++f) {
    const double cx = (surface.corner(f, 0).x + surface.corner(f, 1).x + surface.corner(f, 2).x) / 3;
    if (cx < 4.5) EXPECT_EQ(veg[f], 1) << f;
    if (cx > 5.5) EXPECT_EQ(veg[f], 0) << f;
  }
  // Out of reach (rays of 0.2 m from 0.3 m above): nothing is vegetation.
  for (uint8_t v : owt::face_vegetation(surface, source, 0.2)) EXPECT_EQ(v, 0);
  // An untextured source carries no colour.
  const owt::Source plain(grid_plane(0, false));
  for (uint8_t v : owt::face_vegetation(surface, plain, 1.0)) EXPECT_EQ(v, 0);
  EXPECT_THROW(owt::face_vegetation(surface, source, 0.0), owt::UsageError);
}
