/// Segmentation measures of docs/quality.md: ground segmentation (area-weighted accuracy and
/// IoU against a truth class derived from geometry, so it works for any generator), plane
/// segmentation (recall / precision of true planar faces by output segments), and a planar
/// region count for low-poly models.
#include <owt/error.hpp>
#include <owt/union_find.hpp>
#include <owt/eval.hpp>

#include "core/hash.hpp"
#include "measure/nearest.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <unordered_map>

namespace owt {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Vec3 centroid(const TriangleSoup& s, std::size_t f) { return (s.corner(f, 0) + s.corner(f, 1) + s.corner(f, 2)) / 3.0; }
double face_area(const TriangleSoup& s, std::size_t f) {
  const double a = triangle_area(s.corner(f, 0), s.corner(f, 1), s.corner(f, 2));
  return std::isfinite(a) ? a : 0.0;
}
double ratio(double num, double den) { return den > 0 ? num / den : kNaN; }

void check_params(const SegmentationParams& p) {
  if (!(p.tolerance > 0) || !std::isfinite(p.tolerance))
    throw UsageError("segmentation tolerance must be a positive number of metres");
  if (!(p.min_face_area >= 0) || !(p.min_segment_area >= 0))
    throw UsageError("segmentation minimum areas must be non-negative");
}

/// A true planar face prepared for "does this point project onto it" queries.
struct PlanarFace {
  std::size_t building = 0, face = 0;
  Vec3 n;
  double d = 0;
  Vec3 origin, u, v;
  std::vector<std::array<double, 2>> ring;
  Box3 box;  // polygon box grown by the tolerance

  bool contains_projection(const Vec3& p) const {
    const Vec3 r = p - origin;
    const double x = dot(r, u), y = dot(r, v);
    bool inside = false;  // even-odd rule
    for (std::size_t i = 0, j = ring.size() - 1; i < ring.size(); j = i++) {
      const auto& a = ring[i];
      const auto& b = ring[j];
      if ((a[1] > y) != (b[1] > y) && x < (b[0] - a[0]) * (y - a[1]) / (b[1] - a[1]) + a[0]) inside = !inside;
    }
    return inside;
  }
};

}  // namespace

GroundSegmentationStats ground_segmentation(const TriangleSoup& result, const std::vector<int32_t>& label,
                                            const TriangleSoup& true_buildings, const TriangleSoup& true_terrain,
                                            const SegmentationParams& params) {
  check_params(params);
  if (label.size() != result.num_faces())
    throw UsageError("ground segmentation: " + std::to_string(label.size()) + " labels for " +
                     std::to_string(result.num_faces()) + " faces");
  const measure_detail::NearestTriangle tb(true_buildings), tt(true_terrain);
  const std::size_t n = result.num_faces();
  std::vector<uint8_t> truth_class(n, 2);
  measure_detail::parallel_for_index(n, params.threads, [&](std::size_t b, std::size_t e) {
    for (std::size_t f = b; f < e; ++f) {
      const Vec3 c = centroid(result, f);
      const double db = tb.nearest(c).distance, dt = tt.nearest(c).distance;
      if (db <= params.tolerance && db < dt)
        truth_class[f] = 1;
      else if (dt <= params.tolerance)
        truth_class[f] = 0;
      else
        truth_class[f] = 2;
    }
  });
  GroundSegmentationStats s;
  for (std::size_t f = 0; f < n; ++f) {
    const int p = label[f] == 0 || label[f] == 1 ? label[f] : 2;
    const double a = face_area(result, f);
    s.confusion[truth_class[f]][p] += a;
    s.area += a;
  }
  const auto& c = s.confusion;
  auto row = [&](int t) { return c[t][0] + c[t][1] + c[t][2]; };
  auto col = [&](int p) { return c[0][p] + c[1][p] + c[2][p]; };
  const double building_agree = c[1][1] + (c[0][0] + c[0][2] + c[2][0] + c[2][2]);
  s.building_accuracy = ratio(building_agree, s.area);
  s.accuracy = ratio(c[0][0] + c[1][1] + c[2][2], s.area);
  s.iou_building = ratio(c[1][1], row(1) + col(1) - c[1][1]);
  s.iou_ground = ratio(c[0][0], row(0) + col(0) - c[0][0]);
  return s;
}

