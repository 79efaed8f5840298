#pragma once
/// Building outlines for the roof-driven models (docs/lod.md, "Roof-driven models"): a raster of
/// the top surface of a building's own faces, its occupancy traced into a polygon, simplified and
/// regularised (dominant directions, snapped edges, merged near-parallel edges, dropped jogs).
/// Plain data and free functions; no CGAL here.
#include <owt/vec.hpp>

#include <cstdint>
#include <vector>

namespace owt::lod_detail {

struct P2 {
  double x = 0, y = 0;
};
inline P2 operator+(P2 a, P2 b) { return {a.x + b.x, a.y + b.y}; }
inline P2 operator-(P2 a, P2 b) { return {a.x - b.x, a.y - b.y}; }
inline P2 operator*(double s, P2 a) { return {s * a.x, s * a.y}; }
inline double dot2(P2 a, P2 b) { return a.x * b.x + a.y * b.y; }
inline double cross2(P2 a, P2 b) { return a.x * b.y - a.y * b.x; }
inline double norm2(P2 a) { return std::sqrt(dot2(a, a)); }

/// A simple polygon, counter-clockwise, without the closing repeat.
using Ring2 = std::vector<P2>;

double ring_area(const Ring2& r);                 ///< signed (> 0 counter-clockwise)
bool point_in_ring(const Ring2& r, P2 p);         ///< even-odd rule
bool ring_is_simple(const Ring2& r);              ///< no two non-adjacent edges touch
double distance_to_ring(const Ring2& r, P2 p);    ///< to its boundary

/// A raster over [x0, x0 + nx*cell] x [y0, y0 + ny*cell]; pixel (i, j) covers
/// [x0 + i*cell, x0 + (i+1)*cell] x [y0 + j*cell, ...].
struct Grid {
  double x0 = 0, y0 = 0, cell = 0.25;
  int nx = 0, ny = 0;
  std::size_t size() const { return std::size_t(nx) * std::size_t(ny); }
  P2 centre(int i, int j) const { return {x0 + (i + 0.5) * cell, y0 + (j + 0.5) * cell}; }
};

/// Outline of a binary occupancy (row-major j*nx + i, 1 = inside): the largest 4-connected
/// component, closed morphologically by `closing` pixels, holes filled, diagonal pinches
/// filled, traced along pixel edges and simplified by Douglas–Peucker with `tolerance` (m).
/// Empty when nothing is occupied or the result has fewer than 3 corners.
Ring2 trace_outline(const Grid& g, std::vector<uint8_t> occ, int closing, double tolerance);

struct RegularizeParams {
  double snap_angle_deg = 15;      ///< edges within this of a dominant direction are snapped to it
  double parallel_angle_deg = 8;   ///< consecutive edges closer than this in direction are parallel
  double min_edge_length = 1.0;    ///< edges and jogs shorter than this (m) are dropped
  /// Every edge moves inward by this (m): a pixel is occupied when any surface sample falls in
  /// it, so a traced outline lies half a pixel outside the surface on average.
  double inset = 0;
  /// A corner where two consecutive lines meet farther than this (m) from the traced outline
  /// (lines a few degrees apart meet far away) is cut: the two lines end at the projections of
  /// the outline vertex nearest to both and a short connecting edge joins them.
  double max_corner_distance = 0.75;
};

/// Dominant direction (radians in [0, pi/2)) of a set of weighted directions (angles in
/// radians, weights e.g. edge lengths or wall areas), modulo 90 degrees.
double dominant_direction(const std::vector<double>& angles, const std::vector<double>& weights);

/// Regularises a traced outline: every edge within `snap_angle_deg` of the dominant direction
/// `theta` (or its perpendicular) is snapped to it; consecutive (near-)parallel edges are merged
/// when their offset is under `min_edge_length`, else joined by a perpendicular jog; edges
/// shorter than `min_edge_length` are dropped (neighbours re-intersected); a corner farther than
/// `max_corner_distance` from the input is replaced by a short connecting edge. Returns the
/// input when the result is not a simple polygon or its area differs from the input's by more
/// than 25 %.
Ring2 regularize_outline(const Ring2& raw, double theta, const RegularizeParams& p);

}  // namespace owt::lod_detail
