/// Marching cubes case tables, generated at first use from the cube's combinatorics (no table is
/// typed in): on every cube face the zero crossings are paired into segments, either separating
/// or connecting the negative corners of an ambiguous face (chosen by the caller, per face, with
/// the asymptotic decider, so both cells sharing the face agree); the segments of the six faces
/// close into loops; each loop is one polygon of the surface, oriented so that the triangle
/// normals point to positive values. Because every face decision depends only on the face's
/// four values, neighbouring cells share their boundary segments and the union is a manifold.
#include "remesh/remesh_internal.hpp"

#include <cassert>
#include <mutex>

namespace owt::remesh_detail {

const int kMcEdgeCorner[12][2] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                                  {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};
const int kMcEdgeAxis[12] = {0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2};
const int kMcFaceCorner[6][4] = {{0, 4, 6, 2}, {1, 3, 7, 5}, {0, 1, 5, 4},
                                 {2, 6, 7, 3}, {0, 2, 3, 1}, {4, 5, 7, 6}};

namespace {

int edge_of(int c0, int c1) {
  for (int e = 0; e < 12; ++e)
    if ((kMcEdgeCorner[e][0] == c0 && kMcEdgeCorner[e][1] == c1) ||
        (kMcEdgeCorner[e][0] == c1 && kMcEdgeCorner[e][1] == c0))
      return e;
  return -1;
}

struct Tables {
  std::vector<McCase> cases;  // index = cube_case | connect_bits << 8
  unsigned edge_faces[12] = {};  // bit mask of the two faces containing edge e

  Tables() : cases(256 * 64) {
    for (int f = 0; f < 6; ++f)
      for (int i = 0; i < 4; ++i) {
        int e = edge_of(kMcFaceCorner[f][i], kMcFaceCorner[f][(i + 1) % 4]);
        assert(e >= 0);
        edge_faces[e] |= 1u << f;
      }
    for (unsigned cc = 0; cc < 256; ++cc)
      for (unsigned cb = 0; cb < 64; ++cb) build(cc, cb, cases[cc | cb << 8]);
  }

  void build(unsigned cc, unsigned cb, McCase& out) const {
    auto neg = [&](int c) { return (cc >> c) & 1u; };
    int next[12];
    for (int& n : next) n = -1;
    for (int f = 0; f < 6; ++f) {
      const int* q = kMcFaceCorner[f];
      int starts[2], ends[2], ns = 0, ne = 0;  // face-edge indices 0..3
      for (int i = 0; i < 4; ++i) {
        bool a = neg(q[i]), b = neg(q[(i + 1) % 4]);
        if (!a && b) starts[ns++] = i;  // walking CCW: positive -> negative
        if (a && !b) ends[ne++] = i;    // negative -> positive
      }
      auto cube_edge = [&](int i) { return edge_of(q[i], q[(i + 1) % 4]); };
      if (ns == 1) {
        next[cube_edge(starts[0])] = cube_edge(ends[0]);
      } else if (ns == 2) {
        bool connect = (cb >> f) & 1u;
        for (int s = 0; s < 2; ++s) {
          int i = starts[s];
          // separate negatives: the end right after the start; connect: the end right before.
          int j = connect ? (i + 3) % 4 : (i + 1) % 4;
          next[cube_edge(i)] = cube_edge(j);
        }
      }
    }
    bool used[12] = {};
    out.nloops = 0;
    for (int e = 0; e < 12; ++e) {
      if (next[e] < 0 || used[e]) continue;
      McLoop& L = out.loop[out.nloops++];
      L.n = 0;
      for (int x = e; !used[x]; x = next[x]) {
        used[x] = true;
        L.edge[L.n++] = static_cast<uint8_t>(x);
      }
      L.apex = L.n == 3 ? 0 : -1;
      for (int a = 0; L.n > 3 && a < L.n && L.apex < 0; ++a) {
        bool ok = true;
        for (int j = 0; j < L.n && ok; ++j) {
          if (j == a || j == (a + 1) % L.n || (j + 1) % L.n == a) continue;
          if (edge_faces[L.edge[a]] & edge_faces[L.edge[j]]) ok = false;
        }
        if (ok) L.apex = static_cast<int8_t>(a);
      }
    }
  }
};

const Tables& tables() {
  static const Tables t;
  return t;
}

}  // namespace

const McCase& mc_case(unsigned cube_case, unsigned connect_bits) {
  return tables().cases[(cube_case & 255u) | (connect_bits & 63u) << 8];
}

}  // namespace owt::remesh_detail
