#pragma once
/// Internal interface of the segment module: graph cuts (graphcut.cpp, the only TU with Boost.Graph
/// and CGAL) used by the pipeline in segment.cpp.
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace owt::segment_detail {

/// Undirected pairwise term: cutting edge (a, b) costs w (w >= 0).
struct CutEdge {
  int32_t a = 0, b = 0;
  double w = 0;
};

/// Binary labelling minimising sum cost0[i] (label 0) / cost1[i] (label 1) + sum over edges with
/// differing labels of w, by Boykov–Kolmogorov max-flow (Boost.Graph). A cost >= 1e30 is
/// infinite: the node is fixed to the other label and contracted into its terminal before the
/// max-flow (seeds cost nothing), so only free nodes and their edges form the flow graph.
/// Returns label per node (0 = source side) and sets *flow to the max-flow value.
std::vector<uint8_t> binary_min_cut(const std::vector<double>& cost0, const std::vector<double>& cost1,
                                    const std::vector<CutEdge>& edges, double* flow = nullptr);

/// Multi-label Potts labelling by alpha-expansion (CGAL::alpha_expansion_graphcut):
/// cost[label][node] data costs, pairwise w per edge when labels differ. `labels` holds the
/// initial labelling and receives the result. Returns the final energy.
double alpha_expansion(const std::vector<CutEdge>& edges, const std::vector<std::vector<double>>& cost,
                       std::vector<std::size_t>& labels);

}  // namespace owt::segment_detail
