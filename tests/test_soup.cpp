// Core helpers on plain types: per-group soup parts, face adjacency, union-find.
#include <owt/adjacency.hpp>
#include <owt/soup.hpp>
#include <owt/union_find.hpp>

#include <gtest/gtest.h>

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
