#pragma once
/// Private interfaces between the remesh translation units (no OpenVDB types here; OpenVDB is
/// confined to narrow_band.cpp).
#include <owt/remesh.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace owt::remesh_detail {

using F3 = std::array<float, 3>;

/// The soup shifted by its bbox centre and converted to float; degenerate faces removed.
struct CentredSoup {
  Vec3 centre;
  std::vector<F3> pos;
  std::vector<Tri> tris;
};
CentredSoup centre_soup(const TriangleSoup& soup, double grid = 0);

/// Query points (centred coordinates) grouped into spatially compact blocks (one VDB leaf each):
/// block b holds points [block_begin[b], block_begin[b+1]).
struct SignQueries {
  std::vector<F3> points;
  std::vector<float> udf;  ///< unsigned distance at each point (world units)
  std::vector<uint32_t> block_begin;
};

/// The voxels within `limit` (world units) of the soup, with exact unsigned distances, grouped
/// by 8^3 leaf block (OpenVDB leaf layout; leaves in ascending (x, y, z) order). Voxel (i, j, k)
/// sits at (i h, j h, k h) in centred coordinates. Leaf l holds the points
/// [q.block_begin[l], q.block_begin[l+1]) in ascending in-leaf offset order;
/// leaf_origin[l] is its first voxel; offset[i] = (x&7)*64 + (y&7)*8 + (z&7) of point i.
struct Band {
  SignQueries q;
  std::vector<std::array<int32_t, 3>> leaf_origin;
  std::vector<uint16_t> offset;
};
Band make_band(const CentredSoup& soup, double voxel, double limit);

/// Fills value[i]: signed field at points[i] (> 0 on the "outside" = the side the robustly voted
/// normals point to; NaN when no face is near). plane_vote returns the distance to the fitted
/// plane, winding_number returns sign(0 - w) * udf.
void estimate_signs(const CentredSoup& soup, const SignQueries& q, double voxel,
                    const RemeshParams& params, std::vector<float>& value);

/// Marching cubes tables, generated once: corner c = x + 2y + 4z; edges 0-3 along x
/// (origin corner bits y,z), 4-7 along y (x,z), 8-11 along z (x,y); faces 0..5 = -x,+x,-y,+y,-z,+z.
struct McLoop {
  uint8_t n = 0;          ///< number of crossing edges in the loop
  uint8_t edge[12] = {};  ///< crossing edges in order (oriented so normals point to value > 0)
  int8_t apex = -1;       ///< fan apex index into edge[], or -1: triangulate around a centre vertex
};
struct McCase {
  uint8_t nloops = 0;
  McLoop loop[4];
};
/// Corner of cube edge e: kMcEdgeCorner[e][0] (low end) and [1] (high end); axis kMcEdgeAxis[e].
extern const int kMcEdgeCorner[12][2];
extern const int kMcEdgeAxis[12];
/// Corners of face f in counter-clockwise order seen from outside the cube.
extern const int kMcFaceCorner[6][4];
/// Case of sign pattern `cube_case` (bit c set = corner c negative) with the ambiguous faces
/// resolved by `connect_bits` (bit f set = the negative corners of face f are connected).
const McCase& mc_case(unsigned cube_case, unsigned connect_bits);

/// Output of marching cubes before cleanup.
struct McMesh {
  std::vector<Vec3> positions;
  std::vector<Tri> tris;
};
/// Narrow band + signs + marching cubes (the OpenVDB part). Fills counts in `res`.
McMesh band_sign_mc(const CentredSoup& soup, const RemeshParams& params, RemeshResult& res);

/// Removes faces until every vertex is a single fan (keeps the largest fan at a pinched vertex);
/// returns the number of faces removed.
std::size_t split_pinched_vertices(McMesh& m);
/// Groups the faces fv[0..n) around vertex v into fans (connected through shared edges (v,w));
/// returns the number of fans, fan[i] = 0-based fan of fv[i].
std::size_t vertex_fans(uint32_t v, const uint32_t* fv, std::size_t n, const std::vector<Tri>& tris,
                        std::vector<uint32_t>& fan);
/// Labels edge-connected components; returns the count, label per face in `label`.
/// Precondition: every vertex is a single fan (after split_pinched_vertices).
std::size_t face_components(const McMesh& m, std::vector<uint32_t>& label);

/// Hands freed heap pages back to the system: glibc keeps freed small blocks (OpenVDB leaves,
/// per-leaf cell lists) mapped, so the next large allocations would add to that peak.
void release_free_memory();

}  // namespace owt::remesh_detail
