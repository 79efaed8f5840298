/// Self-intersecting face pairs of a raw triangle soup (owt::count_self_intersecting_pairs), with
/// exact predicates: CGAL box_self_intersection_d over the face bounding boxes (Parallel_tag with
/// TBB), then per candidate pair an exact test with the filtered predicates of CGAL Epick. Vertices
/// are "shared" when they have the same index or the same position (unwelded duplicates, e.g.
/// across tiles). This is the only translation unit of the diagnose module that includes CGAL.
#ifndef CGAL_LINKED_WITH_TBB
#define CGAL_LINKED_WITH_TBB 1
#endif
#include <owt/diagnose.hpp>
#include <owt/error.hpp>

#include "diagnose/internal.hpp"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Intersections_3/Segment_3_Triangle_3.h>
#include <CGAL/Intersections_3/Triangle_3_Triangle_3.h>
#include <CGAL/box_intersection_d.h>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <cstdint>
#include <numeric>
#include <string>
#include <vector>

namespace owt {

namespace diagnose_detail {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using P3 = K::Point_3;

inline P3 to_cgal(const Vec3& p) { return P3(p.x, p.y, p.z); }

bool exactly_collinear(const Vec3& a, const Vec3& b, const Vec3& c) {
  return CGAL::collinear(to_cgal(a), to_cgal(b), to_cgal(c));
}

}  // namespace diagnose_detail

namespace {

using namespace diagnose_detail;

/// Axis-aligned box of one face for CGAL::box_self_intersection_d (closed boxes, exact doubles).
struct FaceBox {
  using NT = double;
  using ID = std::size_t;
  double lo[3], hi[3];
  uint32_t face;
  static int dimension() { return 3; }
  double min_coord(int d) const { return lo[d]; }
  double max_coord(int d) const { return hi[d]; }
  std::size_t id() const { return face; }
};

/// Faces prepared for the pair tests: canonical vertex ids (index of the first vertex with the
/// same position) per corner.
struct Prepared {
  const TriangleSoup* soup = nullptr;
  std::vector<Tri> canon;  ///< per face; only meaningful for faces with a box
  std::array<P3, 3> points(uint32_t f) const {
    const Tri& t = soup->triangles[f];
    const auto& X = soup->positions;
    return {to_cgal(X[t[0]]), to_cgal(X[t[1]]), to_cgal(X[t[2]])};
  }
};

/// Exact test of one candidate pair (non-degenerate faces a, b; a != b).
bool pair_intersects(const Prepared& pr, uint32_t fa, uint32_t fb) {
  const Tri& A = pr.canon[fa];
  const Tri& B = pr.canon[fb];
  const auto pa = pr.points(fa);
  const auto pb = pr.points(fb);
  int shared = 0, ia[3], ib[3];  // ia[s], ib[s]: corners of the s-th shared vertex in A and B
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (A[i] == B[j]) {
        ia[shared] = i;
        ib[shared] = j;
        ++shared;
      }
  if (shared == 3) return true;  // the same triangle (possibly through unwelded copies): overlap
  if (shared == 2) {
    // Shared edge pq: they overlap iff coplanar with the opposite corners on the same side of pq.
    const int a = 3 - ia[0] - ia[1], b = 3 - ib[0] - ib[1];
    const P3 &p = pa[ia[0]], &q = pa[ia[1]];
    if (CGAL::orientation(p, q, pa[a], pb[b]) != CGAL::COPLANAR) return false;
    return CGAL::coplanar_orientation(p, q, pa[a], pb[b]) == CGAL::POSITIVE;
  }
  if (shared == 1) {
    // Shared vertex p: they meet beyond p iff the edge opposite p of one meets the other triangle.
    const P3& p = pa[ia[0]];
    const P3 &a1 = pa[(ia[0] + 1) % 3], &a2 = pa[(ia[0] + 2) % 3];
    const P3 &b1 = pb[(ib[0] + 1) % 3], &b2 = pb[(ib[0] + 2) % 3];
    const CGAL::Orientation o1 = CGAL::orientation(p, a1, a2, b1);
    if (o1 != CGAL::COPLANAR && o1 == CGAL::orientation(p, a1, a2, b2)) return false;
    const CGAL::Orientation o2 = CGAL::orientation(p, b1, b2, a1);
    if (o2 != CGAL::COPLANAR && o2 == CGAL::orientation(p, b1, b2, a2)) return false;
    const K::Triangle_3 ta(p, a1, a2), tb(p, b1, b2);
    return CGAL::do_intersect(K::Segment_3(b1, b2), ta) || CGAL::do_intersect(K::Segment_3(a1, a2), tb);
  }
  return CGAL::do_intersect(K::Triangle_3(pa[0], pa[1], pa[2]), K::Triangle_3(pb[0], pb[1], pb[2]));
}

enum class BroadPhase { grid, cgal };

inline bool boxes_overlap(const FaceBox& a, const FaceBox& b) {
  return a.lo[0] <= b.hi[0] && b.lo[0] <= a.hi[0] && a.lo[1] <= b.hi[1] && b.lo[1] <= a.hi[1] &&
         a.lo[2] <= b.hi[2] && b.lo[2] <= a.hi[2];
}

/// The uniform grid of the broad phase: origin and inverse cell size, 21 bits of cell index per axis.
struct BoxGrid {
  Vec3 lo;
  double inv = 1.0;
  /// The cell index along axis d of coordinate v (clamped to the grid).
  uint32_t cell(double v, int d) const {
    const double c = std::floor((v - lo[d]) * inv);
    return static_cast<uint32_t>(std::min(std::max(c, 0.0), double((1 << 21) - 1)));
  }
  /// The key of cell (x, y, z).
  static uint64_t key(uint32_t x, uint32_t y, uint32_t z) {
    return (static_cast<uint64_t>(x) << 42) | (static_cast<uint64_t>(y) << 21) | z;
  }
};

/// Cell size: twice the median of the largest box extent (sampled), at least a tiny fraction
/// of the scene so that the cell indices fit in 21 bits per axis.
BoxGrid make_grid(const std::vector<FaceBox>& boxes) {
  const std::size_t n = boxes.size();
  Vec3 lo{INFINITY, INFINITY, INFINITY}, hi{-INFINITY, -INFINITY, -INFINITY};
  for (const FaceBox& b : boxes) {
    lo = cwise_min(lo, Vec3{b.lo[0], b.lo[1], b.lo[2]});
    hi = cwise_max(hi, Vec3{b.hi[0], b.hi[1], b.hi[2]});
  }
  std::vector<double> ext;
  const std::size_t stride = std::max<std::size_t>(1, n / 65536);
  for (std::size_t i = 0; i < n; i += stride) {
    const FaceBox& b = boxes[i];
    ext.push_back(std::max({b.hi[0] - b.lo[0], b.hi[1] - b.lo[1], b.hi[2] - b.lo[2]}));
  }
  std::nth_element(ext.begin(), ext.begin() + ext.size() / 2, ext.end());
  const double span = std::max({hi.x - lo.x, hi.y - lo.y, hi.z - lo.z});
  double h = 2.0 * ext[ext.size() / 2];
  h = std::max(h, span / double((1 << 21) - 2));
  if (!(h > 0)) h = 1.0;
  BoxGrid grid;
  grid.lo = lo;
  grid.inv = 1.0 / h;
  return grid;
}

/// One box entered in one grid cell.
struct CellEntry {
  uint64_t key;
  uint32_t box;
  bool operator<(const CellEntry& o) const { return key != o.key ? key < o.key : box < o.box; }
};

/// Entries (cell key, box index) of every box over at most max_cells cells, counted then filled
/// in parallel and sorted; the other boxes are marked in `large`.
std::vector<CellEntry> grid_entries(const BoxGrid& grid, const std::vector<FaceBox>& boxes, std::size_t max_cells,
                                    std::vector<char>& large) {
  const std::size_t n = boxes.size();
  std::vector<std::size_t> ncells(n + 1, 0);
  large.assign(n, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      const FaceBox& b = boxes[i];
      std::size_t c = 1;
      for (int d = 0; d < 3; ++d) c *= grid.cell(b.hi[d], d) - grid.cell(b.lo[d], d) + 1;
      if (c > max_cells) {
        large[i] = 1;
        c = 0;
      }
      ncells[i + 1] = c;
    }
  });
  for (std::size_t i = 0; i < n; ++i) ncells[i + 1] += ncells[i];
  std::vector<CellEntry> entries(ncells[n]);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i < r.end(); ++i) {
      if (large[i]) continue;
      const FaceBox& b = boxes[i];
      std::size_t e = ncells[i];
      for (uint32_t z = grid.cell(b.lo[2], 2); z <= grid.cell(b.hi[2], 2); ++z)
        for (uint32_t y = grid.cell(b.lo[1], 1); y <= grid.cell(b.hi[1], 1); ++y)
          for (uint32_t x = grid.cell(b.lo[0], 0); x <= grid.cell(b.hi[0], 0); ++x)
            entries[e++] = {BoxGrid::key(x, y, z), static_cast<uint32_t>(i)};
    }
  });
  tbb::parallel_sort(entries.begin(), entries.end());
  return entries;
}

