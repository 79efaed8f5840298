#pragma once
/// Local self-intersection test for edge collapses: a uniform hash grid over the bounding boxes
/// of a mesh's faces, kept current while the faces move, and a triangle-triangle test that
/// knows which vertices two triangles share.
///
/// The simplifier asks, before each collapse, whether one of the triangles the collapse would
/// create crosses a face outside the collapse's ring (two sides of a thin wall, a parapet and
/// the roof behind it). Faces are inserted in every cell their box overlaps, so a query only
/// sees faces whose boxes overlap the query box's cells; large faces cost one entry per cell
/// (total entries about surface area / cell² + faces).
#include <array>
#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <vector>

namespace owt::simplify_detail {

using Vec = std::array<double, 3>;

/// Faces (by index) binned by the grid cells their bounding boxes overlap.
class FaceGrid {
 public:
  /// `cell` is the cell edge (metres, > 0); `n_faces` the largest face index + 1.
  FaceGrid(double cell, std::size_t n_faces);
  /// Adds face f with corners a, b, c (f must not be in the grid).
  void insert(std::uint32_t f, const Vec& a, const Vec& b, const Vec& c);
  /// Removes face f (no-op when it is not in the grid).
  void remove(std::uint32_t f);
  /// Calls fn(f) once for every face whose cells overlap the box [lo, hi] and whose own box
  /// overlaps it.
  template <class Fn>
  void for_each_near(const Vec& lo, const Vec& hi, Fn&& fn);

 private:
  struct Range {
    std::int32_t lo[3], hi[3];
    bool present = false;
  };
  std::int32_t cell_of(double x) const;
  static std::uint64_t key(std::int32_t x, std::int32_t y, std::int32_t z);
  double inv_cell_;
  std::vector<Range> range_;
  std::vector<std::array<float, 6>> box_;  // lo, hi per face (rounded outwards)
  std::vector<std::uint32_t> stamp_;
  std::uint32_t now_ = 0;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> cells_;
};

/// Whether triangles (a0, a1, a2) and (b0, b1, b2) cross, given which corners are the same
/// mesh vertex: `shared` holds pairs (i, j) with a_i == b_j, at most two. Two triangles that
/// share an edge are never reported (the collapse's normal bound keeps them from folding);
/// two that share one vertex cross when the edge of one opposite that vertex passes through
/// the other; two that share nothing cross when an edge of one passes through the other.
/// A corner within `on_plane` (metres) of the other triangle's plane counts as on it, and a
/// pair whose edges all lie on the other's plane is coplanar: not a crossing (so coplanar
/// overlaps are not detected; marching-cubes vertices of one plane are coplanar only up to the
/// float rounding of the distance grid). Touching counts as crossing.
bool triangles_cross(const std::array<Vec, 3>& a, const std::array<Vec, 3>& b,
                     const std::vector<std::array<int, 2>>& shared, double on_plane);

template <class Fn>
void FaceGrid::for_each_near(const Vec& lo, const Vec& hi, Fn&& fn) {
  if (++now_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0u);
    now_ = 1;
  }
  const std::int32_t x0 = cell_of(lo[0]), y0 = cell_of(lo[1]), z0 = cell_of(lo[2]);
  const std::int32_t x1 = cell_of(hi[0]), y1 = cell_of(hi[1]), z1 = cell_of(hi[2]);
  for (std::int32_t x = x0; x <= x1; ++x)
    for (std::int32_t y = y0; y <= y1; ++y)
      for (std::int32_t z = z0; z <= z1; ++z) {
        auto it = cells_.find(key(x, y, z));
        if (it == cells_.end()) continue;
        for (std::uint32_t f : it->second) {
          if (stamp_[f] == now_) continue;
          stamp_[f] = now_;
          const auto& b = box_[f];
          if (b[0] > hi[0] || b[3] < lo[0] || b[1] > hi[1] || b[4] < lo[1] || b[2] > hi[2] || b[5] < lo[2]) continue;
          fn(f);
        }
      }
}

}  // namespace owt::simplify_detail
