#pragma once
/// Internals of the texture module shared by its translation units (not installed).
#include <owt/raycast.hpp>
#include <owt/texture.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

namespace owt::tex {

/// Bilinear lookup (texel centres at (i+0.5)/W, v up), clamped at the borders; RGB in [0,1].
std::array<float, 3> sample_bilinear(const Image& image, float u, float v);

/// Fills texels with mask 0 from the mean of their 8 neighbours with mask 1, `passes` times
/// (each pass grows the filled region by one texel; rows in parallel in the calling TBB arena).
/// Filled texels end with mask 1. Returns the number of texels filled.
std::size_t dilate(Image& image, std::vector<uint8_t>& mask, int passes);

/// Vertices welded by exact position: per vertex of the soup its welded id.
std::vector<uint32_t> weld_exact(const TriangleSoup& soup, std::size_t* count);

/// Face adjacency through welded edges: for each face and edge k (corners k,k+1), the face
/// across (only when exactly two faces share the edge), else -1.
std::vector<std::array<int32_t, 3>> face_adjacency(const TriangleSoup& soup, const std::vector<uint32_t>& weld);

/// LSCM (least squares conformal map) of one chart: `faces` index the soup's triangles,
/// `weld` maps vertices to welded ids. Returns per chart corner (3 per face, chart order) a UV in
/// metres-like units (two pins at their plane-projected positions). Falls back to the
/// projection onto the chart's mean plane when the solve fails.
std::vector<std::array<double, 2>> lscm_chart(const TriangleSoup& soup, const std::vector<uint32_t>& weld,
                                              const std::vector<uint32_t>& faces);

/// Orthographic projection of a chart onto the plane with its area-weighted mean normal
/// (per chart corner, metres, origin at one chart vertex). For a planar chart this is LSCM's
/// solution up to a similarity, and isometric.
std::vector<std::array<double, 2>> project_chart(const TriangleSoup& soup, const std::vector<uint32_t>& weld,
                                                 const std::vector<uint32_t>& faces);

/// Rectangle packing (skyline, bottom-left, with 90° rotations). Input sizes (w,h);
/// output per rectangle page, x, y, rotated. A rectangle larger than the page gets page -1.
struct PackedRect {
  int page = -1, x = 0, y = 0;
  bool rotated = false;
};
std::vector<PackedRect> pack_rectangles(const std::vector<std::array<int, 2>>& sizes, int page_size,
                                        std::vector<std::array<int, 2>>* used_extent);

/// Threads to use for a `threads` parameter (0 = all cores).
int thread_count(int threads);

}  // namespace owt::tex
