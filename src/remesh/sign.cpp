/// Sign estimation for the unsigned narrow band (no OpenVDB here).
///
/// plane_vote (default): for a query point, the k nearest faces (exact point-triangle distance,
/// found through a uniform grid of face boxes) vote on the surface normal: the sign-blind
/// principal axis of their normals, oriented by the area-weighted majority, so a minority of
/// flipped faces cannot turn it; faces far from that axis (walls next to a roof edge, slivers)
/// are dropped; a plane is fitted to the remaining faces (through their centroids, or through
/// their points nearest to the query with weights tapering to zero at the k-th face: PlaneFit);
/// the value is the signed distance to that plane. Two overlapping noisy sheets give one fitted
/// plane between them, hence ONE zero crossing.
///
/// winding_number: every face is first re-oriented to agree with the voted normal at its
/// centroid; then the generalized winding number w of the open soup is evaluated with a
/// bounding volume tree (dipole far field, exact solid angles near). Just above an open sheet
/// w ~ -1/2, just below w ~ +1/2; the value is sign(-w) * unsigned distance.
#include "remesh/remesh_internal.hpp"

#include <Eigen/Eigenvalues>
#include <owt/log.hpp>
#include <tbb/parallel_for.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace owt::remesh_detail {
namespace {

struct FaceRec {
  F3 a, b, c;   // corners
  F3 cen;       // centroid
  F3 n;         // unit normal (as stored in the soup)
  float area;
  F3 lo, hi;    // bbox
};

inline F3 sub(const F3& a, const F3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline float dot3(const F3& a, const F3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
inline F3 cross3(const F3& a, const F3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

/// The point of triangle abc closest to p (by Voronoi regions; Ericson, Real-Time Collision
/// Detection, 5.1.5).
F3 closest_on_triangle(const F3& p, const F3& a, const F3& b, const F3& c) {
  F3 ab = sub(b, a), ac = sub(c, a), ap = sub(p, a);
  float d1 = dot3(ab, ap), d2 = dot3(ac, ap);
  if (d1 <= 0 && d2 <= 0) return a;
  F3 bp = sub(p, b);
  float d3 = dot3(ab, bp), d4 = dot3(ac, bp);
  if (d3 >= 0 && d4 <= d3) return b;
  float vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    float v = d1 / (d1 - d3);
    return {a[0] + v * ab[0], a[1] + v * ab[1], a[2] + v * ab[2]};
  }
  F3 cp = sub(p, c);
  float d5 = dot3(ab, cp), d6 = dot3(ac, cp);
  if (d6 >= 0 && d5 <= d6) return c;
  float vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    float w = d2 / (d2 - d6);
    return {a[0] + w * ac[0], a[1] + w * ac[1], a[2] + w * ac[2]};
  }
  float va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    float w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {b[0] + w * (c[0] - b[0]), b[1] + w * (c[1] - b[1]), b[2] + w * (c[2] - b[2])};
  }
  float denom = 1.f / (va + vb + vc);
  float v = vb * denom, w = vc * denom;
  return {a[0] + ab[0] * v + ac[0] * w, a[1] + ab[1] * v + ac[1] * w, a[2] + ab[2] * v + ac[2] * w};
}

/// Squared distance from p to triangle abc.
inline float point_tri_dist2(const F3& p, const F3& a, const F3& b, const F3& c) {
  const F3 d = sub(p, closest_on_triangle(p, a, b, c));
  return dot3(d, d);
}

inline float box_dist2(const F3& p, const F3& lo, const F3& hi) {
  float d2 = 0;
  for (int i = 0; i < 3; ++i) {
    float d = std::max({lo[i] - p[i], 0.f, p[i] - hi[i]});
    d2 += d * d;
  }
  return d2;
}

std::vector<FaceRec> make_faces(const CentredSoup& s) {
  std::vector<FaceRec> f(s.tris.size());
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, f.size(), 4096), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      FaceRec& R = f[i];
      R.a = s.pos[s.tris[i][0]];
      R.b = s.pos[s.tris[i][1]];
      R.c = s.pos[s.tris[i][2]];
      F3 nn = cross3(sub(R.b, R.a), sub(R.c, R.a));
      float l = std::sqrt(dot3(nn, nn));
      R.area = 0.5f * l;
      R.n = l > 0 ? F3{nn[0] / l, nn[1] / l, nn[2] / l} : F3{0, 0, 0};
      for (int k = 0; k < 3; ++k) {
        R.cen[k] = (R.a[k] + R.b[k] + R.c[k]) / 3.f;
        R.lo[k] = std::min({R.a[k], R.b[k], R.c[k]});
        R.hi[k] = std::max({R.a[k], R.b[k], R.c[k]});
      }
    }
  });
  return f;
}

