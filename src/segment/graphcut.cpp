/// Graph cuts of the segment module: binary min-cut by Boost.Graph's Boykov–Kolmogorov max-flow
/// (the ground cut and the sequential binary refinement) and multi-label alpha-expansion by
/// CGAL::alpha_expansion_graphcut (plane boundary refinement). The only TU with Boost.Graph/CGAL.
#include "segment/segment_internal.hpp"

// Boost.Graph instantiations trip GCC 12 false positives.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <CGAL/boost/graph/alpha_expansion_graphcut.h>
#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/boykov_kolmogorov_max_flow.hpp>

#include <algorithm>
#include <cmath>

namespace owt::segment_detail {

namespace {
using Traits = boost::adjacency_list_traits<boost::vecS, boost::vecS, boost::directedS>;
struct VProps {
  boost::default_color_type color = boost::white_color;
  double distance = 0;
  Traits::edge_descriptor pred;
};
struct EProps {
  double capacity = 0, residual = 0;
  Traits::edge_descriptor reverse;
};
using Graph = boost::adjacency_list<boost::vecS, boost::vecS, boost::directedS, VProps, EProps>;

void add_pair(Graph& g, std::size_t a, std::size_t b, double cab, double cba) {
  auto e1 = boost::add_edge(a, b, g).first;
  auto e2 = boost::add_edge(b, a, g).first;
  g[e1].capacity = cab;
  g[e2].capacity = cba;
  g[e1].reverse = e2;
  g[e2].reverse = e1;
}
}  // namespace

std::vector<uint8_t> binary_min_cut(const std::vector<double>& cost0, const std::vector<double>& cost1,
                                    const std::vector<CutEdge>& edges, double* flow) {
  const std::size_t n = cost0.size();
  std::vector<uint8_t> out(n, 0);
  if (flow) *flow = 0;
  if (n == 0) return out;
  // Nodes with an infinite cost on one side are fixed to the other label and contracted into
  // the terminal: their edges to free nodes become data terms, edges between oppositely fixed
  // nodes are cut for sure. Only the free nodes enter the max-flow graph.
  const double inf_in = 1e30;
  std::vector<int32_t> id(n, -1);  // index in the flow graph, -1 fixed
  std::vector<double> c0, c1;
  std::size_t m = 0;
  double constant = 0;
  for (std::size_t i = 0; i < n; ++i) {
    bool fix1 = cost0[i] >= inf_in, fix0 = cost1[i] >= inf_in;
    if (fix1 && !fix0) { out[i] = 1; continue; }
    if (fix0) { out[i] = 0; continue; }
    id[i] = int32_t(m++);
    c0.push_back(cost0[i]);
    c1.push_back(cost1[i]);
  }
  for (std::size_t i = 0; i < n; ++i) if (id[i] < 0) constant += out[i] ? std::min(cost1[i], inf_in) : std::min(cost0[i], inf_in);
  std::vector<CutEdge> inner;
  for (const auto& e : edges) {
    if (!(e.w > 0) || e.a == e.b) continue;
    int32_t a = id[e.a], b = id[e.b];
    if (a >= 0 && b >= 0) { inner.push_back({a, b, e.w}); continue; }
    if (a < 0 && b < 0) { if (out[e.a] != out[e.b]) constant += e.w; continue; }
    // one fixed end: the free node pays w when it takes the other label
    int32_t fr = a >= 0 ? a : b;
    uint8_t fixed_label = a >= 0 ? out[e.b] : out[e.a];
    (fixed_label ? c0 : c1)[fr] += e.w;
  }
  if (m == 0) {
    if (flow) *flow = constant;
    return out;
  }
  Graph g(m + 2);
  const std::size_t s = m, t = m + 1;
  for (const auto& e : inner) add_pair(g, std::size_t(e.a), std::size_t(e.b), e.w, e.w);
  for (std::size_t i = 0; i < m; ++i) {
    double lo = std::min(c0[i], c1[i]);
    constant += lo;
    double a0 = c0[i] - lo, a1 = c1[i] - lo;
    // label 1 (sink side) cuts the source edge: capacity = cost of label 1; label 0 cuts the sink edge.
    if (a1 > 0) add_pair(g, s, i, a1, 0);
    if (a0 > 0) add_pair(g, i, t, a0, 0);
  }
  double f = boost::boykov_kolmogorov_max_flow(
      g, boost::get(&EProps::capacity, g), boost::get(&EProps::residual, g), boost::get(&EProps::reverse, g),
      boost::get(&VProps::pred, g), boost::get(&VProps::color, g), boost::get(&VProps::distance, g),
      boost::get(boost::vertex_index, g), s, t);
  // Nodes of the source tree are black; sink-side nodes white or grey.
  auto black = boost::color_traits<boost::default_color_type>::black();
  for (std::size_t i = 0; i < n; ++i)
    if (id[i] >= 0) out[i] = g[std::size_t(id[i])].color == black ? 0 : 1;
  if (flow) *flow = f + constant;
  return out;
}

double alpha_expansion(const std::vector<CutEdge>& edges, const std::vector<std::vector<double>>& cost,
                       std::vector<std::size_t>& labels) {
  if (labels.empty() || cost.size() < 2) return 0;
  std::vector<std::pair<std::size_t, std::size_t>> e;
  std::vector<double> w;
  e.reserve(edges.size());
  w.reserve(edges.size());
  for (const auto& x : edges) {
    e.emplace_back(std::size_t(x.a), std::size_t(x.b));
    w.push_back(x.w);
  }
  return CGAL::alpha_expansion_graphcut(e, w, cost, labels);
}

}  // namespace owt::segment_detail
