/// Chart segmentation: region growing by normal (or seeded with plane segments), boundary
/// cleaning by alpha expansion (Boykov-Kolmogorov max-flow, Potts smoothness weighted by edge
/// length) restricted to a band around each chart, then edge-connected components.
/// Data cost of face f in chart l: area_f * (1 - n_f·axis_l), infeasible beyond the chart angle
/// + 20°; boundary cost: chart_smoothness * edge length * mean edge length.
#include "texture/texture_internal.hpp"

#include <owt/error.hpp>

// Boost.Graph instantiations trip GCC 12 false positives (as in segment/graphcut.cpp).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <boost/graph/adjacency_list.hpp>
#include <boost/graph/boykov_kolmogorov_max_flow.hpp>

#include <algorithm>
#include <cmath>
#include <deque>
#include <numeric>

namespace owt {
namespace {

using Traits = boost::adjacency_list_traits<boost::vecS, boost::vecS, boost::directedS>;
using Graph = boost::adjacency_list<
    boost::vecS, boost::vecS, boost::directedS,
    boost::property<boost::vertex_index_t, long,
                    boost::property<boost::vertex_color_t, boost::default_color_type,
                                    boost::property<boost::vertex_distance_t, long,
                                                    boost::property<boost::vertex_predecessor_t, Traits::edge_descriptor>>>>,
    boost::property<boost::edge_capacity_t, double,
                    boost::property<boost::edge_residual_capacity_t, double,
                                    boost::property<boost::edge_reverse_t, Traits::edge_descriptor>>>>;

struct FlowGraph {
  Graph g;
  boost::property_map<Graph, boost::edge_capacity_t>::type cap;
  boost::property_map<Graph, boost::edge_reverse_t>::type rev;
  explicit FlowGraph(std::size_t n) : g(n) {
    cap = boost::get(boost::edge_capacity, g);
    rev = boost::get(boost::edge_reverse, g);
  }
  void add(std::size_t a, std::size_t b, double ab, double ba) {
    auto e1 = boost::add_edge(a, b, g).first;
    auto e2 = boost::add_edge(b, a, g).first;
    cap[e1] = ab;
    cap[e2] = ba;
    rev[e1] = e2;
    rev[e2] = e1;
  }
};

/// Relabels faces into connected components of equal label; returns the component count.
std::size_t components(const std::vector<std::array<int32_t, 3>>& adj, const std::vector<int32_t>& label,
                       std::vector<int32_t>& comp) {
  comp.assign(label.size(), -1);
  int32_t next = 0;
  std::vector<uint32_t> stack;
  for (std::size_t s = 0; s < label.size(); ++s) {
    if (comp[s] >= 0) continue;
    comp[s] = next;
    stack.assign(1, uint32_t(s));
    while (!stack.empty()) {
      uint32_t f = stack.back();
      stack.pop_back();
      for (int32_t g : adj[f])
        if (g >= 0 && comp[g] < 0 && label[g] == label[f]) {
          comp[g] = next;
          stack.push_back(uint32_t(g));
        }
    }
    ++next;
  }
  return std::size_t(next);
}

/// Per face: unit normal (zero for a degenerate face) and area.
struct FaceGeometry {
  std::vector<Vec3> normal;
  std::vector<double> area;
};

FaceGeometry face_geometry(const TriangleSoup& mesh) {
  const std::size_t nf = mesh.num_faces();
  FaceGeometry geo;
  auto& normal = geo.normal;
  auto& area = geo.area;
  normal.resize(nf);
  area.resize(nf);
  for (std::size_t f = 0; f < nf; ++f) {
    Vec3 a = triangle_area_vector(mesh.corner(f, 0), mesh.corner(f, 1), mesh.corner(f, 2));
    area[f] = 0.5 * norm(a);
    normal[f] = normalized(a);
  }
  return geo;
}

/// 1. Initial labels: segments where given (split into connected pieces), region growing by
/// normal (within `cos_join` of the growing chart's mean normal, largest faces first)
/// elsewhere. `count` receives the number of labels.
std::vector<int32_t> initial_labels(const FaceAdjacency& adj, const FaceGeometry& geo,
                                    const std::vector<int32_t>* face_segment, double cos_join, std::size_t& count) {
  const std::size_t nf = adj.size();
  const auto& normal = geo.normal;
  const auto& area = geo.area;
  std::vector<int32_t> label(nf, -1);
  int32_t next = 0;
  if (face_segment) {
    std::vector<int32_t> seg(nf);
    for (std::size_t f = 0; f < nf; ++f) seg[f] = (*face_segment)[f] >= 0 ? (*face_segment)[f] : -1 - int32_t(f);
    std::vector<int32_t> comp;
    components(adj, seg, comp);
    std::vector<int32_t> remap(nf, -1);
    for (std::size_t f = 0; f < nf; ++f)
      if ((*face_segment)[f] >= 0) {
        if (remap[comp[f]] < 0) remap[comp[f]] = next++;
        label[f] = remap[comp[f]];
      }
  }
  {
    std::vector<std::size_t> order(nf);
    std::iota(order.begin(), order.end(), std::size_t(0));
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return area[a] > area[b]; });
    std::deque<uint32_t> queue;
    for (std::size_t s : order) {
      if (label[s] >= 0) continue;
      int32_t l = next++;
      label[s] = l;
      Vec3 sum = normal[s] * area[s];
      Vec3 axis = normal[s];
      if (norm(axis) == 0) continue;
      queue.assign(1, uint32_t(s));
      while (!queue.empty()) {
        uint32_t f = queue.front();
        queue.pop_front();
        for (int32_t g : adj[f]) {
          if (g < 0 || label[g] >= 0 || norm(normal[g]) == 0) continue;
          if (dot(normal[g], axis) < cos_join) continue;
          label[g] = l;
          sum += normal[g] * area[g];
          axis = normalized(sum);
          queue.push_back(uint32_t(g));
        }
      }
    }
  }
  count = std::size_t(next);
  return label;
}