/// Intersecting pairs among the boxes `local` of the cell with key k, counting only the pairs
/// this cell owns (it holds the minimum corner of the two boxes' intersection). A crowded cell
/// (more than crowded boxes: much finer triangles than the median here) uses sub-quadratic
/// CGAL box intersection, the others a sweep along x (which sorts `local`).
std::size_t cell_pairs(const Prepared& pr, const BoxGrid& grid, uint64_t k, std::vector<FaceBox>& local,
                       std::size_t crowded) {
  const uint32_t cx = static_cast<uint32_t>(k >> 42), cy = static_cast<uint32_t>((k >> 21) & 0x1fffff),
                 cz = static_cast<uint32_t>(k & 0x1fffff);
  auto owned = [&](const FaceBox& a, const FaceBox& b) {
    return grid.cell(std::max(a.lo[0], b.lo[0]), 0) == cx && grid.cell(std::max(a.lo[1], b.lo[1]), 1) == cy &&
           grid.cell(std::max(a.lo[2], b.lo[2]), 2) == cz;
  };
  std::size_t acc = 0;
  if (local.size() > crowded) {
    CGAL::box_self_intersection_d<CGAL::Sequential_tag>(
        local.begin(), local.end(), [&](const FaceBox& a, const FaceBox& b) {
          if (owned(a, b)) acc += pair_intersects(pr, a.face, b.face);
        });
    return acc;
  }
  std::sort(local.begin(), local.end(), [](const FaceBox& a, const FaceBox& b) { return a.lo[0] < b.lo[0]; });
  for (std::size_t i = 0; i < local.size(); ++i) {
    const FaceBox& a = local[i];
    for (std::size_t j = i + 1; j < local.size() && local[j].lo[0] <= a.hi[0]; ++j) {
      const FaceBox& b = local[j];
      if (!boxes_overlap(a, b) || !owned(a, b)) continue;  // else: another cell's pair
      acc += pair_intersects(pr, a.face, b.face);
    }
  }
  return acc;
}