/// Uniform grid over face boxes, CSR by sorted cell key.
class FaceGrid {
 public:
  using Range = std::pair<std::array<int, 3>, std::array<int, 3>>;  ///< inclusive cell range

  /// Cells of size `cell` (world units) holding every face whose box overlaps them.
  FaceGrid(const std::vector<FaceRec>& faces, float cell)
      : FaceGrid(faces.size(), [&](std::size_t i) { return box_range(faces[i], cell); }) {
    cell_ = cell;
  }
  /// Face i registered in the integer cells `range(i)` (for grids in other units, e.g. leaves).
  template <class RangeFn>
  FaceGrid(std::size_t nfaces, const RangeFn& range) {
    std::vector<std::size_t> off(nfaces + 1, 0);
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nfaces, 4096), [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        auto [l, h] = range(i);
        off[i + 1] = std::size_t(h[0] - l[0] + 1) * (h[1] - l[1] + 1) * (h[2] - l[2] + 1);
      }
    });
    std::partial_sum(off.begin(), off.end(), off.begin());
    std::vector<std::pair<uint64_t, uint32_t>> kv(off.back());
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nfaces, 4096), [&](const auto& r) {
      for (std::size_t i = r.begin(); i < r.end(); ++i) {
        auto [l, h] = range(i);
        std::size_t o = off[i];
        for (int z = l[2]; z <= h[2]; ++z)
          for (int y = l[1]; y <= h[1]; ++y)
            for (int x = l[0]; x <= h[0]; ++x) kv[o++] = {key(x, y, z), uint32_t(i)};
      }
    });
    tbb::parallel_sort(kv.begin(), kv.end());
    faces_.resize(kv.size());
    for (std::size_t i = 0; i < kv.size(); ++i) {
      faces_[i] = kv[i].second;
      if (i == 0 || kv[i].first != kv[i - 1].first) {
        keys_.push_back(kv[i].first);
        begin_.push_back(uint32_t(i));
      }
    }
    begin_.push_back(uint32_t(kv.size()));
  }

  /// Non-empty cells, in ascending (x, y, z) order: their integer coordinates and faces.
  std::size_t cells() const { return keys_.size(); }
  std::array<int, 3> cell_coord(std::size_t c) const {
    const uint64_t k = keys_[c];
    return {int((k >> 42) & 0x1fffff) - (1 << 20), int((k >> 21) & 0x1fffff) - (1 << 20), int(k & 0x1fffff) - (1 << 20)};
  }
  const uint32_t* cell_begin(std::size_t c) const { return faces_.data() + begin_[c]; }
  const uint32_t* cell_end(std::size_t c) const { return faces_.data() + begin_[c + 1]; }

  /// Appends to `out` every face registered in a cell overlapping [lo, hi] (may repeat).
  void gather(const F3& lo, const F3& hi, std::vector<uint32_t>& out) const {
    int l[3], h[3];
    for (int k = 0; k < 3; ++k) {
      l[k] = int(std::floor(lo[k] / cell_));
      h[k] = int(std::floor(hi[k] / cell_));
    }
    for (int z = l[2]; z <= h[2]; ++z)
      for (int y = l[1]; y <= h[1]; ++y)
        for (int x = l[0]; x <= h[0]; ++x) {
          uint64_t k = key(x, y, z);
          auto it = std::lower_bound(keys_.begin(), keys_.end(), k);
          if (it == keys_.end() || *it != k) continue;
          std::size_t c = std::size_t(it - keys_.begin());
          out.insert(out.end(), faces_.begin() + begin_[c], faces_.begin() + begin_[c + 1]);
        }
  }

 private:
  static uint64_t key(int x, int y, int z) {
    auto u = [](int v) { return uint64_t(uint32_t(v + (1 << 20)) & 0x1fffffu); };
    return u(x) << 42 | u(y) << 21 | u(z);
  }
  static Range box_range(const FaceRec& f, float cell) {
    std::array<int, 3> l, h;
    for (int k = 0; k < 3; ++k) {
      l[k] = int(std::floor(f.lo[k] / cell));
      h[k] = int(std::floor(f.hi[k] / cell));
    }
    return {l, h};
  }
  float cell_ = 1;  ///< world size of a cell, for gather()
  std::vector<uint64_t> keys_;
  std::vector<uint32_t> begin_;
  std::vector<uint32_t> faces_;
};