PlaneSegmentationStats plane_segmentation(const TriangleSoup& result, const std::vector<int32_t>& segment,
                                          const Truth& truth, const SegmentationParams& params) {
  check_params(params);
  if (segment.size() != result.num_faces())
    throw UsageError("plane segmentation: " + std::to_string(segment.size()) + " segment ids for " +
                     std::to_string(result.num_faces()) + " faces");
  // Every true wall/roof competes for result faces (small ones too, so that faces on a small
  // true face are not credited to a big neighbour); only the large ones count in recall.
  std::vector<PlanarFace> planes;
  for (std::size_t bi = 0; bi < truth.buildings.size(); ++bi) {
    const TrueBuilding& b = truth.buildings[bi];
    for (std::size_t fi = 0; fi < b.faces.size(); ++fi) {
      const TrueFace& tf = b.faces[fi];
      if (tf.type != "wall" && tf.type != "roof") continue;
      PlanarFace pf;
      pf.building = bi;
      pf.face = fi;
      pf.n = {tf.plane[0], tf.plane[1], tf.plane[2]};
      pf.d = tf.plane[3];
      pf.origin = tf.polygon[0];
      const Vec3 helper = std::fabs(pf.n.x) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
      pf.u = normalized(cross(helper, pf.n));
      pf.v = cross(pf.n, pf.u);
      for (const Vec3& p : tf.polygon) {
        pf.ring.push_back({dot(p - pf.origin, pf.u), dot(p - pf.origin, pf.v)});
        pf.box.extend(p);
      }
      const Vec3 grow{params.tolerance, params.tolerance, params.tolerance};
      pf.box.min -= grow;
      pf.box.max += grow;
      planes.push_back(std::move(pf));
    }
  }
  // XY bucket grid over the grown plane boxes, so each result face tests only nearby planes.
  Box3 all;
  for (const PlanarFace& pf : planes) {
    all.extend(pf.box.min);
    all.extend(pf.box.max);
  }
  const int G = planes.size() > 16 ? 64 : 1;
  std::vector<std::vector<uint32_t>> cells(static_cast<std::size_t>(G) * G);
  const double cx = all.empty() ? 1 : std::max(all.extent().x, 1e-9) / G;
  const double cy = all.empty() ? 1 : std::max(all.extent().y, 1e-9) / G;
  auto cell_of = [&](double v, double lo, double size) {
    return std::clamp(static_cast<int>(std::floor((v - lo) / size)), 0, G - 1);
  };
  for (std::size_t k = 0; k < planes.size(); ++k) {
    const Box3& b = planes[k].box;
    for (int i = cell_of(b.min.x, all.min.x, cx); i <= cell_of(b.max.x, all.min.x, cx); ++i)
      for (int j = cell_of(b.min.y, all.min.y, cy); j <= cell_of(b.max.y, all.min.y, cy); ++j)
        cells[static_cast<std::size_t>(i) * G + j].push_back(static_cast<uint32_t>(k));
  }
  const std::size_t n = result.num_faces();
  std::vector<int> owner(n, -1);
  if (!planes.empty())
    measure_detail::parallel_for_index(n, params.threads, [&](std::size_t b, std::size_t e) {
      for (std::size_t f = b; f < e; ++f) {
        const Vec3 c = centroid(result, f);
        if (!(c.x >= all.min.x && c.x <= all.max.x && c.y >= all.min.y && c.y <= all.max.y)) continue;
        const auto& cand = cells[static_cast<std::size_t>(cell_of(c.x, all.min.x, cx)) * G +
                                 static_cast<std::size_t>(cell_of(c.y, all.min.y, cy))];
        double best = params.tolerance;
        for (uint32_t k : cand) {
          const PlanarFace& pf = planes[k];
          if (c.x < pf.box.min.x || c.y < pf.box.min.y || c.z < pf.box.min.z || c.x > pf.box.max.x ||
              c.y > pf.box.max.y || c.z > pf.box.max.z)
            continue;
          const double dist = std::fabs(dot(pf.n, c) + pf.d);
          // Nearest plane wins; equal distances go to the lower index (independent of order).
          if ((dist < best || (dist == best && (owner[f] < 0 || static_cast<int>(k) < owner[f]))) &&
              pf.contains_projection(c)) {
            best = dist;
            owner[f] = static_cast<int>(k);
          }
        }
      }
    });
  std::map<int32_t, double> segment_area;
  std::vector<std::map<int32_t, double>> overlap(planes.size());
  for (std::size_t f = 0; f < n; ++f) {
    if (segment[f] < 0) continue;
    const double a = face_area(result, f);
    segment_area[segment[f]] += a;
    if (owner[f] >= 0) overlap[static_cast<std::size_t>(owner[f])][segment[f]] += a;
  }
  PlaneSegmentationStats s;
  std::map<int32_t, bool> matched_segment;
  for (std::size_t k = 0; k < planes.size(); ++k) {
    const TrueFace& tf = truth.buildings[planes[k].building].faces[planes[k].face];
    if (tf.area < params.min_face_area) continue;
    PlaneSegmentationStats::Face r;
    r.building = truth.buildings[planes[k].building].id;
    r.face = tf.id;
    r.type = tf.type;
    r.area = tf.area;
    for (const auto& [seg, a] : overlap[k])
      if (a > r.overlap) r.overlap = a, r.best_segment = seg;  // ties keep the smaller id
    if (r.best_segment >= 0) {
      r.segment_area = segment_area[r.best_segment];
      r.matched = r.overlap >= 0.5 * r.area && r.overlap >= 0.5 * r.segment_area;
    }
    ++s.true_faces;
    if (r.matched) {
      ++s.matched_faces;
      matched_segment[r.best_segment] = true;
    }
    s.faces.push_back(std::move(r));
  }
  for (const auto& [seg, a] : segment_area)
    if (a >= params.min_segment_area || matched_segment.count(seg)) ++s.segments;
  s.matched_segments = matched_segment.size();
  s.recall = s.true_faces ? static_cast<double>(s.matched_faces) / static_cast<double>(s.true_faces) : kNaN;
  s.precision = s.segments ? static_cast<double>(s.matched_segments) / static_cast<double>(s.segments) : kNaN;
  return s;
}

