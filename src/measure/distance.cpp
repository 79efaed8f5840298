/// Distance measures of docs/quality.md: area-uniform deterministic surface sampling and
/// symmetric nearest-surface distances through a CGAL AABB tree (the only CGAL TU of src/measure).
#include <owt/distance.hpp>
#include <owt/error.hpp>

#include "nearest.hpp"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>

namespace owt {
namespace measure_detail {
namespace {

using K = CGAL::Simple_cartesian<double>;
using CTriangle = K::Triangle_3;
using CPoint = K::Point_3;
using TriIterator = std::vector<CTriangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<K, TriIterator>;
using Traits = CGAL::AABB_traits<K, Primitive>;
using Tree = CGAL::AABB_tree<Traits>;

}  // namespace

struct NearestTriangle::Impl {
  Vec3 origin;
  std::vector<CTriangle> triangles;
  std::vector<std::size_t> face_of;  // tree triangle -> soup face
  Tree tree;
};

NearestTriangle::NearestTriangle(const TriangleSoup& soup) : impl_(std::make_unique<Impl>()) {
  Box3 box = soup.bbox();
  impl_->origin = box.empty() ? Vec3{0, 0, 0} : (box.min + box.max) * 0.5;
  const Vec3 o = impl_->origin;
  impl_->triangles.reserve(soup.num_faces());
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    const Vec3 a = soup.corner(f, 0) - o, b = soup.corner(f, 1) - o, c = soup.corner(f, 2) - o;
    if (!is_finite(a) || !is_finite(b) || !is_finite(c)) continue;
    const double cr = norm(triangle_area_vector(a, b, c));
    const double e = std::max({squared_norm(b - a), squared_norm(c - b), squared_norm(a - c)});
    // Drop zero-area and needle triangles (their plane is ill defined; they carry no area).
    if (!(cr > 1e-12 * e) || e == 0) continue;
    impl_->triangles.emplace_back(CPoint(a.x, a.y, a.z), CPoint(b.x, b.y, b.z), CPoint(c.x, c.y, c.z));
    impl_->face_of.push_back(f);
  }
  if (impl_->triangles.empty()) return;
  impl_->tree.insert(impl_->triangles.cbegin(), impl_->triangles.cend());
  impl_->tree.build();
  impl_->tree.accelerate_distance_queries();
  // Warm-up query: builds the lazily constructed search structures before parallel queries.
  (void)impl_->tree.closest_point(CPoint(0, 0, 0));
}

NearestTriangle::~NearestTriangle() = default;

bool NearestTriangle::empty() const { return impl_->triangles.empty(); }

NearestTriangle::Hit NearestTriangle::nearest(const Vec3& p) const {
  Hit hit;
  if (empty()) {
    hit.distance = std::numeric_limits<double>::infinity();
    return hit;
  }
  const Vec3 q = p - impl_->origin;
  const CPoint cq(q.x, q.y, q.z);
  auto [cp, id] = impl_->tree.closest_point_and_primitive(cq);
  hit.point = Vec3{cp.x(), cp.y(), cp.z()} + impl_->origin;
  hit.distance = std::sqrt(CGAL::squared_distance(cq, cp));
  hit.face = impl_->face_of[static_cast<std::size_t>(id - impl_->triangles.cbegin())];
  return hit;
}

std::vector<double> NearestTriangle::distances(const std::vector<Vec3>& points, int threads) const {
  std::vector<double> d(points.size(), std::numeric_limits<double>::infinity());
  if (empty()) return d;
  parallel_for_index(points.size(), threads, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const Vec3 q = points[i] - impl_->origin;
      const CPoint cq(q.x, q.y, q.z);
      d[i] = std::sqrt(CGAL::squared_distance(cq, impl_->tree.closest_point(cq)));
    }
  });
  return d;
}

