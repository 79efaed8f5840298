#include "lod/wall_snap.hpp"

#include <algorithm>
#include <cmath>
#include <set>

namespace owt::lod_detail {

namespace {

struct Hit {
  double s, t, area;
};

/// Offset along the outward normal (m) of the wall behind edge a->b, or 0 when the samples do
/// not show one.
double edge_shift(P2 a, P2 b, const std::vector<WallSample>& walls, double eave, const WallSnapParams& p) {
  const double len = norm2(b - a);
  if (!(len >= p.min_edge_length) || !std::isfinite(eave)) return 0;
  const P2 e = (1.0 / len) * (b - a);
  const P2 o{e.y, -e.x};  // outward for a counter-clockwise ring
  const double cos_max = std::cos(p.normal_angle_deg * M_PI / 180.0);
  std::vector<Hit> hits;
  for (const WallSample& w : walls) {
    if (dot2(w.n, o) < cos_max) continue;
    if (!(w.z >= w.floor + p.floor_margin) || !(w.z <= eave - p.eave_margin)) continue;
    const P2 d = w.c - a;
    const double t = dot2(d, e), s = dot2(d, o);
    if (t < 0 || t > len || s < -p.max_inward || s > p.max_outward) continue;
    hits.push_back({s, t, w.area});
  }
  if (hits.empty()) return 0;
  std::sort(hits.begin(), hits.end(), [](const Hit& x, const Hit& y) { return x.s < y.s; });
  // The window of offsets holding the most area.
  std::size_t best_lo = 0, best_hi = 0;
  double best = 0, sum = 0;
  for (std::size_t lo = 0, hi = 0; lo < hits.size(); sum -= hits[lo].area, ++lo) {
    while (hi < hits.size() && hits[hi].s <= hits[lo].s + p.window) sum += hits[hi++].area;
    if (sum > best) { best = sum; best_lo = lo; best_hi = hi; }
  }
  if (best < p.min_area) return 0;
  const double step = 0.5;
  std::set<long> steps;
  double ws = 0;
  for (std::size_t k = best_lo; k < best_hi; ++k) {
    steps.insert(long(std::floor(hits[k].t / step)));
    ws += hits[k].area * hits[k].s;
  }
  if (double(steps.size()) < p.min_coverage * std::ceil(len / step)) return 0;
  const double shift = ws / best;
  return std::abs(shift) >= p.min_shift ? shift : 0;
}

bool line_cross(P2 a, P2 da, P2 b, P2 db, P2* out) {
  const double den = cross2(da, db);
  if (std::abs(den) < 1e-12) return false;
  const double t = cross2(b - a, db) / den;
  *out = a + t * da;
  return true;
}

}  // namespace

Ring2 snap_outline_to_walls(const Ring2& fp, const std::vector<WallSample>& walls, const std::vector<double>& eave_z,
                            const WallSnapParams& p, int* moved) {
  if (moved) *moved = 0;
  const std::size_t n = fp.size();
  if (n < 3 || eave_z.size() != n) return fp;
  std::vector<double> shift(n, 0.0), len(n, 0.0);
  std::vector<P2> dir(n), out(n);
  for (std::size_t i = 0; i < n; ++i) {
    const P2 a = fp[i], b = fp[(i + 1) % n];
    len[i] = norm2(b - a);
    dir[i] = len[i] > 0 ? (1.0 / len[i]) * (b - a) : P2{1, 0};
    out[i] = {dir[i].y, -dir[i].x};
    shift[i] = edge_shift(a, b, walls, eave_z[i], p);
  }
  // Moves are taken longest edge first, each kept when the ring stays fine with it: corner i
  // (edges i-1 and i) is the intersection of their moved lines, within max_corner_move of where
  // it was; near-parallel neighbours would need a jog and move only by the same amount; the
  // ring stays simple and keeps more than half its area.
  const double sin_parallel = std::sin(10.0 * M_PI / 180.0);
  const double a0 = ring_area(fp);
  std::vector<double> kept(n, 0.0);
  const auto ring_with = [&](const std::vector<double>& sh, Ring2& r) {
    r.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const std::size_t h = (i + n - 1) % n;
      if (sh[h] == 0 && sh[i] == 0) { r[i] = fp[i]; continue; }
      // A moved edge meeting an unmoved edge less than half its length (often the connecting
      // edge of a cut corner) at a shallow angle: the corner moves across the moved edge only,
      // and the short edge turns about its other end.
      const std::size_t moved_edge = sh[i] != 0 ? i : h, still = moved_edge == i ? h : i;
      const bool can_turn = sh[still] == 0 && len[still] < 0.5 * len[moved_edge];
      const P2 across = fp[i] + sh[moved_edge] * out[moved_edge];
      const bool parallel = std::abs(cross2(dir[h], dir[i])) < sin_parallel;
      P2 c = fp[i] + sh[i] * out[i];
      if (parallel) {
        if (std::abs(sh[h] - sh[i]) > 1e-9) {
          if (!can_turn) return false;
          c = across;
        }
      } else {
        if (!line_cross(fp[h] + sh[h] * out[h], dir[h], c, dir[i], &c)) return false;
        if (norm2(c - fp[i]) > p.max_corner_move) {
          if (!can_turn) return false;
          c = across;
        }
      }
      r[i] = c;
    }
    return ring_area(r) > 0.5 * a0 && ring_is_simple(r);
  };
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < n; ++i)
    if (shift[i] != 0) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return len[x] > len[y]; });
  Ring2 best = fp, trial;
  int count = 0;
  for (std::size_t i : order) {
    kept[i] = shift[i];
    if (ring_with(kept, trial)) {
      best = trial;
      ++count;
    } else {
      kept[i] = 0;
    }
  }
  if (moved) *moved = count;
  return best;
}

}  // namespace owt::lod_detail
