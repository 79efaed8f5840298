/// Building outlines from a raster occupancy and their regularisation (see footprint.hpp).
#include "lod/footprint.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>

namespace owt::lod_detail {

double ring_area(const Ring2& r) {
  double a = 0;
  for (std::size_t i = 0; i < r.size(); ++i) a += cross2(r[i], r[(i + 1) % r.size()]);
  return 0.5 * a;
}

bool point_in_ring(const Ring2& r, P2 p) {
  bool in = false;
  for (std::size_t i = 0, j = r.size() - 1; i < r.size(); j = i++) {
    const P2 a = r[i], b = r[j];
    if ((a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x) in = !in;
  }
  return in;
}

namespace {
double seg_dist(P2 p, P2 a, P2 b) {
  const P2 d = b - a;
  const double l2 = dot2(d, d);
  double t = l2 > 0 ? dot2(p - a, d) / l2 : 0;
  t = std::clamp(t, 0.0, 1.0);
  return norm2(p - (a + t * d));
}
double orient(P2 a, P2 b, P2 c) { return cross2(b - a, c - a); }
bool on_seg(P2 a, P2 b, P2 p) {
  return std::min(a.x, b.x) <= p.x && p.x <= std::max(a.x, b.x) && std::min(a.y, b.y) <= p.y &&
         p.y <= std::max(a.y, b.y);
}
bool segs_touch(P2 a, P2 b, P2 c, P2 d) {
  const double o1 = orient(a, b, c), o2 = orient(a, b, d), o3 = orient(c, d, a), o4 = orient(c, d, b);
  if (((o1 > 0 && o2 < 0) || (o1 < 0 && o2 > 0)) && ((o3 > 0 && o4 < 0) || (o3 < 0 && o4 > 0))) return true;
  if (o1 == 0 && on_seg(a, b, c)) return true;
  if (o2 == 0 && on_seg(a, b, d)) return true;
  if (o3 == 0 && on_seg(c, d, a)) return true;
  if (o4 == 0 && on_seg(c, d, b)) return true;
  return false;
}
}  // namespace

double distance_to_ring(const Ring2& r, P2 p) {
  double best = INFINITY;
  for (std::size_t i = 0; i < r.size(); ++i) best = std::min(best, seg_dist(p, r[i], r[(i + 1) % r.size()]));
  return best;
}

bool ring_is_simple(const Ring2& r) {
  const std::size_t n = r.size();
  if (n < 3) return false;
  for (std::size_t i = 0; i < n; ++i) {
    if (norm2(r[(i + 1) % n] - r[i]) == 0) return false;
    for (std::size_t j = i + 1; j < n; ++j) {
      if (j == i + 1 || (i == 0 && j == n - 1)) continue;  // adjacent edges share a corner
      if (segs_touch(r[i], r[(i + 1) % n], r[j], r[(j + 1) % n])) return false;
    }
  }
  return true;
}

namespace {

/// Binary dilation / erosion with a square of radius r (separable).
void morph(std::vector<uint8_t>& occ, int nx, int ny, int r, bool dilate) {
  if (r <= 0) return;
  std::vector<uint8_t> tmp(occ.size());
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      bool v = !dilate;
      for (int k = std::max(0, i - r); k <= std::min(nx - 1, i + r); ++k) {
        const bool o = occ[std::size_t(j) * nx + k];
        if (dilate ? o : !o) { v = dilate; break; }
      }
      tmp[std::size_t(j) * nx + i] = v;
    }
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      bool v = !dilate;
      for (int k = std::max(0, j - r); k <= std::min(ny - 1, j + r); ++k) {
        const bool o = tmp[std::size_t(k) * nx + i];
        if (dilate ? o : !o) { v = dilate; break; }
      }
      occ[std::size_t(j) * nx + i] = v;
    }
}

/// Keeps the largest 4-connected component of value 1.
void keep_largest(std::vector<uint8_t>& occ, int nx, int ny) {
  std::vector<int> comp(occ.size(), -1);
  std::vector<std::size_t> sizes;
  std::vector<std::size_t> stack;
  for (std::size_t s = 0; s < occ.size(); ++s) {
    if (!occ[s] || comp[s] >= 0) continue;
    const int c = int(sizes.size());
    sizes.push_back(0);
    stack.push_back(s);
    comp[s] = c;
    while (!stack.empty()) {
      const std::size_t q = stack.back();
      stack.pop_back();
      ++sizes[c];
      const int i = int(q % nx), j = int(q / nx);
      const int di[4] = {1, -1, 0, 0}, dj[4] = {0, 0, 1, -1};
      for (int k = 0; k < 4; ++k) {
        const int a = i + di[k], b = j + dj[k];
        if (a < 0 || b < 0 || a >= nx || b >= ny) continue;
        const std::size_t r = std::size_t(b) * nx + a;
        if (occ[r] && comp[r] < 0) { comp[r] = c; stack.push_back(r); }
      }
    }
  }
  if (sizes.empty()) return;
  const int best = int(std::max_element(sizes.begin(), sizes.end()) - sizes.begin());
  for (std::size_t s = 0; s < occ.size(); ++s) occ[s] = comp[s] == best;
}

/// Fills every 0 region not 4-connected to the raster border.
void fill_holes(std::vector<uint8_t>& occ, int nx, int ny) {
  std::vector<uint8_t> outside(occ.size(), 0);
  std::vector<std::size_t> stack;
  for (int i = 0; i < nx; ++i) { stack.push_back(i); stack.push_back(std::size_t(ny - 1) * nx + i); }
  for (int j = 0; j < ny; ++j) { stack.push_back(std::size_t(j) * nx); stack.push_back(std::size_t(j) * nx + nx - 1); }
  while (!stack.empty()) {
    const std::size_t q = stack.back();
    stack.pop_back();
    if (occ[q] || outside[q]) continue;
    outside[q] = 1;
    const int i = int(q % nx), j = int(q / nx);
    if (i > 0) stack.push_back(q - 1);
    if (i + 1 < nx) stack.push_back(q + 1);
    if (j > 0) stack.push_back(q - nx);
    if (j + 1 < ny) stack.push_back(q + nx);
  }
  for (std::size_t s = 0; s < occ.size(); ++s) occ[s] = occ[s] || !outside[s];
}

/// Fills one pixel of every diagonal-only 2x2 pattern, so every boundary vertex has exactly one
/// outgoing boundary edge. Returns whether anything changed.
bool fill_pinches(std::vector<uint8_t>& occ, int nx, int ny) {
  bool changed = false;
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      uint8_t& a = occ[std::size_t(j) * nx + i];
      uint8_t& b = occ[std::size_t(j) * nx + i + 1];
      uint8_t& c = occ[std::size_t(j + 1) * nx + i];
      uint8_t& d = occ[std::size_t(j + 1) * nx + i + 1];
      if (a && d && !b && !c) { b = 1; changed = true; }
      else if (b && c && !a && !d) { a = 1; changed = true; }
    }
  return changed;
}