void parallel_for_index(std::size_t n, int threads, const std::function<void(std::size_t, std::size_t)>& body) {
  if (n == 0) return;
  const int t = threads > 0 ? threads : tbb::this_task_arena::max_concurrency();
  if (t <= 1 || n < 256) {
    body(0, n);
    return;
  }
  tbb::task_arena arena(t);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 256),
                      [&](const tbb::blocked_range<std::size_t>& r) { body(r.begin(), r.end()); });
  });
}

}  // namespace measure_detail

namespace {

using measure_detail::unit_random;

}  // namespace

namespace {

std::vector<Vec3> sample_surface_mt(const TriangleSoup& soup, std::size_t count, uint64_t seed, int threads) {
  std::vector<Vec3> out;
  if (count == 0 || soup.num_faces() == 0) return out;
  // Cumulative face areas; stratified (jittered) positions along it: sample i lies in
  // [i, i+1) * total / count, so every region of area share s gets s*count samples within a
  // few samples, and uniform barycentric coordinates inside the chosen face.
  std::vector<double> cdf(soup.num_faces());
  double total = 0;
  std::size_t last_positive = soup.num_faces();
  for (std::size_t f = 0; f < soup.num_faces(); ++f) {
    const double a = triangle_area(soup.corner(f, 0), soup.corner(f, 1), soup.corner(f, 2));
    if (std::isfinite(a) && a > 0) {
      total += a;
      last_positive = f;
    }
    cdf[f] = total;
  }
  if (!(total > 0)) return out;
  out.resize(count);
  measure_detail::parallel_for_index(count, threads, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const double u = (static_cast<double>(i) + unit_random(seed, i, 0)) / static_cast<double>(count) * total;
      std::size_t f = static_cast<std::size_t>(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin());
      if (f >= cdf.size()) f = last_positive;
      const double r1 = unit_random(seed, i, 1), r2 = unit_random(seed, i, 2);
      const double s = std::sqrt(r1);
      const double wa = 1 - s, wb = s * (1 - r2), wc = s * r2;
      const Vec3 a = soup.corner(f, 0), bb = soup.corner(f, 1), c = soup.corner(f, 2);
      out[i] = a * wa + bb * wb + c * wc;
    }
  });
  return out;
}

}  // namespace

std::vector<Vec3> sample_surface(const TriangleSoup& soup, std::size_t count, uint64_t seed) {
  return sample_surface_mt(soup, count, seed, 0);
}

DistanceStats distance_stats(std::vector<double> d) {
  DistanceStats s;
  s.samples = d.size();
  if (d.empty()) return s;
  double sum = 0, sum2 = 0, mx = 0;
  for (double v : d) {
    sum += v;
    sum2 += v * v;
    mx = std::max(mx, v);
  }
  const double n = static_cast<double>(d.size());
  s.mean = sum / n;
  s.rms = std::sqrt(sum2 / n);
  s.max = mx;
  // Nearest-rank percentile q: the smallest value with at least q of the samples <= it.
  // Ascending q, each nth_element over the part above the previous rank.
  std::size_t lo = 0;
  auto rank = [&](double q) {
    std::size_t k = static_cast<std::size_t>(std::ceil(q * n));
    k = std::clamp<std::size_t>(k, 1, d.size()) - 1;
    k = std::max(k, lo);
    std::nth_element(d.begin() + static_cast<std::ptrdiff_t>(lo), d.begin() + static_cast<std::ptrdiff_t>(k), d.end());
    lo = k;
    return d[k];
  };
  s.median = rank(0.5);
  s.p90 = rank(0.9);
  s.p95 = rank(0.95);
  return s;
}

namespace {

std::size_t sample_count(double area, const DistanceParams& p) {
  if (!(p.samples_per_m2 > 0) || !std::isfinite(p.samples_per_m2))
    throw UsageError("distance sample density must be a positive number, got " + std::to_string(p.samples_per_m2));
  if (p.max_samples == 0) throw UsageError("distance max_samples must be at least 1");
  const double want = std::ceil(area * p.samples_per_m2);
  if (!(want < static_cast<double>(p.max_samples))) return p.max_samples;
  return std::max<std::size_t>(1, static_cast<std::size_t>(want));
}

}  // namespace

