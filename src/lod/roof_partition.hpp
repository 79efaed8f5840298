#pragma once
/// Partition of a building footprint by lines (roof-plane intersections, wall traces, roof
/// boundaries) with CGAL Arrangement_2 on an exact kernel, and the graph-cut labelling of its
/// cells with roof planes (docs/lod.md, "Roof-driven models"). CGAL stays in roof_partition.cpp.
#include "lod/footprint.hpp"

#include <vector>

namespace owt::lod_detail {

/// A line a*x + b*y + c = 0 with (a, b) a unit vector.
struct Line2 {
  double a = 1, b = 0, c = 0;
};

/// The cells of a footprint cut by lines. Vertices are the arrangement's (rounded to double
/// from the exact construction); every cell is a simple counter-clockwise ring of vertex ids
/// without holes; edges are the arrangement edges bordering at least one cell.
struct Partition {
  std::vector<P2> vertices;
  std::vector<std::vector<int>> cells;
  struct Edge {
    int u = 0, v = 0;       ///< vertex ids; `left` is on the left of u -> v
    int left = -1, right = -1;  ///< cell ids, -1 = outside the footprint
  };
  std::vector<Edge> edges;
};

/// Inserts the footprint's edges and every line, clipped to the footprint's bounding box grown by
/// 1 m, into an arrangement (exact predicates and constructions) and returns the bounded faces
/// inside the footprint. Lines that miss the box are ignored. Throws std::runtime_error when the
/// footprint is degenerate.
Partition partition_footprint(const Ring2& footprint, const std::vector<Line2>& lines);

/// `a` minus the union of `others` (exact Boolean operations); the largest resulting piece's
/// outer boundary (counter-clockwise), or an empty ring when nothing is left.
Ring2 subtract_rings(const Ring2& a, const std::vector<Ring2>& others);

/// Multi-label Potts labelling of the cells (alpha-expansion, CGAL::alpha_expansion_graphcut):
/// cost[label][cell] data terms, `smoothness` times the shared edge length between cells of
/// different labels. Returns a label per cell.
std::vector<int> label_cells(const Partition& part, const std::vector<std::vector<double>>& cost, double smoothness);

}  // namespace owt::lod_detail
