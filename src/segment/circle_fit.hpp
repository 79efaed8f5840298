#pragma once
/// Robust circle fit in the plane, for telling storage tanks (vertical cylinders) from
/// buildings by the horizontal positions of their wall faces (docs/segment.md, "Tanks").
#include <array>
#include <vector>

namespace owt::segment_detail {

struct CircleFit {
  double cx = 0, cy = 0, radius = 0;
  double rms = 0;           ///< RMS of (distance to the centre - radius) over the inliers (m)
  double inlier_share = 0;  ///< weight of the inliers / total weight
  double arc_deg = 0;       ///< angle around the centre covered by inliers (10-degree sectors)
  bool ok = false;          ///< false when there are fewer than 3 points or the fit degenerates
};

/// Fits a circle to weighted points {x, y, w} (w > 0): an algebraic (Kåsa) least-squares fit,
/// then `iterations` refits on the inliers, the points within max(inlier_abs, inlier_rel *
/// radius) of the circle. Points of a straight wall give a huge radius; a rectangle's walls a
/// residual about a tenth of the radius; a cylinder's wall a few per cent. A sector counts
/// towards `arc_deg` when it holds at least 0.5 % of the inlier weight. Never throws.
CircleFit fit_circle(const std::vector<std::array<double, 3>>& xyw, double inlier_abs, double inlier_rel,
                     int iterations = 3);

}  // namespace owt::segment_detail