namespace {

/// The faces `ids` of `soup` as their own soup (three corners per face).
TriangleSoup faces_of(const TriangleSoup& soup, const std::vector<uint32_t>& ids) {
  TriangleSoup out;
  out.positions.reserve(3 * ids.size());
  out.triangles.reserve(ids.size());
  for (uint32_t f : ids) {
    const uint32_t base = static_cast<uint32_t>(out.positions.size());
    for (int k = 0; k < 3; ++k) out.positions.push_back(soup.corner(f, k));
    out.triangles.push_back({base, base + 1, base + 2});
  }
  return out;
}

}  // namespace

std::vector<double> nearest_distances(const TriangleSoup& target, const std::vector<Vec3>& points,
                                      std::size_t tile_faces, int threads) {
  if (tile_faces == 0 || target.num_faces() <= tile_faces)
    return measure_detail::NearestTriangle(target).distances(points, threads);
  std::vector<double> d(points.size(), std::numeric_limits<double>::infinity());
  Box3 box = target.bbox();
  if (box.empty()) return d;
  // A grid of g x g square XY tiles over the target's box, g chosen for about tile_faces faces
  // a tile when the faces spread evenly. A point's distance from a tree over the faces whose
  // XY box meets its tile grown by `margin` is exact when it is <= margin (a nearer face would
  // reach into the grown tile); the points left over go to the next round with tiles and margin
  // four times larger, and the last round is one tile over everything.
  const double side = std::max({box.max.x - box.min.x, box.max.y - box.min.y, 1e-9});
  int g = static_cast<int>(std::ceil(std::sqrt(double(target.num_faces()) / double(tile_faces))));
  std::vector<std::size_t> todo(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) todo[i] = i;
  while (!todo.empty()) {
    const double s = side / g;
    const double margin = g > 1 ? 0.25 * s : std::numeric_limits<double>::infinity();
    std::vector<std::vector<std::size_t>> in_tile(std::size_t(g) * std::size_t(g));
    for (std::size_t i : todo) {
      const int tx = std::clamp(static_cast<int>(std::floor((points[i].x - box.min.x) / s)), 0, g - 1);
      const int ty = std::clamp(static_cast<int>(std::floor((points[i].y - box.min.y) / s)), 0, g - 1);
      in_tile[std::size_t(ty) * std::size_t(g) + std::size_t(tx)].push_back(i);
    }
    // Per tile with points: the faces whose XY box meets the tile grown by the margin.
    std::vector<std::vector<uint32_t>> tile_faces_of(in_tile.size());
    if (g > 1)
      for (std::size_t f = 0; f < target.num_faces(); ++f) {
        const Vec3 a = target.corner(f, 0), b = target.corner(f, 1), c = target.corner(f, 2);
        const auto tile_at = [&](double v, double lo) { return static_cast<int>(std::floor((v - lo) / s)); };
        const int x0 = std::max(0, tile_at(std::min({a.x, b.x, c.x}) - margin, box.min.x));
        const int x1 = std::min(g - 1, tile_at(std::max({a.x, b.x, c.x}) + margin, box.min.x));
        const int y0 = std::max(0, tile_at(std::min({a.y, b.y, c.y}) - margin, box.min.y));
        const int y1 = std::min(g - 1, tile_at(std::max({a.y, b.y, c.y}) + margin, box.min.y));
        for (int ty = y0; ty <= y1; ++ty)
          for (int tx = x0; tx <= x1; ++tx) {
            const std::size_t t = std::size_t(ty) * std::size_t(g) + std::size_t(tx);
            if (!in_tile[t].empty()) tile_faces_of[t].push_back(static_cast<uint32_t>(f));
          }
      }
    // Tiles in parallel, each tree built and queried by one thread (CGAL builds a tree on one
    // thread, and that build is most of the cost); the single last tile queries in parallel.
    std::vector<std::size_t> busy;
    for (std::size_t t = 0; t < in_tile.size(); ++t)
      if (!in_tile[t].empty()) busy.push_back(t);
    std::vector<std::vector<std::size_t>> left_of(in_tile.size());
    auto run_tile = [&](std::size_t t, int query_threads) {
      const std::vector<std::size_t>& ids = in_tile[t];
      std::unique_ptr<measure_detail::NearestTriangle> tree;
      if (g > 1) {
        tree = std::make_unique<measure_detail::NearestTriangle>(faces_of(target, tile_faces_of[t]));
        std::vector<uint32_t>().swap(tile_faces_of[t]);
      } else {
        tree = std::make_unique<measure_detail::NearestTriangle>(target);
      }
      std::vector<Vec3> q(ids.size());
      for (std::size_t k = 0; k < ids.size(); ++k) q[k] = points[ids[k]];
      const std::vector<double> dk = tree->distances(q, query_threads);
      for (std::size_t k = 0; k < ids.size(); ++k) {
        if (dk[k] <= margin) d[ids[k]] = dk[k];
        else left_of[t].push_back(ids[k]);
      }
    };
    if (busy.size() == 1) {
      run_tile(busy[0], threads);
    } else {
      tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
      arena.execute([&] {
        tbb::parallel_for(std::size_t(0), busy.size(), std::size_t(1), [&](std::size_t i) { run_tile(busy[i], 1); });
      });
    }
    std::vector<std::size_t> left;
    for (const auto& l : left_of) left.insert(left.end(), l.begin(), l.end());
    todo = std::move(left);
    g = std::max(1, g / 4);
  }
  return d;
}