/// Intersecting pairs of the large boxes against all boxes (CGAL::box_intersection_d); a
/// large-large pair is reported in both orders (and each large box meets itself): kept once.
std::size_t large_box_pairs(const Prepared& pr, const std::vector<FaceBox>& boxes, const std::vector<char>& large) {
  std::vector<FaceBox> big;
  for (std::size_t i = 0; i < boxes.size(); ++i)
    if (large[i]) big.push_back(boxes[i]);
  if (big.empty()) return 0;
  std::vector<char> is_large(pr.canon.size(), 0);
  for (const FaceBox& b : big) is_large[b.face] = 1;
  std::vector<FaceBox> all(boxes);
  std::size_t extra = 0;
  CGAL::box_intersection_d(big.begin(), big.end(), all.begin(), all.end(), [&](const FaceBox& a, const FaceBox& b) {
    if (a.face == b.face || (is_large[b.face] && b.face < a.face)) return;
    extra += pair_intersects(pr, a.face, b.face);
  });
  return extra;
}

/// Uniform-grid broad phase. Every box is entered in the grid cells it overlaps; a pair of
/// overlapping boxes is tested only in the one cell that holds the minimum corner of the
/// intersection of the two boxes, so each pair is seen exactly once. Cells are processed in
/// parallel. Boxes covering more than kMaxCells cells ("large") are matched against all boxes
/// with CGAL::box_intersection_d instead.
std::size_t grid_pairs(const Prepared& pr, const std::vector<FaceBox>& boxes) {
  constexpr std::size_t kMaxCells = 64;        // boxes over more cells go to the "large" path
  constexpr std::size_t kCrowdedCell = 4096;   // cells with more boxes use CGAL box intersection
  const BoxGrid grid = make_grid(boxes);
  std::vector<char> large;
  const std::vector<CellEntry> entries = grid_entries(grid, boxes, kMaxCells, large);
  std::vector<std::size_t> groups;  // start of each run of equal keys, plus the end
  for (std::size_t i = 0; i < entries.size(); ++i)
    if (i == 0 || entries[i].key != entries[i - 1].key) groups.push_back(i);
  groups.push_back(entries.size());

  std::size_t total = tbb::parallel_reduce(
      tbb::blocked_range<std::size_t>(0, groups.size() - 1, 64), std::size_t(0),
      [&](const tbb::blocked_range<std::size_t>& r, std::size_t acc) {
        std::vector<FaceBox> local;
        for (std::size_t g = r.begin(); g < r.end(); ++g) {
          const std::size_t b0 = groups[g], b1 = groups[g + 1];
          if (b1 - b0 < 2) continue;
          local.clear();
          for (std::size_t e = b0; e < b1; ++e) local.push_back(boxes[entries[e].box]);
          acc += cell_pairs(pr, grid, entries[b0].key, local, kCrowdedCell);
        }
        return acc;
      },
      [](std::size_t a, std::size_t b) { return a + b; });
  return total + large_box_pairs(pr, boxes, large);
}