void dp(const std::vector<P2>& p, std::size_t a, std::size_t b, double tol, std::vector<char>& keep) {
  if (b <= a + 1) return;
  double best = -1;
  std::size_t k = a;
  for (std::size_t i = a + 1; i < b; ++i) {
    const double d = seg_dist(p[i], p[a], p[b]);
    if (d > best) { best = d; k = i; }
  }
  if (best > tol) {
    keep[k] = 1;
    dp(p, a, k, tol, keep);
    dp(p, k, b, tol, keep);
  }
}

}  // namespace

Ring2 trace_outline(const Grid& g, std::vector<uint8_t> occ, int closing, double tolerance) {
  const int nx = g.nx, ny = g.ny;
  if (nx <= 0 || ny <= 0 || occ.size() != g.size()) return {};
  // Pad by closing + 1 so the closing and the border fill see free space around the building.
  const int pad = std::max(closing, 0) + 1;
  const int px = nx + 2 * pad, py = ny + 2 * pad;
  std::vector<uint8_t> o(std::size_t(px) * py, 0);
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) o[std::size_t(j + pad) * px + i + pad] = occ[std::size_t(j) * nx + i];
  morph(o, px, py, closing, true);
  morph(o, px, py, closing, false);
  keep_largest(o, px, py);
  for (int it = 0; it < 100; ++it) {
    fill_holes(o, px, py);
    if (!fill_pinches(o, px, py)) break;
  }
  // Directed boundary edges along pixel sides, inside on the left; vertex (i, j) = grid corner.
  const auto at = [&](int i, int j) { return i >= 0 && j >= 0 && i < px && j < py && o[std::size_t(j) * px + i]; };
  const auto vid = [&](int i, int j) { return int64_t(j) * (px + 1) + i; };
  std::map<int64_t, int64_t> next;
  for (int j = 0; j < py; ++j)
    for (int i = 0; i < px; ++i) {
      if (!at(i, j)) continue;
      if (!at(i, j - 1)) next[vid(i, j)] = vid(i + 1, j);
      if (!at(i + 1, j)) next[vid(i + 1, j)] = vid(i + 1, j + 1);
      if (!at(i, j + 1)) next[vid(i + 1, j + 1)] = vid(i, j + 1);
      if (!at(i - 1, j)) next[vid(i, j + 1)] = vid(i, j);
    }
  if (next.empty()) return {};
  std::vector<P2> pts;
  const int64_t start = next.begin()->first;
  int64_t v = start;
  for (std::size_t guard = 0; guard <= next.size(); ++guard) {
    const int i = int(v % (px + 1)), j = int(v / (px + 1));
    pts.push_back({g.x0 + (i - pad) * g.cell, g.y0 + (j - pad) * g.cell});
    auto it = next.find(v);
    if (it == next.end()) return {};
    v = it->second;
    if (v == start) break;
  }
  // Drop collinear pixel corners.
  std::vector<P2> c;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    const P2 a = pts[(i + pts.size() - 1) % pts.size()], b = pts[i], d = pts[(i + 1) % pts.size()];
    if (std::abs(cross2(b - a, d - b)) > 1e-12) c.push_back(b);
  }
  if (c.size() < 3) return {};
  // Closed Douglas–Peucker: split at the corner farthest from corner 0.
  std::size_t far = 0;
  for (std::size_t i = 1; i < c.size(); ++i)
    if (norm2(c[i] - c[0]) > norm2(c[far] - c[0])) far = i;
  std::vector<P2> loop(c);
  loop.push_back(c[0]);
  std::vector<char> keep(loop.size(), 0);
  keep[0] = keep[far] = keep[loop.size() - 1] = 1;
  dp(loop, 0, far, tolerance, keep);
  dp(loop, far, loop.size() - 1, tolerance, keep);
  Ring2 out;
  for (std::size_t i = 0; i + 1 < loop.size(); ++i)
    if (keep[i]) out.push_back(loop[i]);
  if (out.size() < 3) return {};
  if (ring_area(out) < 0) std::reverse(out.begin(), out.end());
  return out;
}