/// Per label: the area-weighted mean normal of its faces.
std::vector<Vec3> label_axes(const std::vector<int32_t>& label, const FaceGeometry& geo, std::size_t nl) {
  const std::size_t nf = label.size();
  const auto& normal = geo.normal;
  const auto& area = geo.area;
  std::vector<Vec3> axis(nl, Vec3{0, 0, 0});
  for (std::size_t f = 0; f < nf; ++f) axis[label[f]] += normal[f] * area[f];
  for (auto& a : axis) a = normalized(a);
  return axis;
}

/// 2. Boundary cleaning: one alpha-expansion sweep over the labels, each in a band of 2 rings
/// around its chart (data cost area * (1 - n·axis), infeasible below `cos_feasible`; Potts
/// smoothness chart_smoothness * mean edge length per metre of boundary).
void clean_chart_boundaries(const TriangleSoup& mesh, const FaceAdjacency& adj, const FaceGeometry& geo,
                            const std::vector<Vec3>& axis, double chart_smoothness, double cos_feasible,
                            std::vector<int32_t>& label) {
  const std::size_t nf = mesh.num_faces(), nl = axis.size();
  const auto& normal = geo.normal;
  const auto& area = geo.area;
  double mean_edge = 0;
  std::size_t ne = 0;
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      mean_edge += norm(mesh.corner(f, (k + 1) % 3) - mesh.corner(f, k));
      ++ne;
    }
  mean_edge = ne ? mean_edge / double(ne) : 0;
  const double lambda = chart_smoothness * mean_edge;
  auto edge_len = [&](std::size_t f, int k) { return norm(mesh.corner(f, (k + 1) % 3) - mesh.corner(f, k)); };
  const double kInf = 1e30;
  auto data = [&](std::size_t f, int32_t l) {
    double d = dot(normal[f], axis[l]);
    if (d < cos_feasible) return kInf;
    return area[f] * (1.0 - d);
  };
  // Faces per label, to find each band quickly.
  std::vector<std::vector<uint32_t>> members(nl);
  for (std::size_t f = 0; f < nf; ++f) members[label[f]].push_back(uint32_t(f));
  std::vector<int32_t> node(nf, -1);
  std::vector<uint32_t> band;
  for (int32_t alpha = 0; alpha < int32_t(nl); ++alpha) {
    band.clear();
    for (uint32_t f : members[alpha]) {
      if (label[f] != alpha) continue;
      for (int32_t g : adj[f])
        if (g >= 0 && label[g] != alpha && node[g] < 0) {
          node[g] = int32_t(band.size());
          band.push_back(uint32_t(g));
        }
    }
    if (band.empty()) continue;
    for (std::size_t i = 0, ring_end = band.size(); i < ring_end; ++i)
      for (int32_t g : adj[band[i]])
        if (g >= 0 && label[g] != alpha && node[g] < 0) {
          node[g] = int32_t(band.size());
          band.push_back(uint32_t(g));
        }
    const std::size_t n = band.size(), S = n, T = n + 1;
    FlowGraph fg(n + 2);
    std::vector<double> keep(n, 0), go(n, 0);  // unary: cost of keeping, cost of switching to alpha
    for (std::size_t i = 0; i < n; ++i) {
      uint32_t f = band[i];
      keep[i] += data(f, label[f]) >= kInf ? 0.0 : data(f, label[f]);
      go[i] += data(f, alpha);
      for (int k = 0; k < 3; ++k) {
        int32_t g = adj[f][k];
        if (g < 0) continue;
        double V = lambda * edge_len(f, k);
        if (node[g] >= 0) {
          if (uint32_t(g) < f) continue;  // each band edge once
          // Potts pair (x=0 keep, 1 alpha): A=E00, B=E01, C=E10, D=E11.
          double A = label[f] != label[g] ? V : 0.0, B = V, C = V, D = 0.0;
          std::size_t j = std::size_t(node[g]);
          go[i] += C - A;
          go[j] += D - C;
          double w = B + C - A - D;  // >= 0, cut when f keeps and g switches
          fg.add(i, j, w, 0.0);
        } else {
          // Fixed neighbour (alpha or outside the band).
          keep[i] += label[f] != label[g] ? V : 0.0;
          go[i] += alpha != label[g] ? V : 0.0;
        }
      }
    }
    for (std::size_t i = 0; i < n; ++i) {
      double m = std::min(keep[i], go[i]);
      double cs = go[i] - m, ct = keep[i] - m;  // s->i cut when i switches, i->t when it keeps
      fg.add(S, i, std::min(cs, 1e20), 0.0);
      fg.add(i, T, std::min(ct, 1e20), 0.0);
    }
    boost::boykov_kolmogorov_max_flow(fg.g, S, T);
    auto colour = boost::get(boost::vertex_color, fg.g);
    for (std::size_t i = 0; i < n; ++i) {
      uint32_t f = band[i];
      bool source_side = boost::get(colour, i) == boost::black_color;
      if (!source_side && go[i] < kInf * 0.5) {
        label[f] = alpha;
        members[alpha].push_back(f);
      }
      node[f] = -1;
    }
  }
}