/// Candidate faces of one block, copied into contiguous arrays (structure of arrays for the box
/// test, corners packed for the exact test) so the per-point loop streams through memory.
struct Candidates {
  std::vector<float> lx, ly, lz, hx, hy, hz;
  std::vector<F3> a, b, c;
  std::vector<uint32_t> id;
  void clear() {
    for (auto* v : {&lx, &ly, &lz, &hx, &hy, &hz}) v->clear();
    a.clear();
    b.clear();
    c.clear();
    id.clear();
  }
  void add(const FaceRec& f, uint32_t fi) {
    lx.push_back(f.lo[0]); ly.push_back(f.lo[1]); lz.push_back(f.lo[2]);
    hx.push_back(f.hi[0]); hy.push_back(f.hi[1]); hz.push_back(f.hi[2]);
    a.push_back(f.a); b.push_back(f.b); c.push_back(f.c);
    id.push_back(fi);
  }
  std::size_t size() const { return id.size(); }
};

/// k nearest faces of p among the candidates (sorted by exact distance), pruned by box distance.
struct Knn {
  std::vector<std::pair<float, uint32_t>> best;
  std::vector<float> lb;
  /// `start_d2` <= max_d2: a known upper bound of the k-th nearest squared distance (or max_d2).
  void run(const F3& p, const Candidates& C, int k, float max_d2, float start_d2) {
    best.clear();
    const std::size_t n = C.size();
    lb.resize(n);
    const float px = p[0], py = p[1], pz = p[2];
    {  // box lower bounds, written so that the compiler vectorizes the loop
      const float* __restrict lx = C.lx.data();
      const float* __restrict ly = C.ly.data();
      const float* __restrict lz = C.lz.data();
      const float* __restrict hx = C.hx.data();
      const float* __restrict hy = C.hy.data();
      const float* __restrict hz = C.hz.data();
      float* __restrict out = lb.data();
      for (std::size_t i = 0; i < n; ++i) {
        float dx = lx[i] - px, ex = px - hx[i];
        float dy = ly[i] - py, ey = py - hy[i];
        float dz = lz[i] - pz, ez = pz - hz[i];
        dx = dx > ex ? dx : ex;
        dy = dy > ey ? dy : ey;
        dz = dz > ez ? dz : ez;
        dx = dx > 0.f ? dx : 0.f;
        dy = dy > 0.f ? dy : 0.f;
        dz = dz > 0.f ? dz : 0.f;
        out[i] = dx * dx + dy * dy + dz * dz;
      }
    }
    float worst = start_d2;
    for (std::size_t i = 0; i < n; ++i) {
      if (lb[i] >= worst) continue;
      float d2 = point_tri_dist2(p, C.a[i], C.b[i], C.c[i]);
      if (d2 >= worst) continue;
      std::pair<float, uint32_t> e{d2, C.id[i]};
      auto it = std::upper_bound(best.begin(), best.end(), e);
      best.insert(it, e);
      if (int(best.size()) > k) best.pop_back();
      if (int(best.size()) == k) worst = best.back().first;
    }
  }
};

struct Vote {
  F3 axis{0, 0, 0};    // oriented voted normal
  F3 centre{0, 0, 0};  // plane point
  F3 normal{0, 0, 0};  // plane normal (oriented like axis)
  bool ok = false;
};