std::size_t count_planar_regions(const TriangleSoup& soup, double angle_deg, double offset) {
  const std::size_t n = soup.num_faces();
  // Weld vertices by exact position.
  struct Key {
    double x, y, z;
    bool operator==(const Key& o) const { return x == o.x && y == o.y && z == o.z; }
  };
  struct KeyHash {
    std::size_t operator()(const Key& k) const {
      std::hash<double> h;
      return h(k.x) * 73856093u ^ h(k.y) * 19349663u ^ h(k.z) * 83492791u;
    }
  };
  std::unordered_map<Key, uint32_t, KeyHash> weld;
  std::vector<uint32_t> vid(soup.num_vertices());
  for (std::size_t i = 0; i < soup.num_vertices(); ++i) {
    const Vec3& p = soup.positions[i];
    vid[i] = weld.emplace(Key{p.x, p.y, p.z}, static_cast<uint32_t>(weld.size())).first->second;
  }
  std::vector<Vec3> normal(n);
  std::vector<char> valid(n, 0);
  for (std::size_t f = 0; f < n; ++f) {
    const Vec3 av = triangle_area_vector(soup.corner(f, 0), soup.corner(f, 1), soup.corner(f, 2));
    const double l = norm(av);
    if (l > 0 && std::isfinite(l)) normal[f] = av / l, valid[f] = 1;
  }
  UnionFind<std::size_t> sets(n);
  const double cos_max = std::cos(angle_deg * M_PI / 180.0);
  auto same_plane = [&](std::size_t f, std::size_t g) {
    if (dot(normal[f], normal[g]) < cos_max) return false;
    const Vec3 cf = centroid(soup, f), cg = centroid(soup, g);
    return std::fabs(dot(normal[f], cg - cf)) <= offset && std::fabs(dot(normal[g], cf - cg)) <= offset;
  };
  std::unordered_map<uint64_t, std::vector<std::size_t>> edges;
  for (std::size_t f = 0; f < n; ++f) {
    if (!valid[f]) continue;
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = vid[soup.triangles[f][k]], b = vid[soup.triangles[f][(k + 1) % 3]];
      edges[hash_detail::undirected_edge_key(a, b)].push_back(f);
    }
  }
  for (const auto& [key, faces] : edges)
    for (std::size_t i = 0; i < faces.size(); ++i)
      for (std::size_t j = i + 1; j < faces.size(); ++j)
        if (same_plane(faces[i], faces[j])) sets.unite(faces[i], faces[j]);
  std::size_t regions = 0;
  for (std::size_t f = 0; f < n; ++f)
    if (valid[f] && sets.find(f) == f) ++regions;
  return regions;
}

}  // namespace owt