SymmetricDistance symmetric_distance(const TriangleSoup& a, const TriangleSoup& b, const DistanceParams& params) {
  const double area_a = a.area(), area_b = b.area();
  if (a.num_faces() == 0 || !(area_a > 0)) throw UsageError("distance: the first surface has no face of positive area");
  if (b.num_faces() == 0 || !(area_b > 0)) throw UsageError("distance: the second surface has no face of positive area");
  const std::size_t na = sample_count(area_a, params), nb = sample_count(area_b, params);
  // Different seeds per side so that identical surfaces are not sampled at identical points.
  const std::vector<Vec3> pa = sample_surface_mt(a, na, params.seed, params.threads);
  const std::vector<Vec3> pb = sample_surface_mt(b, nb, params.seed ^ 0x5bd1e995ull, params.threads);
  std::vector<double> dab = nearest_distances(b, pa, params.tile_faces, params.threads);
  std::vector<double> dba = nearest_distances(a, pb, params.tile_faces, params.threads);
  SymmetricDistance r;
  std::vector<double> all;
  all.reserve(dab.size() + dba.size());
  all.insert(all.end(), dab.begin(), dab.end());
  all.insert(all.end(), dba.begin(), dba.end());
  r.a_to_b = distance_stats(std::move(dab));
  r.b_to_a = distance_stats(std::move(dba));
  r.both = distance_stats(std::move(all));
  return r;
}

std::vector<Vec3> surface_samples(const TriangleSoup& soup, const DistanceParams& params) {
  const double area = soup.area();
  if (soup.num_faces() == 0 || !(area > 0)) throw UsageError("distance: the surface has no face of positive area");
  return sample_surface_mt(soup, sample_count(area, params), params.seed, params.threads);
}

DistanceStats distance_to_nearby_faces(const std::vector<Vec3>& points, const TriangleSoup& capture, double margin,
                                       const DistanceParams& params) {
  if (!(margin >= 0) || !std::isfinite(margin)) throw UsageError("distance: the margin must be >= 0, got " + std::to_string(margin));
  Box3 box;
  for (const Vec3& p : points) box.extend(p);
  std::vector<uint32_t> near;
  for (std::size_t f = 0; f < capture.num_faces() && !points.empty(); ++f) {
    Box3 face;
    for (int k = 0; k < 3; ++k) face.extend(capture.corner(f, k));
    if (box.overlaps(face, margin)) near.push_back(uint32_t(f));
  }
  return distance_stats(nearest_distances(faces_of(capture, near), points, params.tile_faces, params.threads));
}

}  // namespace owt
