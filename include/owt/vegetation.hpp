#pragma once
/// Vegetation from the source photo texture: which faces of a surface show green plant colour
/// in the input the surface was remeshed from. The segmentation uses it to tell tree crowns and
/// overgrown rock, which often pass the geometric instance rules, from buildings
/// (docs/segment.md, "Vegetation").
#include <owt/soup.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace owt {

class Source;

/// Whether an RGB colour (components in [0, 1]) is plant green: normalised excess green
/// (2g − r − b) / (r + g + b) above `min_excess_green`, for colours not darker than
/// r + g + b = 0.15 (shadows carry no hue).
bool is_vegetation_colour(const std::array<float, 3>& rgb, double min_excess_green = 0.1);

/// Per face of `surface`: 1 when the source colour at its centroid (the nearest source hit of a
/// ray along the face normal, both ways, up to `ray_distance` metres) is vegetation, else 0 (also
/// when no source face is hit, or the source is untextured). `threads` 0 = all cores.
/// Throws UsageError when ray_distance is not > 0.
std::vector<uint8_t> face_vegetation(const TriangleSoup& surface, const Source& source, double ray_distance,
                                     double min_excess_green = 0.1, int threads = 0);

}  // namespace owt
