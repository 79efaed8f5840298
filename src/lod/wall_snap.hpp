#pragma once
/// Outline edges moved to the walls the capture saw (docs/lod.md, "Walls at the observed wall
/// planes"). A footprint traced from a building's top surface follows its eaves: where the roof
/// overhangs, every wall of the model stands outside the real one. For each edge of the
/// footprint this looks for vertical surface (any label: the segmentation often gives the foot
/// of a wall to the ground) facing out through the edge, below the eave, within a band around
/// it; when enough of it lines up at one offset, the edge's line moves there and the corners
/// are re-intersected. Plain data; no CGAL here.
#include "lod/footprint.hpp"

#include <vector>

namespace owt::lod_detail {

/// A piece of vertical surface: centroid (x, y), height z, area, unit horizontal normal, and the
/// terrain height under it (-inf when unknown).
struct WallSample {
  P2 c;
  double z = 0, area = 0;
  P2 n;
  double floor = -INFINITY;
};

struct WallSnapParams {
  double max_inward = 1.5;      ///< an edge moves at most this far (m) into the footprint ...
  double max_outward = 0.5;     ///< ... and at most this far out of it
  double min_area = 2.0;        ///< vertical surface (m²) at one offset that moves an edge
  /// ... spread over at least this share of the edge's length (in 0.5 m steps)
  double min_coverage = 0.3;
  double normal_angle_deg = 20; ///< a sample's normal within this of the edge's outward normal
  double window = 0.3;          ///< width (m) of the offset window that collects one wall
  double min_shift = 0.1;       ///< smaller moves are left alone
  double floor_margin = 0.3;    ///< samples this close (m) to the terrain are left out (ground)
  double eave_margin = 0.2;     ///< ... and samples within this (m) of the edge's eave height
  double min_edge_length = 1.0; ///< shorter edges keep their line
  double max_corner_move = 2.5; ///< a corner moving farther (m) keeps both its edges' lines
};

/// `fp` (counter-clockwise) with each edge i moved to the vertical surface in `walls` that faces
/// out through it between its floor and `eave_z[i]` (NaN: the edge is left alone), when enough
/// of that surface lies at one offset (params). Corners are the intersections of the moved
/// lines. Moves are taken longest edge first, each kept only when every corner stays within
/// max_corner_move, near-parallel neighbours move by the same amount, and the ring stays simple
/// with more than half its area. `moved` (optional) receives the number of edges moved. Returns
/// `fp` unchanged when eave_z.size() != fp.size() or fp has fewer than 3 corners.
Ring2 snap_outline_to_walls(const Ring2& fp, const std::vector<WallSample>& walls, const std::vector<double>& eave_z,
                            const WallSnapParams& params, int* moved = nullptr);

}  // namespace owt::lod_detail
