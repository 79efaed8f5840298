#pragma once
/// The edge of the capture on a remeshed surface: the boundary loop with the largest horizontal
/// extent (a crop's rim, a capture's outer border), and the faces that come within a horizontal
/// distance of it. A building with such a face is cut by the edge of the capture (lod: status
/// `partial`); segment keeps such an instance even when the capture shows only a wall of it.
#include <owt/soup.hpp>

#include <cstdint>
#include <vector>

namespace owt {

/// Per face of `soup` (an indexed, consistently oriented surface; boundary edges are those whose
/// reverse edge no face has): 1 when a corner lies within `margin` metres (horizontally) of a
/// vertex of the outer boundary loop, else 0. `margin` <= 0, or a closed surface: all 0.
std::vector<uint8_t> faces_near_outer_boundary(const TriangleSoup& soup, double margin);

}  // namespace owt