/// The robust normal vote and plane fit over the selected faces (sorted by squared distance).
/// Without `nearest_to`, the plane goes through the inliers' centroids with area weights
/// (PlaneFit::centroids); with it, through the inliers' points nearest to that query point, and
/// every weight (vote, normal fit, centre) also falls as (1 - d²/d_k²)² towards the k-th face,
/// so that a face entering or leaving the k nearest barely moves the plane
/// (PlaneFit::nearest_points).
Vote vote_plane(const std::vector<std::pair<float, uint32_t>>& sel, const std::vector<FaceRec>& F,
                float cos_out, float area_cap, const F3* nearest_to = nullptr) {
  Vote v;
  if (sel.empty()) return v;
  const float dk2 = sel.back().first;
  const bool tapered = nearest_to && dk2 > 0 && sel.front().first < dk2;
  auto weight = [&](const std::pair<float, uint32_t>& s) {
    float w = std::min(F[s.second].area, area_cap);
    if (tapered) {
      const float t = std::max(1.f - s.first / dk2, 0.03f);  // never 0: a lone inlier still counts
      w *= t * t;
    }
    return w;
  };
  Eigen::Matrix3f M = Eigen::Matrix3f::Zero();
  for (auto& s : sel) {
    const FaceRec& f = F[s.second];
    float w = weight(s);
    Eigen::Vector3f n(f.n[0], f.n[1], f.n[2]);
    M += w * n * n.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3f> es;
  es.computeDirect(M);
  Eigen::Vector3f e = es.eigenvectors().col(2);
  float vote = 0;
  for (auto& s : sel) {
    const FaceRec& f = F[s.second];
    float d = f.n[0] * e[0] + f.n[1] * e[1] + f.n[2] * e[2];
    vote += weight(s) * (d >= 0 ? 1.f : -1.f);
  }
  if (vote < 0) e = -e;
  // Inliers: normal within the outlier cone of +-e.
  Eigen::Vector3f c = Eigen::Vector3f::Zero(), cq = Eigen::Vector3f::Zero();
  float wsum = 0;
  int nin = 0;
  for (auto& s : sel) {
    const FaceRec& f = F[s.second];
    float d = std::fabs(f.n[0] * e[0] + f.n[1] * e[1] + f.n[2] * e[2]);
    if (d < cos_out) continue;
    float w = weight(s);
    c += w * Eigen::Vector3f(f.cen[0], f.cen[1], f.cen[2]);
    if (nearest_to) {
      const F3 q = closest_on_triangle(*nearest_to, f.a, f.b, f.c);
      cq += w * Eigen::Vector3f(q[0], q[1], q[2]);
    }
    wsum += w;
    ++nin;
  }
  if (nin == 0 || wsum <= 0) return v;
  c /= wsum;
  cq /= wsum;
  Eigen::Vector3f m = e;
  if (nin >= 4) {
    Eigen::Matrix3f C = Eigen::Matrix3f::Zero();
    for (auto& s : sel) {
      const FaceRec& f = F[s.second];
      float d = std::fabs(f.n[0] * e[0] + f.n[1] * e[1] + f.n[2] * e[2]);
      if (d < cos_out) continue;
      Eigen::Vector3f q = Eigen::Vector3f(f.cen[0], f.cen[1], f.cen[2]) - c;
      C += weight(s) * q * q.transpose();
    }
    es.computeDirect(C);
    Eigen::Vector3f ev = es.eigenvalues();
    Eigen::Vector3f fit = es.eigenvectors().col(0);
    // Accept the fitted plane only when the centroids spread in 2D and it agrees with the vote.
    if (ev[1] > 0 && ev[0] < 0.2f * ev[1] && std::fabs(fit.dot(e)) >= cos_out)
      m = fit.dot(e) >= 0 ? fit : Eigen::Vector3f(-fit);
  }
  v.axis = {e[0], e[1], e[2]};
  if (nearest_to) c = cq;
  v.centre = {c[0], c[1], c[2]};
  v.normal = {m[0], m[1], m[2]};
  v.ok = true;
  return v;
}

/// Runs `fn(point index, knn result)` for every query point, block by block.
template <class Fn>
void for_each_knn(const std::vector<FaceRec>& F, const FaceGrid& grid, const std::vector<F3>& pts,
                  const std::vector<uint32_t>& block_begin, const std::vector<float>* udf,
                  float base_radius, int k, Fn&& fn) {
  std::size_t nblocks = block_begin.empty() ? 0 : block_begin.size() - 1;
  Progress progress("remesh: sign", nblocks);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nblocks, 4), [&](const auto& r) {
    std::vector<uint32_t> cand;
    std::vector<std::pair<float, uint32_t>> order;
    Candidates C;
    Knn knn;
    for (std::size_t b = r.begin(); b < r.end(); ++b) {
      uint32_t p0 = block_begin[b], p1 = block_begin[b + 1];
      if (p0 == p1) continue;
      F3 lo = pts[p0], hi = pts[p0];
      float umax = 0;
      for (uint32_t i = p0; i < p1; ++i) {
        for (int a = 0; a < 3; ++a) {
          lo[a] = std::min(lo[a], pts[i][a]);
          hi[a] = std::max(hi[a], pts[i][a]);
        }
        if (udf) umax = std::max(umax, (*udf)[i]);
      }
      float R = base_radius + umax;
      F3 glo = {lo[0] - R, lo[1] - R, lo[2] - R}, ghi = {hi[0] + R, hi[1] + R, hi[2] + R};
      cand.clear();
      grid.gather(glo, ghi, cand);
      std::sort(cand.begin(), cand.end());
      cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
      // Keep faces whose box meets the grown block box; nearest to the block centre first.
      F3 mid = {(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2};
      order.clear();
      for (uint32_t fi : cand) {
        const FaceRec& f = F[fi];
        bool meets = true;
        for (int a = 0; a < 3; ++a) meets = meets && f.hi[a] >= glo[a] && f.lo[a] <= ghi[a];
        if (meets) order.push_back({box_dist2(mid, f.lo, f.hi), fi});
      }
      std::sort(order.begin(), order.end());
      C.clear();
      for (auto& o : order) C.add(F[o.second], o.second);
      const float maxd2 = R * R;
      // Consecutive points are close: the k-th nearest distance of the previous point plus the
      // distance between them bounds this point's (triangle inequality), which prunes the
      // search from its first candidate on. Same neighbours as an unbounded search.
      float prev_dk = -1;
      F3 prev{0, 0, 0};
      for (uint32_t i = p0; i < p1; ++i) {
        const F3& p = pts[i];
        float start = maxd2;
        if (prev_dk >= 0) {
          const F3 d = sub(p, prev);
          const float b = prev_dk + std::sqrt(dot3(d, d));
          start = std::min(maxd2, b * b * 1.0001f + 1e-12f);
        }
        knn.run(p, C, k, maxd2, start);
        if (int(knn.best.size()) < k && start < maxd2) knn.run(p, C, k, maxd2, maxd2);
        prev = p;
        prev_dk = int(knn.best.size()) == k ? std::sqrt(knn.best.back().first) : -1.f;
        fn(i, knn.best);
      }
    }
    progress.advance(r.size());
  });
}