/// 3. Connected components of equal label, numbered densely; single faces with a compatible
/// neighbour chart (normals within `cos_feasible`) join it.
std::vector<int32_t> chart_components(const FaceAdjacency& adj, const std::vector<Vec3>& normal,
                                      const std::vector<int32_t>& label, double cos_feasible) {
  const std::size_t nf = label.size();
  std::vector<int32_t> comp;
  std::size_t nc = components(adj, label, comp);
  std::vector<int> size(nc, 0);
  for (int32_t c : comp) ++size[c];
  for (std::size_t f = 0; f < nf; ++f) {
    if (size[comp[f]] != 1) continue;
    int32_t best = -1;
    double bd = cos_feasible;
    for (int32_t g : adj[f])
      if (g >= 0 && size[comp[g]] > 1 && dot(normal[f], normal[g]) > bd) {
        bd = dot(normal[f], normal[g]);
        best = g;
      }
    if (best >= 0) {
      --size[comp[f]];
      comp[f] = comp[best];
      ++size[comp[f]];
    }
  }
  // Renumber densely.
  std::vector<int32_t> remap(nc, -1);
  int32_t k = 0;
  for (auto& c : comp) {
    if (remap[c] < 0) remap[c] = k++;
    c = remap[c];
  }
  return comp;
}

}  // namespace

std::vector<int32_t> make_charts(const TriangleSoup& mesh, const TextureParams& params,
                                 const std::vector<int32_t>* face_segment) {
  const std::vector<uint32_t> weld = tex::weld_exact(mesh, nullptr);
  return tex::make_charts(mesh, weld, face_adjacency(mesh, &weld, params.threads), params, face_segment);
}

std::vector<int32_t> tex::make_charts(const TriangleSoup& mesh, const std::vector<uint32_t>& weld,
                                      const FaceAdjacency& adj, const TextureParams& params,
                                      const std::vector<int32_t>* face_segment) {
  const std::size_t nf = mesh.num_faces();
  if (face_segment && face_segment->size() != nf)
    throw UsageError("texture: face_segment has " + std::to_string(face_segment->size()) + " entries for " +
                     std::to_string(nf) + " faces");
  if (!(params.chart_angle_deg > 0 && params.chart_angle_deg < 90))
    throw UsageError("texture: chart angle must be in (0, 90) degrees");
  if (adj.size() != nf) throw UsageError("texture: the adjacency does not match the mesh");
  const FaceGeometry geo = face_geometry(mesh);
  const double cos_join = std::cos(params.chart_angle_deg * M_PI / 180.0);
  const double cos_feasible = std::cos(std::min(89.0, params.chart_angle_deg + 20.0) * M_PI / 180.0);
  std::size_t nl = 0;
  std::vector<int32_t> label = initial_labels(adj, geo, face_segment, cos_join, nl);
  const std::vector<Vec3> axis = label_axes(label, geo, nl);
  if (params.chart_smoothness > 0 && nl > 1)
    clean_chart_boundaries(mesh, adj, geo, axis, params.chart_smoothness, cos_feasible, label);
  return chart_components(adj, geo.normal, label, cos_feasible);
}

}  // namespace owt
