// Core helpers on plain types: per-group soup parts, face adjacency, union-find.
#include <owt/adjacency.hpp>
#include <owt/error.hpp>
#include <owt/mesh.hpp>
#include <owt/soup.hpp>
#include <owt/union_find.hpp>

#include <gtest/gtest.h>

#include <cmath>

#include "test_support.hpp"

TEST(Soup, SplitByFaceGroupKeepsOnlyEachGroupsVertices) {
  owt::TriangleSoup s;
  // A strip of 4 triangles over 6 vertices; groups 1, 0, 1, -1.
  for (int i = 0; i < 3; ++i) {
    s.positions.push_back({double(i), 0, 0});
    s.positions.push_back({double(i), 1, 0});
  }
  s.triangles = {{0, 2, 1}, {1, 2, 3}, {2, 4, 3}, {3, 4, 5}};
  const std::vector<int32_t> group = {1, 0, 1, -1};
  const std::vector<owt::TriangleSoup> parts = owt::split_by_face_group(s, group, 2);
  ASSERT_EQ(parts.size(), 2u);
  ASSERT_EQ(parts[0].num_faces(), 1u);
  EXPECT_EQ(parts[0].num_vertices(), 3u);
  ASSERT_EQ(parts[1].num_faces(), 2u);
  EXPECT_EQ(parts[1].num_vertices(), 5u);  // vertices 0,1,2,3,4 (5 only in the ungrouped face)
  // Same corners, in face order.
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(parts[0].corner(0, k).x, s.corner(1, k).x);
    EXPECT_EQ(parts[1].corner(1, k).y, s.corner(2, k).y);
    EXPECT_EQ(parts[1].corner(1, k).x, s.corner(2, k).x);
  }
  EXPECT_NEAR(parts[0].area() + parts[1].area(), 1.5, 1e-12);
}

namespace {
double signed_volume(const owt::TriangleSoup& s) {
  double v = 0;
  for (const owt::Tri& t : s.triangles) v += owt::dot(s.positions[t[0]], owt::cross(s.positions[t[1]], s.positions[t[2]])) / 6;
  return v;
}
}  // namespace

TEST(Soup, BisectingLongEdgesKeepsAClosedMeshClosedAndItsShape) {
  owt::TriangleSoup s = owt_test::box_soup({0, 0, 0}, {100, 3, 7});
  s.face_material.assign(s.num_faces(), 4);
  const std::size_t splits = owt::bisect_long_edges(s, 5.0);
  EXPECT_GT(splits, 20u);
  double longest = 0, smallest_angle = 180;
  for (const owt::Tri& t : s.triangles)
    for (int k = 0; k < 3; ++k) {
      const owt::Vec3 a = s.positions[t[k]], b = s.positions[t[(k + 1) % 3]], c = s.positions[t[(k + 2) % 3]];
      longest = std::max(longest, owt::norm(b - a));
      smallest_angle = std::min(smallest_angle, std::acos(owt::dot(owt::normalized(b - a), owt::normalized(c - a))) * 180 / M_PI);
    }
  EXPECT_LE(longest, 5.0);
  // Longest-edge bisection: at least half the smallest input angle (atan(3/100) = 1.7 degrees).
  EXPECT_GE(smallest_angle, 0.5 * std::atan(3.0 / 100) * 180 / M_PI);
  const owt::ManifoldCheck mc = owt::check_manifold(s);
  EXPECT_TRUE(mc.manifold());
  EXPECT_EQ(mc.boundary_edges, 0u);
  EXPECT_EQ(mc.components, 1u);
  EXPECT_NEAR(s.area(), 2 * (100 * 3 + 100 * 7 + 3 * 7), 1e-9);
  EXPECT_NEAR(signed_volume(s), 100 * 3 * 7, 1e-9);
  ASSERT_EQ(s.face_material.size(), s.num_faces());
  for (int32_t m : s.face_material) EXPECT_EQ(m, 4);
  // Nothing to do below the bound; a bad bound is an error.
  owt::TriangleSoup small = owt_test::box_soup({0, 0, 0}, {1, 1, 1});
  EXPECT_EQ(owt::bisect_long_edges(small, 2.0), 0u);
  EXPECT_EQ(small.num_faces(), 12u);
  EXPECT_THROW(owt::bisect_long_edges(small, 0.0), owt::UsageError);
  EXPECT_THROW(owt::bisect_long_edges(s, 1e-3, 100000), owt::UsageError);
}