// ---------------------------------------------------------------- winding numbers
struct WNode {
  F3 lo, hi;
  F3 cen;       // area-weighted centroid
  F3 nsum;      // sum of area vectors (area * unit normal)
  float radius;  // max distance from cen to the box corners
  uint32_t first, count;  // leaf range into the permuted face order
  int32_t left = -1, right = -1;
};

class WindingTree {
 public:
  WindingTree(const std::vector<FaceRec>& F, const std::vector<float>& orient) : F_(F), o_(orient) {
    idx_.resize(F.size());
    std::iota(idx_.begin(), idx_.end(), 0u);
    nodes_.reserve(2 * F.size() / kLeaf + 2);
    if (!F.empty()) build(0, uint32_t(F.size()));
  }

  /// Generalized winding number at p (faces oriented by o_).
  float winding(const F3& p) const {
    if (nodes_.empty()) return 0;
    double w = 0;
    int stack[128];
    int sp = 0;
    stack[sp++] = 0;
    while (sp) {
      const WNode& nd = nodes_[stack[--sp]];
      F3 d = sub(nd.cen, p);
      float dist2 = dot3(d, d);
      if (dist2 > (kBeta * nd.radius) * (kBeta * nd.radius)) {
        float dist = std::sqrt(dist2);
        w += dot3(d, nd.nsum) / (dist2 * dist);  // dipole: (c-p).N / |c-p|^3, times 1/4pi later
        continue;
      }
      if (nd.left < 0) {
        for (uint32_t k = nd.first; k < nd.first + nd.count; ++k) {
          uint32_t fi = idx_[k];
          w += o_[fi] * solid_angle(p, F_[fi]);
        }
        continue;
      }
      if (sp + 2 > 128) continue;  // cannot happen for a balanced tree
      stack[sp++] = nd.left;
      stack[sp++] = nd.right;
    }
    return float(w / (4.0 * M_PI));
  }