double dominant_direction(const std::vector<double>& angles, const std::vector<double>& weights) {
  // Histogram of 1-degree bins modulo 90 degrees, smoothed over +-3 bins; the peak is refined by
  // the weighted circular mean (angle x 4) of the directions within 10 degrees of it.
  std::vector<double> hist(90, 0.0);
  const auto mod90 = [](double a) {
    double d = std::fmod(a * 180.0 / M_PI, 90.0);
    return d < 0 ? d + 90.0 : d;
  };
  for (std::size_t i = 0; i < angles.size(); ++i) hist[std::size_t(mod90(angles[i])) % 90] += weights[i];
  std::size_t best = 0;
  double best_v = -1;
  for (int b = 0; b < 90; ++b) {
    double v = 0;
    for (int k = -3; k <= 3; ++k) v += hist[std::size_t((b + k + 90) % 90)];
    if (v > best_v) { best_v = v; best = std::size_t(b); }
  }
  const double peak = (double(best) + 0.5) * M_PI / 180.0;
  double s = 0, c = 0;
  for (std::size_t i = 0; i < angles.size(); ++i) {
    double d = std::remainder(angles[i] - peak, M_PI / 2);
    if (std::abs(d) > 10 * M_PI / 180) continue;
    s += weights[i] * std::sin(4 * d);
    c += weights[i] * std::cos(4 * d);
  }
  double theta = peak + (c > 0 || s != 0 ? std::atan2(s, c) / 4 : 0);
  theta = std::fmod(theta, M_PI / 2);
  if (theta < 0) theta += M_PI / 2;
  return theta;
}

namespace {

struct Line {
  P2 p;       // a point on the line
  P2 d;       // unit direction (the edge's direction, counter-clockwise ring)
  double w;   // support length
};

bool intersect(const Line& a, const Line& b, P2* out) {
  const double den = cross2(a.d, b.d);
  if (std::abs(den) < 1e-9) return false;
  const double t = cross2(b.p - a.p, b.d) / den;
  *out = a.p + t * a.d;
  return true;
}

}  // namespace

