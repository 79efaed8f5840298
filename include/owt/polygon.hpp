#pragma once
/// Planar polygon helpers shared by readers (OBJ n-gons), truth and models.
#include <owt/soup.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace owt {

/// Newell normal of a (possibly non-convex) polygon: direction = normal, length = 2 * area.
Vec3 polygon_normal(const std::vector<Vec3>& polygon);

/// Triangulates a planar simple polygon (ear clipping in its best-fit plane; non-convex
/// allowed). Returns triangles as indices into `polygon`, consistently oriented with it:
/// n-2 for a valid polygon of n distinct corners, none for a degenerate one.
std::vector<std::array<uint32_t, 3>> triangulate_polygon_indices(const std::vector<Vec3>& polygon);

/// Appends the polygon's corners and its triangulation to `out` (materials -1 / zero UVs when
/// `out` carries them). Returns the number of triangles added.
std::size_t triangulate_polygon(const std::vector<Vec3>& polygon, TriangleSoup& out);

/// 2D convex hull (Andrew's monotone chain), counter-clockwise, collinear points dropped;
/// empty when the points span no area.
std::vector<std::array<double, 2>> convex_hull(std::vector<std::array<double, 2>> points);

/// True when `p` lies inside or on the counter-clockwise convex polygon `hull` (false for an
/// empty hull).
bool inside_convex(const std::vector<std::array<double, 2>>& hull, const std::array<double, 2>& p);

}  // namespace owt