 private:
  static constexpr uint32_t kLeaf = 8;
  static constexpr float kBeta = 2.0f;

  static double solid_angle(const F3& p, const FaceRec& f) {
    // Van Oosterom & Strackee; positive when p sees the back of the face (inside of a closed
    // outward-oriented surface), so w = 1 inside.
    double a[3], b[3], c[3];
    for (int k = 0; k < 3; ++k) {
      a[k] = double(f.a[k]) - p[k];
      b[k] = double(f.b[k]) - p[k];
      c[k] = double(f.c[k]) - p[k];
    }
    double la = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
    double lb = std::sqrt(b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
    double lc = std::sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    double det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
                 a[2] * (b[0] * c[1] - b[1] * c[0]);
    double ab = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    double bc = b[0] * c[0] + b[1] * c[1] + b[2] * c[2];
    double ca = c[0] * a[0] + c[1] * a[1] + c[2] * a[2];
    double den = la * lb * lc + ab * lc + bc * la + ca * lb;
    return 2.0 * std::atan2(det, den);
  }

  int build(uint32_t first, uint32_t count) {
    int id = int(nodes_.size());
    nodes_.emplace_back();
    WNode nd;
    nd.first = first;
    nd.count = count;
    nd.lo = {INFINITY, INFINITY, INFINITY};
    nd.hi = {-INFINITY, -INFINITY, -INFINITY};
    double cs[3] = {0, 0, 0}, ns[3] = {0, 0, 0}, as = 0;
    for (uint32_t k = first; k < first + count; ++k) {
      const FaceRec& f = F_[idx_[k]];
      for (int a = 0; a < 3; ++a) {
        nd.lo[a] = std::min(nd.lo[a], f.lo[a]);
        nd.hi[a] = std::max(nd.hi[a], f.hi[a]);
        cs[a] += double(f.area) * f.cen[a];
        ns[a] += double(o_[idx_[k]]) * f.area * f.n[a];
      }
      as += f.area;
    }
    for (int a = 0; a < 3; ++a) {
      nd.cen[a] = as > 0 ? float(cs[a] / as) : 0.5f * (nd.lo[a] + nd.hi[a]);
      nd.nsum[a] = float(ns[a]);
    }
    float r2 = 0;
    for (int cx = 0; cx < 2; ++cx)
      for (int cy = 0; cy < 2; ++cy)
        for (int cz = 0; cz < 2; ++cz) {
          F3 q = {cx ? nd.hi[0] : nd.lo[0], cy ? nd.hi[1] : nd.lo[1], cz ? nd.hi[2] : nd.lo[2]};
          F3 d = sub(q, nd.cen);
          r2 = std::max(r2, dot3(d, d));
        }
    nd.radius = std::sqrt(r2);
    if (count > kLeaf) {
      int axis = 0;
      for (int a = 1; a < 3; ++a)
        if (nd.hi[a] - nd.lo[a] > nd.hi[axis] - nd.lo[axis]) axis = a;
      uint32_t mid = first + count / 2;
      std::nth_element(idx_.begin() + first, idx_.begin() + mid, idx_.begin() + first + count,
                       [&](uint32_t x, uint32_t y) { return F_[x].cen[axis] < F_[y].cen[axis]; });
      nd.left = build(first, mid - first);
      nd.right = build(mid, first + count - mid);
    }
    nodes_[id] = nd;
    return id;
  }

  const std::vector<FaceRec>& F_;
  const std::vector<float>& o_;
  std::vector<uint32_t> idx_;
  std::vector<WNode> nodes_;
};

}  // namespace