TEST(Soup, BisectingInterpolatesCornerUvs) {
  owt::TriangleSoup s;
  s.positions = {{0, 0, 0}, {10, 0, 0}, {0, 1, 0}};
  s.triangles = {{0, 1, 2}};
  s.corner_uvs = {{0, 0}, {1, 0}, {0, 1}};
  ASSERT_GT(owt::bisect_long_edges(s, 4.0), 0u);
  ASSERT_EQ(s.corner_uvs.size(), 3 * s.num_faces());
  // UVs are the affine map (u, v) = (x / 10, y) at every corner.
  for (std::size_t f = 0; f < s.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) {
      EXPECT_NEAR(s.corner_uvs[3 * f + k].u, s.corner(f, k).x / 10, 1e-6);
      EXPECT_NEAR(s.corner_uvs[3 * f + k].v, s.corner(f, k).y, 1e-6);
    }
}

TEST(Adjacency, ManifoldNonManifoldAndWeldedEdges) {
  // Tetrahedron: every face has three neighbours, and adjacency is symmetric.
  owt::TriangleSoup t;
  t.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  t.triangles = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  const owt::FaceAdjacency a = owt::face_adjacency(t, nullptr, 2);
  ASSERT_EQ(a.size(), 4u);
  for (std::size_t f = 0; f < 4; ++f)
    for (int k = 0; k < 3; ++k) {
      const int32_t g = a[f][k];
      ASSERT_GE(g, 0);
      ASSERT_NE(std::size_t(g), f);
      // g's slot for the same edge points back at f.
      const owt::Tri& tf = t.triangles[f];
      const owt::Tri& tg = t.triangles[std::size_t(g)];
      int back = -1;
      for (int m = 0; m < 3; ++m)
        if ((tg[m] == tf[(k + 1) % 3] && tg[(m + 1) % 3] == tf[k]) || (tg[m] == tf[k] && tg[(m + 1) % 3] == tf[(k + 1) % 3]))
          back = m;
      ASSERT_GE(back, 0);
      EXPECT_EQ(a[std::size_t(g)][back], int32_t(f));
    }
  // A fin: three faces on edge (0,1) is non-manifold, so none of them is joined across it.
  owt::TriangleSoup fin;
  fin.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}};
  fin.triangles = {{0, 1, 2}, {1, 0, 3}, {0, 1, 4}};
  const owt::FaceAdjacency b = owt::face_adjacency(fin);
  for (const auto& slots : b)
    for (int32_t g : slots) EXPECT_EQ(g, -1);
  // Two triangles with their own copies of the shared edge's vertices join only through a weld.
  owt::TriangleSoup split;
  split.positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}};
  split.triangles = {{0, 1, 2}, {4, 3, 5}};
  EXPECT_EQ(owt::face_adjacency(split)[0][1], -1);
  const std::vector<uint32_t> weld = {0, 1, 2, 1, 2, 3};
  const owt::FaceAdjacency w = owt::face_adjacency(split, &weld);
  EXPECT_EQ(w[0][1], 1);
  EXPECT_EQ(w[1][0], 0);
}

TEST(UnionFind, SmallestIndexIsTheRootWhateverTheOrder) {
  owt::UnionFind<uint32_t> a(6), b(6);
  a.unite(5, 3);
  a.unite(3, 1);
  EXPECT_TRUE(a.unite(4, 2));
  EXPECT_FALSE(a.unite(2, 4));
  b.unite(1, 3);
  b.unite(2, 4);
  b.unite(3, 5);
  for (uint32_t i = 0; i < 6; ++i) EXPECT_EQ(a.find(i), b.find(i));
  EXPECT_EQ(a.find(5), 1u);
  EXPECT_EQ(a.find(4), 2u);
  EXPECT_EQ(a.find(0), 0u);
}