std::size_t count_pairs(const TriangleSoup& soup, BroadPhase method) {
  const auto& T = soup.triangles;
  const auto& X = soup.positions;
  const std::size_t F = T.size(), V = X.size();
  for (std::size_t f = 0; f < F; ++f)
    for (int k = 0; k < 3; ++k)
      if (T[f][k] >= V)
        throw UsageError("count_self_intersecting_pairs: face " + std::to_string(f) + " references vertex " +
                         std::to_string(T[f][k]) + " but the soup has " + std::to_string(V) + " vertices");
  if (F < 2) return 0;

  // Canonical vertex id = smallest index with exactly the same (finite) position.
  std::vector<uint32_t> canon(V);
  std::vector<char> finite(V);
  {
    std::vector<uint32_t> order;
    order.reserve(V);
    for (std::size_t v = 0; v < V; ++v) {
      finite[v] = is_finite(X[v]);
      canon[v] = static_cast<uint32_t>(v);
      if (finite[v]) order.push_back(static_cast<uint32_t>(v));
    }
    tbb::parallel_sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
      const Vec3 &p = X[a], &q = X[b];
      if (p.x != q.x) return p.x < q.x;
      if (p.y != q.y) return p.y < q.y;
      if (p.z != q.z) return p.z < q.z;
      return a < b;
    });
    for (std::size_t i = 1; i < order.size(); ++i)
      if (X[order[i]] == X[order[i - 1]]) canon[order[i]] = canon[order[i - 1]];
  }

  // Boxes of the non-degenerate faces (3 distinct canonical ids, finite, not collinear).
  Prepared pr;
  pr.soup = &soup;
  pr.canon.resize(F);
  std::vector<char> keep(F, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, F, 2048), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t f = r.begin(); f < r.end(); ++f) {
      const Tri& t = T[f];
      if (!finite[t[0]] || !finite[t[1]] || !finite[t[2]]) continue;
      const Tri c{canon[t[0]], canon[t[1]], canon[t[2]]};
      if (c[0] == c[1] || c[1] == c[2] || c[0] == c[2]) continue;
      if (CGAL::collinear(to_cgal(X[t[0]]), to_cgal(X[t[1]]), to_cgal(X[t[2]]))) continue;
      pr.canon[f] = c;
      keep[f] = 1;
    }
  });
  std::vector<FaceBox> boxes;
  boxes.reserve(F);
  for (std::size_t f = 0; f < F; ++f) {
    if (!keep[f]) continue;
    FaceBox b;
    for (int d = 0; d < 3; ++d) {
      const double a = X[T[f][0]][d], c = X[T[f][1]][d], e = X[T[f][2]][d];
      b.lo[d] = std::min({a, c, e});
      b.hi[d] = std::max({a, c, e});
    }
    b.face = static_cast<uint32_t>(f);
    boxes.push_back(b);
  }
  if (boxes.size() < 2) return 0;

  if (method == BroadPhase::cgal) {
    tbb::enumerable_thread_specific<std::size_t> counts(0);
    auto callback = [&](const FaceBox& a, const FaceBox& b) {
      if (pair_intersects(pr, a.face, b.face)) ++counts.local();
    };
    if (tbb::this_task_arena::max_concurrency() > 1)
      CGAL::box_self_intersection_d<CGAL::Parallel_tag>(boxes.begin(), boxes.end(), callback);
    else
      CGAL::box_self_intersection_d<CGAL::Sequential_tag>(boxes.begin(), boxes.end(), callback);
    return counts.combine([](std::size_t a, std::size_t b) { return a + b; });
  }
  return grid_pairs(pr, boxes);
}

}  // namespace

std::size_t count_self_intersecting_pairs(const TriangleSoup& soup, int threads) {
  return run_with_threads(threads, [&] { return count_pairs(soup, BroadPhase::grid); });
}

std::size_t diagnose_detail::count_self_intersecting_pairs_cgal(const TriangleSoup& soup, int threads) {
  return run_with_threads(threads, [&] { return count_pairs(soup, BroadPhase::cgal); });
}

}  // namespace owt