Band make_band(const CentredSoup& soup, double voxel, double limit) {
  Band band;
  if (soup.tris.empty()) {
    band.q.block_begin.push_back(0);
    return band;
  }
  const std::vector<FaceRec> F = make_faces(soup);
  const float h = float(voxel), inv_h = float(1.0 / voxel), lim = float(limit), lim2 = lim * lim;
  // Voxel index range of the face box grown by the limit (one voxel of slack for rounding).
  auto vrange = [&](const FaceRec& f, int k) {
    return std::pair<int, int>{int(std::floor((f.lo[k] - lim) * inv_h)), int(std::ceil((f.hi[k] + lim) * inv_h))};
  };
  // Every leaf (8^3 voxels) a grown face box overlaps, with its faces.
  const FaceGrid leaves(F.size(), [&](std::size_t i) {
    FaceGrid::Range r;
    for (int k = 0; k < 3; ++k) {
      auto [a, b] = vrange(F[i], k);
      r.first[k] = a >> 3;  // arithmetic shift: floor division for negative indices too
      r.second[k] = b >> 3;
    }
    return r;
  });
  const std::size_t nleaves = leaves.cells();

  // Per leaf: minimum exact distance over its faces, voxel by voxel inside each grown face box;
  // the distance to the face's plane bounds the exact distance from below and prunes most tests.
  std::vector<std::vector<std::pair<uint16_t, float>>> found(nleaves);
  std::vector<std::array<int32_t, 3>> origin(nleaves);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nleaves, 8), [&](const auto& r) {
    float d2[512];
    for (std::size_t l = r.begin(); l < r.end(); ++l) {
      const std::array<int, 3> c = leaves.cell_coord(l);
      const std::array<int32_t, 3> o = {c[0] * 8, c[1] * 8, c[2] * 8};
      origin[l] = o;
      std::fill(d2, d2 + 512, lim2);
      for (const uint32_t* fi = leaves.cell_begin(l); fi != leaves.cell_end(l); ++fi) {
        const FaceRec& f = F[*fi];
        int lo[3], hi[3];
        for (int k = 0; k < 3; ++k) {
          auto [a, b] = vrange(f, k);
          lo[k] = std::max(a, o[k]);
          hi[k] = std::min(b, o[k] + 7);
        }
        const float poff = dot3(f.n, f.a);
        for (int x = lo[0]; x <= hi[0]; ++x) {
          const float px = float(x) * h;
          const float bx = std::max({f.lo[0] - px, px - f.hi[0], 0.f});
          for (int y = lo[1]; y <= hi[1]; ++y) {
            const float py = float(y) * h;
            const float by = std::max({f.lo[1] - py, py - f.hi[1], 0.f});
            const float bxy = bx * bx + by * by;
            const float sxy = f.n[0] * px + f.n[1] * py - poff;
            float* row = d2 + ((x - o[0]) << 6) + ((y - o[1]) << 3);
            for (int z = lo[2]; z <= hi[2]; ++z) {
              const float pz = float(z) * h;
              const float s = sxy + f.n[2] * pz;
              const float bz = std::max({f.lo[2] - pz, pz - f.hi[2], 0.f});
              float& cur = row[z - o[2]];
              // Lower bounds of the exact distance: to the face's plane and to its box.
              if (s * s >= cur || bxy + bz * bz >= cur) continue;
              const float dd = point_tri_dist2({px, py, pz}, f.a, f.b, f.c);
              if (dd < cur) cur = dd;
            }
          }
        }
      }
      auto& out = found[l];
      for (int i = 0; i < 512; ++i)
        if (d2[i] < lim2) out.push_back({uint16_t(i), std::sqrt(d2[i])});
    }
  });
  // Flatten, dropping empty leaves.
  std::size_t np = 0, nl = 0;
  for (const auto& v : found) {
    np += v.size();
    nl += !v.empty();
  }
  band.q.points.resize(np);
  band.q.udf.resize(np);
  band.offset.resize(np);
  band.leaf_origin.reserve(nl);
  band.q.block_begin.reserve(nl + 1);
  std::vector<std::size_t> first(nleaves, 0);
  std::size_t p = 0;
  for (std::size_t l = 0; l < nleaves; ++l) {
    first[l] = p;
    if (found[l].empty()) continue;
    band.leaf_origin.push_back(origin[l]);
    band.q.block_begin.push_back(uint32_t(p));
    p += found[l].size();
  }
  band.q.block_begin.push_back(uint32_t(p));
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nleaves, 64), [&](const auto& r) {
    for (std::size_t l = r.begin(); l < r.end(); ++l) {
      std::size_t i = first[l];
      const auto& o = origin[l];
      for (const auto& [off, d] : found[l]) {
        const int x = o[0] + (off >> 6), y = o[1] + ((off >> 3) & 7), z = o[2] + (off & 7);
        band.q.points[i] = {float(x) * h, float(y) * h, float(z) * h};
        band.q.udf[i] = d;
        band.offset[i] = off;
        ++i;
      }
      found[l] = {};
    }
  });
  return band;
}