Ring2 regularize_outline(const Ring2& raw, double theta, const RegularizeParams& prm) {
  const std::size_t n0 = raw.size();
  if (n0 < 3) return raw;
  const double snap = prm.snap_angle_deg * M_PI / 180, par = std::sin(prm.parallel_angle_deg * M_PI / 180);
  std::vector<Line> L;
  for (std::size_t i = 0; i < n0; ++i) {
    const P2 a = raw[i], b = raw[(i + 1) % n0];
    const P2 e = b - a;
    const double len = norm2(e);
    if (!(len > 0)) continue;
    const double ang = std::atan2(e.y, e.x);
    const double dev = std::remainder(ang - theta, M_PI / 2);
    Line l{0.5 * (a + b), (1.0 / len) * e, len};
    if (std::abs(dev) <= snap) {
      const double s = ang - dev;
      l.d = {std::cos(s), std::sin(s)};
    }
    l.p = l.p + prm.inset * P2{-l.d.y, l.d.x};
    L.push_back(l);
  }
  const auto parallel = [&](const Line& a, const Line& b) { return std::abs(cross2(a.d, b.d)) < par; };
  // Merge or join consecutive parallel lines; repeat edge removal until every edge is long enough.
  for (int iter = 0; iter < 4 * int(n0) + 16 && L.size() >= 3; ++iter) {
    bool changed = false;
    for (std::size_t i = 0; i < L.size() && L.size() >= 3; ++i) {
      const std::size_t j = (i + 1) % L.size();
      const Line &a = L[i], &b = L[j];
      if (!parallel(a, b)) continue;
      const P2 nrm{-a.d.y, a.d.x};
      const double off = dot2(b.p - a.p, nrm);
      if (dot2(a.d, b.d) > 0 && std::abs(off) < prm.min_edge_length) {
        // One line at the weighted offset, direction of the longer one.
        Line m = a.w >= b.w ? a : b;
        const double wa = a.w, wb = b.w;
        const P2 mid = (1.0 / (wa + wb)) * (wa * a.p + wb * b.p);
        m.p = mid;
        m.w = wa + wb;
        L[i] = m;
        L.erase(L.begin() + std::ptrdiff_t(j));
      } else {
        // A perpendicular jog between them (or an antiparallel spike: the same).
        const P2 ea = a.p, eb = b.p;
        Line jog{0.5 * (ea + eb), nrm, std::abs(off)};
        if (off < 0) jog.d = {-jog.d.x, -jog.d.y};
        L.insert(L.begin() + std::ptrdiff_t(i + 1), jog);
      }
      changed = true;
      break;
    }
    if (changed) continue;
    // Corners and signed edge lengths.
    const std::size_t n = L.size();
    std::vector<P2> V(n);
    bool ok = true;
    for (std::size_t i = 0; i < n; ++i) ok &= intersect(L[(i + n - 1) % n], L[i], &V[i]);
    if (!ok) break;
    std::size_t worst = n;
    double worst_len = prm.min_edge_length;
    for (std::size_t i = 0; i < n; ++i) {
      const double len = dot2(V[(i + 1) % n] - V[i], L[i].d);
      if (len < worst_len) { worst_len = len; worst = i; }
    }
    if (worst == n || n <= 3) break;
    L.erase(L.begin() + std::ptrdiff_t(worst));
  }
  if (L.size() < 3) return raw;
  const std::size_t n = L.size();
  Ring2 out;
  out.reserve(2 * n);
  for (std::size_t i = 0; i < n; ++i) {
    const Line &a = L[(i + n - 1) % n], &b = L[i];
    P2 c;
    if (intersect(a, b, &c) && distance_to_ring(raw, c) <= prm.max_corner_distance) {
      out.push_back(c);
      continue;
    }
    // Cut the corner: both lines end at the outline vertex nearest to the two of them.
    const auto line_dist = [](const Line& l, P2 q) { return std::abs(cross2(l.d, q - l.p)); };
    std::size_t best = 0;
    double best_d = INFINITY;
    for (std::size_t k = 0; k < n0; ++k) {
      const double d = line_dist(a, raw[k]) + line_dist(b, raw[k]);
      if (d < best_d) { best_d = d; best = k; }
    }
    const P2 q = raw[best], qa = a.p + dot2(q - a.p, a.d) * a.d, qb = b.p + dot2(q - b.p, b.d) * b.d;
    out.push_back(qa);
    if (norm2(qb - qa) > 1e-6) out.push_back(qb);
  }
  const double a0 = ring_area(raw), a1 = ring_area(out);
  if (!(a1 > 0) || std::abs(a1 - a0) > 0.25 * std::abs(a0) || !ring_is_simple(out)) return raw;
  return out;
}

}  // namespace owt::lod_detail
