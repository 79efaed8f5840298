#pragma once
/// Face adjacency of a triangle mesh: the one builder that segmentation, charts and the
/// low-poly stage use (built once per run on the remeshed surface, see owt/surface.hpp).
#include <owt/soup.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace owt {

/// Per face f and edge k (corners k and k+1), the face across that edge, or -1 when the edge is
/// a boundary, non-manifold (shared by more than two faces) or degenerate.
using FaceAdjacency = std::vector<std::array<int32_t, 3>>;

/// Builds the adjacency on vertex indices as stored, or through `weld` (per vertex a welded id,
/// e.g. from exact position welding) when given. Deterministic at any thread count (`threads`
/// 0 = all cores). Precondition: indices < positions.size() (and < weld->size()).
FaceAdjacency face_adjacency(const TriangleSoup& soup, const std::vector<uint32_t>* weld = nullptr,
                             int threads = 0);

}  // namespace owt
