// TriangleSoup helpers: splitting a soup into per-group parts with their own vertices.
#include <owt/soup.hpp>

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
