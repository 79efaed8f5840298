#pragma once
/// The boundary cycles of a building's regions as sequences of neighbour regions, and the
/// repair of neighbours a cycle lost to a mesh gap (docs/lod.md, "Stitching"). A region's cycle
/// names, run by run, the region on the other side; corner i of the cycle is where the region,
/// its run i-1 neighbour and its run i neighbour meet.
#include <owt/mesh.hpp>

#include <functional>
#include <vector>

namespace owt::lod_detail {

/// The reduced outer boundary of one region (a segment, or the footprint with region kGround).
struct RegionCycle {
  int region = 0;
  std::vector<int> labels;    ///< neighbour region of each run, in cycle order
  std::vector<Vec3> starts;   ///< mesh position where each run begins (the corner before it)
  std::vector<char> inferred; ///< 1 for a run inserted by insert_lost_neighbours (no mesh position)
};

/// For every corner (region s, neighbours a then b) of every cycle whose three planes are
/// degenerate — the unit normals' triple product below `min_sine` in magnitude, so the
/// planes meet in no point (ground and a flat roof, two parallel walls) — finds the region c
/// for which corners (s, a, c) and (s, c, b) both appear, non-degenerate, in the other cycles
/// and not already in this one (a region meets each corner once), and inserts a run of c between a and b. This is how a mesh gap along a crease (a hole where
/// two walls meet, so each wall's cycle jumps from the roof straight to the ground) is closed
/// from what the roof's and the footprint's cycles saw. When several regions qualify, the one
/// whose two corners were seen most often wins; a corner with no candidate is left as it is.
/// `normal` gives a region's unit normal. Returns the number of runs inserted.
int insert_lost_neighbours(std::vector<RegionCycle>& cycles, const std::function<Vec3(int)>& normal,
                           double min_sine);

}  // namespace owt::lod_detail