void estimate_signs(const CentredSoup& soup, const SignQueries& q, double voxel,
                    const RemeshParams& params, std::vector<float>& value) {
  value.assign(q.points.size(), std::numeric_limits<float>::quiet_NaN());
  if (soup.tris.empty() || q.points.empty()) return;
  std::vector<FaceRec> F = make_faces(soup);
  const float h = float(voxel);
  const float cell = 4 * h;
  FaceGrid grid(F, cell);
  const int k = std::max(3, params.sign_neighbours);
  const float cos_out = float(std::cos(params.outlier_angle_deg * M_PI / 180.0));
  const float area_cap = 4 * h * h;
  const float base_radius = 2 * h;
  const bool nearest = params.plane_fit == PlaneFit::nearest_points;

  if (params.sign == SignMethod::plane_vote) {
    for_each_knn(F, grid, q.points, q.block_begin, &q.udf, base_radius, k,
                 [&](uint32_t i, const std::vector<std::pair<float, uint32_t>>& sel) {
                   Vote v = vote_plane(sel, F, cos_out, area_cap, nearest ? &q.points[i] : nullptr);
                   if (!v.ok) return;
                   value[i] = dot3(sub(q.points[i], v.centre), v.normal);
                 });
    return;
  }

  // winding_number: orient every face like the vote at its centroid, then evaluate w.
  std::vector<F3> cen(F.size());
  for (std::size_t i = 0; i < F.size(); ++i) cen[i] = F[i].cen;
  std::vector<uint32_t> blocks;  // face centroids in grid-cell order for coherent queries
  std::vector<uint32_t> perm(F.size());
  std::iota(perm.begin(), perm.end(), 0u);
  auto ckey = [&](uint32_t i) {
    auto u = [&](float v) { return uint64_t(int64_t(std::floor(v / (8 * h))) + (1 << 20)) & 0x1fffff; };
    return u(cen[i][0]) << 42 | u(cen[i][1]) << 21 | u(cen[i][2]);
  };
  std::vector<uint64_t> keys(F.size());
  for (std::size_t i = 0; i < F.size(); ++i) keys[i] = ckey(uint32_t(i));
  tbb::parallel_sort(perm.begin(), perm.end(), [&](uint32_t a, uint32_t b) { return keys[a] < keys[b]; });
  std::vector<F3> cpts(F.size());
  for (std::size_t i = 0; i < F.size(); ++i) {
    cpts[i] = cen[perm[i]];
    if (i == 0 || keys[perm[i]] != keys[perm[i - 1]]) blocks.push_back(uint32_t(i));
  }
  blocks.push_back(uint32_t(F.size()));
  std::vector<float> orient(F.size(), 1.f);
  for_each_knn(F, grid, cpts, blocks, nullptr, base_radius, 2 * k,
               [&](uint32_t i, const std::vector<std::pair<float, uint32_t>>& sel) {
                 Vote v = vote_plane(sel, F, cos_out, area_cap);
                 uint32_t fi = perm[i];
                 if (v.ok && dot3(F[fi].n, v.axis) < 0) orient[fi] = -1.f;
               });
  WindingTree tree(F, orient);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, q.points.size(), 256), [&](const auto& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      float w = tree.winding(q.points[i]);
      float u = std::max(q.udf[i], 1e-4f * h);
      value[i] = w > 0 ? -u : u;
    }
  });
}

}  // namespace owt::remesh_detail
