/// Low-poly building models (issue 6, first part): per building, the boundaries of its planar
/// segments (and its outline against the ground) are chained into cycles, reduced to the corners
/// where three or more regions meet, the corners placed where their planes intersect (least
/// squares), the polygons triangulated into a closed solid and validated; a building whose solid
/// fails gets a footprint prism. See docs/lod.md.
#include <owt/diagnose.hpp>
#include <owt/distance.hpp>
#include <owt/error.hpp>
#include <owt/lod.hpp>
#include <owt/outer_boundary.hpp>
#include <owt/union_find.hpp>
#include <owt/mesh.hpp>
#include <owt/polygon.hpp>

#include "core/hash.hpp"
#include "core/param_check.hpp"
#include "lod/region_cycles.hpp"
#include "lod/roof_driven.hpp"
#include "lod/roof_partition.hpp"
#include "lod/wall_snap.hpp"

#include <Eigen/Dense>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>
#include <numeric>
#include <sstream>
#include <unordered_map>

namespace owt {
namespace {

constexpr int kGround = -1;  // region id of everything outside the building (ground, other, mesh border)
constexpr int kNone = -2;    // no neighbour: a mesh boundary edge away from the ground

struct DEdge {
  uint32_t u, v;
  int label;  // region on the other side (segment cycles) or on this side (outline); kNone = gap
  bool gap;   // a mesh boundary edge
};

struct Run {
  int label;
  double length;
  Vec3 start;  // mesh position of the corner where this run begins
};

using hash_detail::edge_key;

/// Chains directed edges into closed cycles (edge indices in order). Edges left on open chains
/// are reported through `open`.
std::vector<std::vector<std::size_t>> chain_cycles(const std::vector<DEdge>& edges, bool* open) {
  std::unordered_map<uint32_t, std::vector<std::size_t>> out;
  out.reserve(edges.size());
  for (std::size_t i = 0; i < edges.size(); ++i) out[edges[i].u].push_back(i);
  std::vector<char> used(edges.size(), 0);
  std::vector<std::vector<std::size_t>> cycles;
  *open = false;
  for (std::size_t s = 0; s < edges.size(); ++s) {
    if (used[s]) continue;
    std::vector<std::size_t> cyc;
    std::size_t e = s;
    bool closed = false;
    while (true) {
      used[e] = 1;
      cyc.push_back(e);
      const uint32_t v = edges[e].v;
      if (v == edges[s].u) { closed = true; break; }
      std::size_t next = edges.size();
      auto it = out.find(v);
      if (it != out.end())
        for (std::size_t c : it->second)
          if (!used[c]) { next = c; break; }
      if (next == edges.size()) break;
      e = next;
    }
    if (closed) cycles.push_back(std::move(cyc));
    else *open = true;
  }
  return cycles;
}

/// Runs of equal labels along a cycle; runs shorter than `min_run` are removed (shortest first)
/// and equal neighbours merged.
std::vector<Run> reduce_runs(const std::vector<DEdge>& edges, const std::vector<std::size_t>& cyc,
                             const std::vector<Vec3>& pos, double min_run) {
  std::vector<Run> runs;
  for (std::size_t e : cyc) {
    const DEdge& d = edges[e];
    if (d.label == kNone) continue;  // gaps join their neighbours
    const double l = norm(pos[d.v] - pos[d.u]);
    if (!runs.empty() && runs.back().label == d.label) runs.back().length += l;
    else runs.push_back({d.label, l, pos[d.u]});
  }
  if (runs.size() > 1 && runs.front().label == runs.back().label) {
    runs.front().length += runs.back().length;
    runs.front().start = runs.back().start;
    runs.pop_back();
  }
  while (runs.size() > 1) {
    std::size_t best = 0;
    for (std::size_t i = 1; i < runs.size(); ++i)
      if (runs[i].length < runs[best].length) best = i;
    if (runs[best].length >= min_run) break;
    const std::size_t n = runs.size();
    const std::size_t prev = (best + n - 1) % n, next = (best + 1) % n;
    if (n == 2) { runs.erase(runs.begin() + best); break; }
    if (runs[prev].label == runs[next].label) {
      runs[prev].length += runs[best].length + runs[next].length;
      // remove best and next (keeping indices valid: erase the larger index first)
      std::size_t a = std::max(best, next), b = std::min(best, next);
      runs.erase(runs.begin() + a);
      runs.erase(runs.begin() + b);
    } else {
      runs[prev].length += 0.5 * runs[best].length;
      runs[next].length += 0.5 * runs[best].length;
      runs[next].start = 0.5 * (runs[best].start + runs[next].start);
      runs.erase(runs.begin() + best);
    }
  }
  return runs;
}

struct PlaneEq {
  Vec3 n;
  double d;
};

/// Least-squares point of planes, pulled towards p0 with weight `reg` (per plane).
Vec3 solve_corner(const std::vector<PlaneEq>& planes, const Vec3& p0, double reg) {
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  // Work relative to p0 so that large coordinates keep precision.
  for (const PlaneEq& p : planes) {
    Eigen::Vector3d n(p.n.x, p.n.y, p.n.z);
    const double r = p.d + dot(p.n, p0);  // residual at p0
    A += n * n.transpose();
    b -= n * r;
  }
  const double lambda = std::max(reg, 1e-12) * double(planes.size());
  A += lambda * Eigen::Matrix3d::Identity();
  Eigen::Vector3d x = A.ldlt().solve(b);
  return p0 + Vec3{x.x(), x.y(), x.z()};
}

double signed_volume(const TriangleSoup& s) {
  double v = 0;
  for (const Tri& t : s.triangles) {
    const Vec3 &a = s.positions[t[0]], &b = s.positions[t[1]], &c = s.positions[t[2]];
    v += dot(a, cross(b, c));
  }
  return v / 6.0;
}

}  // namespace

/// Fills polygons / solid / volume of `m` from corner positions and index polygons; flips the
/// whole model when it is oriented inward. Returns an error text (empty when triangulated).
std::string lod_detail::assemble(BuildingModel& m, const std::vector<Vec3>& corners,
                     const std::vector<std::vector<int>>& polys, const std::vector<SurfaceType>& types) {
  m.polygons.clear();
  m.polygon_types.clear();
  m.solid = TriangleSoup{};
  // Relative coordinates for the volume: subtract the first corner.
  std::vector<int> remap(corners.size(), -1);
  for (std::size_t i = 0; i < polys.size(); ++i) {
    std::vector<Vec3> poly;
    for (int c : polys[i]) poly.push_back(corners[c]);
    auto tris = triangulate_polygon_indices(poly);
    if (tris.size() + 2 != poly.size()) {
      std::ostringstream os;
      os << to_cityjson_name(types[i]) << " polygon " << i << " (" << poly.size() << " corners) does not triangulate";
      return os.str();
    }
    for (int c : polys[i])
      if (remap[c] < 0) {
        remap[c] = int(m.solid.positions.size());
        m.solid.positions.push_back(corners[c]);
      }
    for (const auto& t : tris)
      m.solid.triangles.push_back(
          {uint32_t(remap[polys[i][t[0]]]), uint32_t(remap[polys[i][t[1]]]), uint32_t(remap[polys[i][t[2]]])});
    m.polygons.push_back(std::move(poly));
    m.polygon_types.push_back(types[i]);
  }
  m.volume = 0;
  if (m.solid.positions.empty()) return "no polygons";
  TriangleSoup rel = m.solid;
  const Vec3 o = rel.positions[0];
  for (Vec3& p : rel.positions) p -= o;
  m.volume = signed_volume(rel);
  if (m.volume < 0) {
    m.volume = -m.volume;
    for (auto& p : m.polygons) std::reverse(p.begin(), p.end());
    for (Tri& t : m.solid.triangles) std::swap(t[1], t[2]);
  }
  return {};
}

namespace {
using lod_detail::assemble;



/// The floor height of building b: the ground_quantile of the heights of its edges against
/// ground faces (against anything outside the building when none); *seam_median their median.
/// Returns an error text when the building has no such edge.
std::string ground_seam(const TriangleSoup& soup, const Segmentation& seg, const std::vector<Plane>& planes,
                        const std::vector<int32_t>& fbuild, const std::vector<int32_t>& fseg, int b,
                        const std::vector<uint32_t>& faces, const std::unordered_map<uint64_t, uint32_t>& dmap,
                        const LodParams& prm, double* ground_z, double* seam_median_out) {
  const auto region = [&](uint32_t f) -> int {
    if (fbuild[f] != b) return kGround;
    const int s = fseg[f];
    return (s >= 0 && std::size_t(s) < planes.size()) ? s : kGround;
  };
  const auto& pos = soup.positions;
  // Ground height: median z of the building's edges against ground faces (or against anything
  // outside the building when none).
  std::vector<double> zs, zs_ground;
  for (uint32_t f : faces) {
    const int r = region(f);
    if (r == kGround) continue;
    const Tri& t = soup.triangles[f];
    for (int k = 0; k < 3; ++k) {
      const uint32_t u = t[k], v = t[(k + 1) % 3];
      auto it = dmap.find(edge_key(v, u));
      if (it == dmap.end()) continue;
      if (region(it->second) != kGround) continue;
      (seg.label[it->second] == 0 ? zs_ground : zs).push_back(0.5 * (pos[u].z + pos[v].z));
    }
  }
  if (!zs_ground.empty()) zs.swap(zs_ground);
  if (zs.empty()) return "no outline against the ground";
  // The ground plane at the ground_quantile of the seam heights; mesh gaps are judged against
  // the median seam height (on sloped terrain the seam rises above the low ground plane).
  std::nth_element(zs.begin(), zs.begin() + zs.size() / 2, zs.end());
  const double seam_median = zs[zs.size() / 2];
  {
    const std::size_t k = std::size_t(std::lround(prm.ground_quantile * double(zs.size() - 1)));
    std::nth_element(zs.begin(), zs.begin() + k, zs.end());
    *ground_z = zs[k];
  }
  *seam_median_out = seam_median;
  return {};
}

/// Boundary edges of building b per segment (label = neighbour region) and of its outline
/// (label = own segment). Mesh boundary edges (holes, cracks along creases) are gaps: near the
/// ground (below seam_median + ground_gap_height) they count as ground seam, elsewhere they
/// carry no neighbour and drop out of the runs.
void boundary_edges(const TriangleSoup& soup, const std::vector<Plane>& planes, const std::vector<int32_t>& fbuild,
                    const std::vector<int32_t>& fseg, int b, const std::vector<uint32_t>& faces,
                    const std::unordered_map<uint64_t, uint32_t>& dmap, const LodParams& prm, double seam_median,
                    std::map<int, std::vector<DEdge>>& seg_edges, std::vector<DEdge>& outline) {
  const auto region = [&](uint32_t f) -> int {
    if (fbuild[f] != b) return kGround;
    const int s = fseg[f];
    return (s >= 0 && std::size_t(s) < planes.size()) ? s : kGround;
  };
  const auto& pos = soup.positions;
  for (uint32_t f : faces) {
    const int r = region(f);
    if (r == kGround) continue;
    const Tri& t = soup.triangles[f];
    for (int k = 0; k < 3; ++k) {
      const uint32_t u = t[k], v = t[(k + 1) % 3];
      auto it = dmap.find(edge_key(v, u));
      int nr;
      bool gap = false;
      if (it != dmap.end()) {
        nr = region(it->second);
      } else {
        gap = true;
        nr = 0.5 * (pos[u].z + pos[v].z) - seam_median < prm.ground_gap_height ? kGround : kNone;
      }
      if (nr != r) seg_edges[r].push_back({u, v, nr, gap});
      if (nr == kGround) outline.push_back({u, v, r, gap});
      else if (nr == kNone) outline.push_back({u, v, kNone, gap});
    }
  }
}

/// Corners keyed by their (sorted) region triple, with the sum and count of their mesh positions.
struct CornerTable {
  std::map<std::array<int, 3>, int> id;
  std::vector<std::array<int, 3>> key;
  std::vector<Vec3> sum;
  std::vector<int> count;
  /// The id of the corner of regions a, b2, c (made on first use); adds p to its mesh position
  /// when `seen` (an inferred corner has none of its own).
  int corner(int a, int b2, int c, const Vec3& p, bool seen = true) {
    std::array<int, 3> k{a, b2, c};
    std::sort(k.begin(), k.end());
    auto [it, inserted] = id.emplace(k, int(key.size()));
    if (inserted) {
      key.push_back(k);
      sum.push_back(Vec3{0, 0, 0});
      count.push_back(0);
    }
    if (seen) {
      sum[it->second] += p;
      ++count[it->second];
    }
    return it->second;
  }
};

/// The outer boundary of a region: the cycle with the largest area about `axis` (inner cycles
/// are holes or islands; an island segment has fewer than 3 runs and drops out, a real hole
/// leaves the model open and fails validation), reduced to runs. Returns an error text.
std::string outer_runs(const std::vector<DEdge>& edges, const char* what, int id, const Vec3& axis,
                       const std::vector<Vec3>& pos, double min_run_length, std::vector<Run>* runs) {
  bool open = false;
  auto cycles = chain_cycles(edges, &open);
  std::size_t best = cycles.size();
  double best_area = 0;
  for (std::size_t i = 0; i < cycles.size(); ++i) {
    std::vector<Vec3> poly;
    const Vec3 o = pos[edges[cycles[i][0]].u];
    for (std::size_t e : cycles[i]) poly.push_back(pos[edges[e].u] - o);
    const double area = 0.5 * dot(polygon_normal(poly), axis);
    if (area > best_area) {
      best_area = area;
      best = i;
    }
  }
  if (best == cycles.size())
    return std::string(what) + " " + std::to_string(id) + " has no closed outer boundary";
  *runs = reduce_runs(edges, cycles[best], pos, min_run_length);
  return {};
}

/// The reduced cycle of every segment with at least 3 runs and the footprint cycle (region
/// kGround) of building b. Returns an error text.
std::string region_cycles(const std::map<int, std::vector<DEdge>>& seg_edges, const std::vector<DEdge>& outline,
                          const std::vector<Plane>& planes, int b, const std::vector<Vec3>& pos, const LodParams& prm,
                          std::vector<lod_detail::RegionCycle>& cycles) {
  const auto add = [&](int region, const std::vector<Run>& runs) {
    lod_detail::RegionCycle cy;
    cy.region = region;
    for (const Run& r : runs) {
      cy.labels.push_back(r.label);
      cy.starts.push_back(r.start);
    }
    cy.inferred.assign(runs.size(), 0);
    cycles.push_back(std::move(cy));
  };
  for (const auto& [s, edges] : seg_edges) {
    std::vector<Run> runs;
    std::string err = outer_runs(edges, "segment", s, normalized(planes[s].n), pos, prm.min_run_length, &runs);
    if (!err.empty()) return err;
    if (runs.size() < 3) continue;  // a sliver: its neighbours' short runs were dropped too
    add(s, runs);
  }
  std::vector<Run> runs;
  std::string err = outer_runs(outline, "outline of building", b, Vec3{0, 0, 1}, pos, prm.min_run_length, &runs);
  if (!err.empty()) return err;
  if (runs.size() < 3) return "outline has fewer than 3 wall runs";
  add(kGround, runs);
  return {};
}

/// One corner polygon per cycle (the footprint's reversed, so that it faces down), with the
/// region of each polygon. Inferred corners add no mesh position (the cycles that saw them did).
void region_polygons(const std::vector<lod_detail::RegionCycle>& cycles, CornerTable& corners,
                     std::vector<std::vector<int>>& polys, std::vector<int>& poly_region) {
  for (const lod_detail::RegionCycle& cy : cycles) {
    const std::size_t n = cy.labels.size();
    std::vector<int> poly;
    for (std::size_t i = 0; i < n; ++i)
      poly.push_back(corners.corner(cy.region, cy.labels[(i + n - 1) % n], cy.labels[i], cy.starts[i],
                                    !cy.inferred[i]));
    if (cy.region == kGround) std::reverse(poly.begin(), poly.end());
    polys.push_back(std::move(poly));
    poly_region.push_back(cy.region);
  }
}

/// The plane of region r as a unit-normal equation (the ground: z = ground_z).
PlaneEq region_plane(const std::vector<Plane>& planes, double ground_z, int r) {
  if (r == kGround) return {{0, 0, 1}, -ground_z};
  return {normalized(planes[r].n), planes[r].d / std::max(norm(planes[r].n), 1e-300)};
}

/// Solves each corner from its planes, merges corners closer than corner_merge_distance (into
/// `uf`) and solves each merged corner from all its planes into final_pos (at the root's index).
/// Returns an error text when a corner moves more than max_corner_shift from the mesh.
std::string place_corners(const CornerTable& corners, const std::vector<Plane>& planes, double ground_z,
                          const LodParams& prm, UnionFind<int>& uf, std::vector<Vec3>& final_pos) {
  const std::size_t nc = corners.key.size();
  std::vector<Vec3> mesh_pos(nc), solved(nc);
  for (std::size_t c = 0; c < nc; ++c) {
    mesh_pos[c] = corners.sum[c] / double(corners.count[c]);
    std::vector<PlaneEq> pl;
    for (int r : corners.key[c]) pl.push_back(region_plane(planes, ground_z, r));
    solved[c] = solve_corner(pl, mesh_pos[c], prm.corner_regularization);
  }
  for (std::size_t i = 0; i < nc; ++i)
    for (std::size_t j = i + 1; j < nc; ++j)
      if (norm(solved[i] - solved[j]) < prm.corner_merge_distance) uf.unite(int(i), int(j));
  final_pos.assign(nc, Vec3{});
  for (std::size_t c = 0; c < nc; ++c) {
    if (uf.find(int(c)) != int(c)) continue;
    std::vector<int> regions;
    Vec3 p0{0, 0, 0};
    int count = 0;
    for (std::size_t o = 0; o < nc; ++o)
      if (uf.find(int(o)) == int(c)) {
        regions.insert(regions.end(), corners.key[o].begin(), corners.key[o].end());
        p0 += mesh_pos[o];
        ++count;
      }
    std::sort(regions.begin(), regions.end());
    regions.erase(std::unique(regions.begin(), regions.end()), regions.end());
    p0 = p0 / double(count);
    std::vector<PlaneEq> pl;
    for (int r : regions) pl.push_back(region_plane(planes, ground_z, r));
    final_pos[c] = count == 1 ? solved[c] : solve_corner(pl, p0, prm.corner_regularization);
    if (!is_finite(final_pos[c]) || norm(final_pos[c] - p0) > prm.max_corner_shift) {
      std::ostringstream os;
      os << "corner of regions";
      for (int r : regions) os << ' ' << r;
      os << " moves " << norm(final_pos[c] - p0) << " m from the mesh (planes nearly parallel?)";
      return os.str();
    }
  }
  return {};
}

/// The polygons over merged corners (repeated corners collapsed; polygons of fewer than 3
/// corners dropped) with their CityGML surface types. Returns an error text when the footprint collapses.
std::string merged_polygons(const std::vector<std::vector<int>>& polys, const std::vector<int>& poly_region,
                            const std::vector<Plane>& planes, UnionFind<int>& uf,
                            std::vector<std::vector<int>>& merged, std::vector<SurfaceType>& types) {
  for (std::size_t i = 0; i < polys.size(); ++i) {
    std::vector<int> p;
    for (int c : polys[i]) {
      const int r = uf.find(c);
      if (p.empty() || p.back() != r) p.push_back(r);
    }
    while (p.size() > 1 && p.front() == p.back()) p.pop_back();
    if (p.size() < 3) {
      if (poly_region[i] == kGround) return "footprint collapses to fewer than 3 corners";
      continue;
    }
    merged.push_back(std::move(p));
    const int r = poly_region[i];
    types.push_back(r == kGround ? SurfaceType::ground
                                 : (planes[r].type == PlaneType::wall ? SurfaceType::wall : SurfaceType::roof));
  }
  return {};
}

/// The stitched model of one building. Returns an empty reason on success.
std::string stitch_building(const TriangleSoup& soup, const Segmentation& seg, const std::vector<Plane>& planes,
                            const std::vector<int32_t>& fbuild,
                            const std::vector<int32_t>& fseg, int b, const std::vector<uint32_t>& faces,
                            const std::unordered_map<uint64_t, uint32_t>& dmap, const LodParams& prm,
                            BuildingModel& m, double* ground_z) {
  double seam_median = NAN;
  {
    std::string err = ground_seam(soup, seg, planes, fbuild, fseg, b, faces, dmap, prm, ground_z, &seam_median);
    if (!err.empty()) return err;
  }
  std::map<int, std::vector<DEdge>> seg_edges;
  std::vector<DEdge> outline;
  boundary_edges(soup, planes, fbuild, fseg, b, faces, dmap, prm, seam_median, seg_edges, outline);
  if (seg_edges.empty()) return "no planar segments";
  if (outline.empty()) return "no outline against the ground";

  std::vector<lod_detail::RegionCycle> cycles;
  std::string err = region_cycles(seg_edges, outline, planes, b, soup.positions, prm, cycles);
  if (!err.empty()) return err;
  lod_detail::insert_lost_neighbours(
      cycles, [&](int r) { return region_plane(planes, *ground_z, r).n; }, prm.degenerate_corner_sine);
  CornerTable corners;
  std::vector<std::vector<int>> polys;
  std::vector<int> poly_region;
  region_polygons(cycles, corners, polys, poly_region);

  UnionFind<int> uf(corners.key.size());
  std::vector<Vec3> final_pos;
  err = place_corners(corners, planes, *ground_z, prm, uf, final_pos);
  if (!err.empty()) return err;
  std::vector<std::vector<int>> merged;
  std::vector<SurfaceType> types;
  err = merged_polygons(polys, poly_region, planes, uf, merged, types);
  if (!err.empty()) return err;
  m.status = ModelStatus::ok;
  m.method = ModelMethod::stitched;
  return assemble(m, final_pos, merged, types);
}

}  // namespace

BuildingModel footprint_prism(const std::vector<Vec3>& points, double z0, double z1, double simplify) {
  BuildingModel m;
  m.status = ModelStatus::fallback;
  m.method = ModelMethod::prism;
  std::vector<std::array<double, 2>> xy;
  xy.reserve(points.size());
  for (const Vec3& p : points) xy.push_back({p.x, p.y});
  auto hull = convex_hull(std::move(xy));
  // Simplify: drop the corner that lies closest to the chord of its neighbours while that is
  // under `simplify` (rounded building corners give many nearly collinear hull points).
  while (hull.size() > 3) {
    std::size_t best = 0;
    double best_d = INFINITY;
    for (std::size_t i = 0; i < hull.size(); ++i) {
      const auto& a = hull[(i + hull.size() - 1) % hull.size()];
      const auto& p = hull[i];
      const auto& c = hull[(i + 1) % hull.size()];
      const double ex = c[0] - a[0], ey = c[1] - a[1];
      const double len = std::hypot(ex, ey);
      const double d = len > 0 ? std::abs(ex * (p[1] - a[1]) - ey * (p[0] - a[0])) / len : 0;
      if (d < best_d) {
        best_d = d;
        best = i;
      }
    }
    if (best_d >= simplify) break;
    hull.erase(hull.begin() + best);
  }
  if (hull.empty() || !(z1 > z0)) return m;
  const int n = int(hull.size());
  std::vector<Vec3> corners;
  for (const auto& h : hull) corners.push_back({h[0], h[1], z0});
  for (const auto& h : hull) corners.push_back({h[0], h[1], z1});
  std::vector<std::vector<int>> polys;
  std::vector<SurfaceType> types;
  std::vector<int> ground, roof;
  for (int i = n - 1; i >= 0; --i) ground.push_back(i);
  for (int i = 0; i < n; ++i) roof.push_back(n + i);
  polys.push_back(roof);
  types.push_back(SurfaceType::roof);
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    polys.push_back({i, j, n + j, n + i});
    types.push_back(SurfaceType::wall);
  }
  polys.push_back(ground);
  types.push_back(SurfaceType::ground);
  std::string err = assemble(m, corners, polys, types);
  if (!err.empty()) {
    m.polygons.clear();
    m.polygon_types.clear();
    m.solid = TriangleSoup{};
  }
  return m;
}

const char* to_cityjson_name(SurfaceType t) {
  switch (t) {
    case SurfaceType::roof: return "RoofSurface";
    case SurfaceType::wall: return "WallSurface";
    case SurfaceType::ground: return "GroundSurface";
  }
  return "WallSurface";
}

const char* to_string(ModelStatus s) {
  switch (s) {
    case ModelStatus::ok: return "ok";
    case ModelStatus::partial: return "partial";
    case ModelStatus::fallback: return "fallback";
    case ModelStatus::failed: return "failed";
  }
  return "failed";
}

const char* to_string(ModelMethod m) {
  switch (m) {
    case ModelMethod::none: return "none";
    case ModelMethod::stitched: return "stitched";
    case ModelMethod::roof_driven: return "roof_driven";
    case ModelMethod::prism: return "prism";
  }
  return "none";
}

std::string validate_model(const BuildingModel& m, const LodParams& params) {
  if (m.polygons.empty() || m.solid.triangles.empty()) return "empty model";
  if (m.polygons.size() != m.polygon_types.size()) return "polygon types do not match polygons";
  const ManifoldCheck mc = check_manifold(m.solid);
  if (mc.boundary_edges > 0) return "not closed (" + std::to_string(mc.boundary_edges) + " boundary edges)";
  if (!mc.manifold()) {
    std::ostringstream os;
    os << "not a 2-manifold (" << mc.nonmanifold_edges << " non-manifold edges, " << mc.inconsistent_edges
       << " inconsistent edges, " << mc.nonmanifold_vertices << " non-manifold vertices, "
       << mc.degenerate_faces << " degenerate faces)";
    return os.str();
  }
  if (mc.components != 1) return std::to_string(mc.components) + " components";
  for (std::size_t i = 0; i < m.polygons.size(); ++i) {
    const auto& poly = m.polygons[i];
    const Vec3 n = normalized(polygon_normal(poly));
    if (norm(n) == 0) return "polygon " + std::to_string(i) + " is degenerate";
    Vec3 c{0, 0, 0};
    for (const Vec3& p : poly) c += p;
    c = c / double(poly.size());
    double worst = 0;
    for (const Vec3& p : poly) worst = std::max(worst, std::abs(dot(p - c, n)));
    if (worst > params.planarity_tolerance) {
      std::ostringstream os;
      os << to_cityjson_name(m.polygon_types[i]) << " polygon " << i << " is not planar (" << worst << " m)";
      return os.str();
    }
  }
  if (!(m.volume > 0)) return "volume not positive";
  if (params.check_self_intersections) {
    // Relative coordinates: exact predicates are exact either way, but keep magnitudes small.
    TriangleSoup rel = m.solid;
    const Vec3 o = rel.positions[0];
    for (Vec3& p : rel.positions) p -= o;
    const std::size_t si = count_self_intersecting_pairs(rel, 1);
    if (si > 0) return std::to_string(si) + " self-intersecting triangle pairs";
  }
  return {};
}

namespace {

using EdgeMap = std::unordered_map<uint64_t, uint32_t>;

/// Throws UsageError naming the first LodParams field that is out of range.
void check_lod_params(const LodParams& p) {
  auto need = [](bool ok, const char* field, const char* rule, auto value) {
    param_check::require(ok, "lod", field, rule, value);
  };
  need(p.min_run_length > 0, "min_run_length", "> 0", p.min_run_length);
  need(p.corner_merge_distance >= 0, "corner_merge_distance", ">= 0", p.corner_merge_distance);
  need(p.max_corner_shift > 0, "max_corner_shift", "> 0", p.max_corner_shift);
  need(p.degenerate_corner_sine >= 0 && p.degenerate_corner_sine < 1, "degenerate_corner_sine", "in [0, 1)",
       p.degenerate_corner_sine);
  need(p.planarity_tolerance > 0, "planarity_tolerance", "> 0", p.planarity_tolerance);
  need(p.corner_regularization >= 0, "corner_regularization", ">= 0", p.corner_regularization);
  need(p.fill_rings >= 0, "fill_rings", ">= 0", p.fill_rings);
  need(p.fill_max_distance >= 0, "fill_max_distance", ">= 0", p.fill_max_distance);
  need(p.footprint_simplify >= 0, "footprint_simplify", ">= 0", p.footprint_simplify);
  need(p.coplanar_angle_deg >= 0, "coplanar_angle_deg", ">= 0", p.coplanar_angle_deg);
  need(p.coplanar_distance >= 0, "coplanar_distance", ">= 0", p.coplanar_distance);
  need(p.ground_quantile >= 0 && p.ground_quantile <= 1, "ground_quantile", "in [0, 1]", p.ground_quantile);
  need(p.vertical_wall_deg >= 0, "vertical_wall_deg", ">= 0", p.vertical_wall_deg);
  need(p.footprint_cell > 0, "footprint_cell", "> 0", p.footprint_cell);
  need(p.wall_snap_max_inward >= 0, "wall_snap_max_inward", ">= 0", p.wall_snap_max_inward);
  need(p.wall_snap_max_outward >= 0, "wall_snap_max_outward", ">= 0", p.wall_snap_max_outward);
  need(p.wall_snap_min_area > 0, "wall_snap_min_area", "> 0", p.wall_snap_min_area);
  need(p.footprint_closing >= 0, "footprint_closing", ">= 0", p.footprint_closing);
  need(p.outline_tolerance >= 0, "outline_tolerance", ">= 0", p.outline_tolerance);
  need(p.min_edge_length > 0, "min_edge_length", "> 0", p.min_edge_length);
  need(p.label_truncation > 0, "label_truncation", "> 0", p.label_truncation);
  need(p.label_smoothness >= 0, "label_smoothness", ">= 0", p.label_smoothness);
  need(p.roof_part_min_area >= 0, "roof_part_min_area", ">= 0", p.roof_part_min_area);
  need(p.roof_max_slope_deg > 0 && p.roof_max_slope_deg < 90, "roof_max_slope_deg", "in (0, 90)", p.roof_max_slope_deg);
  need(p.bbox_tolerance > 0, "bbox_tolerance", "> 0", p.bbox_tolerance);
  need(p.partial_margin >= 0, "partial_margin", ">= 0", p.partial_margin);
  need(p.texture_ray_distance > 0, "texture_ray_distance", "> 0", p.texture_ray_distance);
  need(p.max_roof_planes >= 1, "max_roof_planes", ">= 1", p.max_roof_planes);
  need(p.max_lines >= 0, "max_lines", ">= 0", p.max_lines);
}

/// Directed edges (edge_key) -> face of every non-ground face and of the ground faces touching one
/// (the rest of the ground is outside every building anyway; a missing opposite edge is a mesh boundary).
EdgeMap building_edges(const TriangleSoup& soup, const Segmentation& seg) {
  const std::size_t nf = soup.num_faces();
  std::vector<char> near_building(soup.num_vertices(), 0);
  for (std::size_t f = 0; f < nf; ++f)
    if (seg.label[f] != 0)
      for (int k = 0; k < 3; ++k) near_building[soup.triangles[f][k]] = 1;
  EdgeMap dmap;
  for (std::size_t f = 0; f < nf; ++f) {
    const Tri& t = soup.triangles[f];
    if (seg.label[f] == 0 && !near_building[t[0]] && !near_building[t[1]] && !near_building[t[2]]) continue;
    for (int k = 0; k < 3; ++k) dmap.emplace(edge_key(t[k], t[(k + 1) % 3]), uint32_t(f));
  }
  return dmap;
}

/// The face across edge k of face f in `dmap` (-1 when there is none).
int64_t across(const TriangleSoup& soup, const EdgeMap& dmap, uint32_t f, int k) {
  const Tri& t = soup.triangles[f];
  auto it = dmap.find(edge_key(t[(k + 1) % 3], t[k]));
  return it == dmap.end() ? -1 : int64_t(it->second);
}

/// Building and segment per face, with the unassigned non-ground faces next to a building
/// (rounded corners, unplanar strips, small clutter) grown into the adjacent segment whose plane
/// is nearest, ring by ring (fill_rings, fill_max_distance).
void assign_faces(const TriangleSoup& soup, const Segmentation& seg, const EdgeMap& dmap, const LodParams& params,
                  std::vector<int32_t>& fbuild, std::vector<int32_t>& fseg) {
  const std::size_t nf = soup.num_faces();
  fbuild.assign(nf, -1);
  fseg.assign(nf, -1);
  std::vector<uint32_t> frontier;
  const auto valid_seg = [&](int s) { return s >= 0 && std::size_t(s) < seg.planes.size(); };
  for (std::size_t f = 0; f < nf; ++f)
    if (seg.building[f] >= 0 && valid_seg(seg.segment[f])) {
      fbuild[f] = seg.building[f];
      fseg[f] = seg.segment[f];
      frontier.push_back(uint32_t(f));
    }
  for (int ring = 0; ring < params.fill_rings && !frontier.empty(); ++ring) {
    std::vector<uint32_t> cand;
    for (uint32_t f : frontier)
      for (int k = 0; k < 3; ++k) {
        const int64_t g = across(soup, dmap, f, k);
        if (g >= 0 && fseg[g] < 0 && seg.label[g] != 0) cand.push_back(uint32_t(g));
      }
    std::sort(cand.begin(), cand.end());
    cand.erase(std::unique(cand.begin(), cand.end()), cand.end());
    std::vector<std::pair<uint32_t, int>> assign;
    for (uint32_t g : cand) {
      const Vec3 c = (soup.corner(g, 0) + soup.corner(g, 1) + soup.corner(g, 2)) / 3.0;
      int best = -1;
      double best_d = params.fill_max_distance;
      for (int k = 0; k < 3; ++k) {
        const int64_t h = across(soup, dmap, g, k);
        if (h < 0 || fseg[h] < 0) continue;
        const Plane& pl = seg.planes[fseg[h]];
        const double d = std::abs(dot(pl.n, c) + pl.d);
        if (d <= best_d) { best_d = d; best = int(h); }
      }
      if (best >= 0) assign.push_back({g, best});
    }
    frontier.clear();
    for (auto [g, h] : assign) {
      fseg[g] = fseg[h];
      fbuild[g] = fbuild[h];
      frontier.push_back(g);
    }
  }
}

/// Adjacent segments of a building whose planes agree within coplanar_angle_deg and
/// coplanar_distance become one region with a refitted plane (a slightly bent wall split in
/// two would otherwise give a corner between nearly parallel planes); fseg is renumbered to
/// the group's representative, whose entry of `planes` (a copy of seg.planes) is refitted.
void merge_coplanar_segments(const TriangleSoup& soup, const Segmentation& seg, const EdgeMap& dmap,
                             const LodParams& params, const std::vector<int32_t>& fbuild, std::vector<int32_t>& fseg,
                             std::vector<Plane>& planes) {
  const std::size_t nf = soup.num_faces();
  const std::size_t np = planes.size();
  std::vector<Vec3> csum(np, Vec3{0, 0, 0}), nsum(np, Vec3{0, 0, 0});
  std::vector<double> area(np, 0.0);
  for (std::size_t f = 0; f < nf; ++f) {
    if (fseg[f] < 0) continue;
    const Vec3 a = soup.corner(f, 0), b2 = soup.corner(f, 1), c = soup.corner(f, 2);
    const Vec3 av = triangle_area_vector(a, b2, c);
    const double ar = 0.5 * norm(av);
    csum[fseg[f]] += ar * (a + b2 + c) / 3.0;
    nsum[fseg[f]] += 0.5 * av;
    area[fseg[f]] += ar;
  }
  const double cos_max = std::cos(params.coplanar_angle_deg * M_PI / 180.0);
  UnionFind<int> groups(np);
  for (std::size_t f = 0; f < nf; ++f) {
    if (fseg[f] < 0) continue;
    for (int k = 0; k < 3; ++k) {
      const int64_t g = across(soup, dmap, uint32_t(f), k);
      if (g < 0 || fseg[g] < 0 || fseg[g] == fseg[f] || fbuild[g] != fbuild[f]) continue;
      const int a = fseg[f], c = fseg[g];
      if (groups.find(a) == groups.find(c) || area[a] <= 0 || area[c] <= 0) continue;
      const Vec3 na = normalized(planes[a].n), nc = normalized(planes[c].n);
      const Vec3 ca = csum[a] / area[a], cc = csum[c] / area[c];
      if (dot(na, nc) >= cos_max && std::abs(dot(na, cc) + planes[a].d) < params.coplanar_distance &&
          std::abs(dot(nc, ca) + planes[c].d) < params.coplanar_distance)
        groups.unite(a, c);
    }
  }
  std::vector<Vec3> gc(np, Vec3{0, 0, 0}), gn(np, Vec3{0, 0, 0});
  std::vector<double> ga(np, 0.0), gbest(np, -1.0);
  std::vector<int> merged_count(np, 0);
  for (std::size_t i = 0; i < np; ++i) {
    const int r = groups.find(int(i));
    gc[r] += csum[i];
    gn[r] += nsum[i];
    ga[r] += area[i];
    ++merged_count[r];
    if (area[i] > gbest[r]) {
      gbest[r] = area[i];
      planes[r].type = seg.planes[i].type;
    }
  }
  for (std::size_t r = 0; r < np; ++r)
    if (merged_count[r] > 1 && ga[r] > 0 && norm(gn[r]) > 0) {
      planes[r].n = normalized(gn[r]);
      planes[r].d = -dot(planes[r].n, gc[r] / ga[r]);
      planes[r].area = ga[r];
    }
  for (std::size_t f = 0; f < nf; ++f)
    if (fseg[f] >= 0) fseg[f] = groups.find(fseg[f]);
}

/// Walls within vertical_wall_deg of vertical become exactly vertical, through the area
/// centroid of their faces (a wall foot rounded by the remesher tilts the fitted plane).
void straighten_walls(const TriangleSoup& soup, const std::vector<int32_t>& fseg, const LodParams& params,
                      std::vector<Plane>& planes) {
  const std::size_t nf = soup.num_faces();
  const std::size_t np = planes.size();
  std::vector<Vec3> csum(np, Vec3{0, 0, 0});
  std::vector<double> area(np, 0.0);
  for (std::size_t f = 0; f < nf; ++f) {
    if (fseg[f] < 0) continue;
    const Vec3 a = soup.corner(f, 0), b2 = soup.corner(f, 1), c = soup.corner(f, 2);
    const double ar = triangle_area(a, b2, c);
    csum[fseg[f]] += ar * (a + b2 + c) / 3.0;
    area[fseg[f]] += ar;
  }
  const double sin_max = std::sin(params.vertical_wall_deg * M_PI / 180.0);
  for (std::size_t r = 0; r < np; ++r) {
    if (planes[r].type != PlaneType::wall || !(area[r] > 0)) continue;
    const Vec3 n = normalized(planes[r].n);
    const Vec3 h{n.x, n.y, 0.0};
    if (std::abs(n.z) >= sin_max || !(norm(h) > 0)) continue;
    planes[r].n = normalized(h);
    planes[r].d = -dot(planes[r].n, csum[r] / area[r]);
  }
}

/// Per building, 1 when it is cut by the edge of the capture: a face within partial_margin of a
/// vertex of the mesh's outer boundary (faces_near_outer_boundary).
std::vector<char> partial_buildings(const TriangleSoup& soup, const std::vector<int32_t>& fbuild, int nb,
                                    const LodParams& params) {
  std::vector<char> partial(std::size_t(std::max(nb, 0)), 0);
  const std::vector<uint8_t> near = faces_near_outer_boundary(soup, params.partial_margin);
  for (std::size_t f = 0; f < near.size(); ++f)
    if (near[f] && fbuild[f] >= 0) partial[std::size_t(fbuild[f])] = 1;
  return partial;
}

/// What the per-building steps read: the mesh, the segmentation, the merged planes, the face
/// assignment, the faces of each building and the directed-edge map.
struct LodContext {
  const TriangleSoup& soup;
  const Segmentation& seg;
  const LodParams& params;
  const std::vector<Plane>& planes;
  const std::vector<int32_t>& fbuild;
  const std::vector<int32_t>& fseg;
  const std::vector<std::vector<uint32_t>>& faces;
  const EdgeMap& dmap;
  int nb;
  bool valid_seg(int s) const { return s >= 0 && std::size_t(s) < seg.planes.size(); }
};

/// Roof-driven inputs: per building its horizontal box, the raster of its faces (neighbours
/// whose box overlaps take the pixels where they are higher) and its footprint, made lazily
/// (an earlier building's footprint is cut out of a later one's: no model overlaps another).
class FootprintCache {
 public:
  explicit FootprintCache(const LodContext& cx)
      : cx_(cx), bbox_(std::size_t(std::max(cx.nb, 0)), {INFINITY, INFINITY, -INFINITY, -INFINITY}),
        rasters_(std::size_t(std::max(cx.nb, 0))), footprints_(std::size_t(std::max(cx.nb, 0))),
        thetas_(std::size_t(std::max(cx.nb, 0)), 0.0), have_fp_(std::size_t(std::max(cx.nb, 0)), 0),
        walls_moved_(std::size_t(std::max(cx.nb, 0)), 0), unsnapped_(std::size_t(std::max(cx.nb, 0))) {
    for (int b = 0; b < cx.nb; ++b)
      for (uint32_t f : cx.faces[b])
        for (int k = 0; k < 3; ++k) {
          const Vec3 p = cx.soup.corner(f, k);
          auto& x = bbox_[b];
          x[0] = std::min(x[0], p.x); x[1] = std::min(x[1], p.y);
          x[2] = std::max(x[2], p.x); x[3] = std::max(x[3], p.y);
        }
  }
  /// Whether the boxes of buildings a and c overlap (within two footprint cells).
  bool overlaps(int a, int c) const {
    const double t = 2 * cx_.params.footprint_cell;
    return bbox_[a][0] <= bbox_[c][2] + t && bbox_[c][0] <= bbox_[a][2] + t && bbox_[a][1] <= bbox_[c][3] + t &&
           bbox_[c][1] <= bbox_[a][3] + t;
  }
  /// The footprint of building b (made with its raster and dominant angle on first use).
  const lod_detail::Ring2& footprint_of(int b) {
    if (have_fp_[b]) return footprints_[b];
    have_fp_[b] = 1;
    const auto& soup = cx_.soup;
    const auto& faces = cx_.faces;
    std::vector<uint32_t> others;
    for (int c = 0; c < cx_.nb; ++c)
      if (c != b && overlaps(b, c)) others.insert(others.end(), faces[c].begin(), faces[c].end());
    rasters_[b] = lod_detail::building_raster(soup, faces[b], others, cx_.params.footprint_cell);
    std::map<int, double> wall_area;
    for (uint32_t f : faces[b])
      if (cx_.valid_seg(cx_.fseg[f]) && cx_.planes[cx_.fseg[f]].type == PlaneType::wall)
        wall_area[cx_.fseg[f]] += triangle_area(soup.corner(f, 0), soup.corner(f, 1), soup.corner(f, 2));
    std::vector<double> ang, w;
    for (auto [s, a] : wall_area) {
      const Vec3 n = cx_.planes[s].n;
      ang.push_back(std::atan2(n.x, -n.y));  // the wall's horizontal direction
      w.push_back(a);
    }
    footprints_[b] = lod_detail::building_footprint(rasters_[b], ang, w, cx_.params, &thetas_[b]);
    if (cx_.params.wall_snap && footprints_[b].size() >= 3) {
      unsnapped_[b] = footprints_[b];
      footprints_[b] = snap_to_walls(b, footprints_[b]);
    }
    return footprints_[b];
  }
  /// Makes building b's footprint the one before the wall snap (when its model failed with the
  /// snapped one); later buildings then subtract that one. False when the snap moved nothing.
  bool unsnap(int b) {
    if (walls_moved_[b] == 0 || unsnapped_[b].size() < 3) return false;
    footprints_[b] = unsnapped_[b];
    walls_moved_[b] = 0;
    return true;
  }
  /// Edges of building b's footprint moved by the wall snap.
  int walls_moved(int b) const { return walls_moved_[b]; }
  const lod_detail::BuildingRaster& raster(int b) const { return rasters_[b]; }
  double theta(int b) const { return thetas_[b]; }

 private:
  static constexpr double kWallCell = 2.0;  // bucket size (m) of the vertical-surface index

  /// Vertical faces (|n.z| <= 0.25) of the whole surface, of any label, bucketed in XY; made
  /// on first use. Each keeps its building (-1: none).
  void index_walls() {
    if (walls_indexed_) return;
    walls_indexed_ = true;
    const TriangleSoup& soup = cx_.soup;
    const BareEarth& earth = cx_.seg.bare_earth;
    for (std::size_t f = 0; f < soup.num_faces(); ++f) {
      const Vec3 a = soup.corner(f, 0), b = soup.corner(f, 1), c = soup.corner(f, 2);
      const Vec3 nn = cross(b - a, c - a);
      const double len = norm(nn);
      if (!(len > 0) || std::abs(nn.z) > 0.25 * len) continue;
      const double h = std::hypot(nn.x, nn.y);
      lod_detail::WallSample w;
      const Vec3 m = (a + b + c) / 3.0;
      w.c = {m.x, m.y};
      w.z = m.z;
      w.area = 0.5 * len;
      w.n = {nn.x / h, nn.y / h};
      w.floor = earth.empty() ? -INFINITY : earth.height(m.x, m.y);
      wall_building_.push_back(f < cx_.fbuild.size() ? cx_.fbuild[f] : -1);
      wall_bucket_[bucket_key(w.c)].push_back(uint32_t(walls_.size()));
      walls_.push_back(w);
    }
  }
  static uint64_t bucket_key(lod_detail::P2 p) {
    return cell_key(int(std::floor(p.x / kWallCell)), int(std::floor(p.y / kWallCell)));
  }
  static uint64_t cell_key(int i, int j) { return hash_detail::pack_pair(uint32_t(i), uint32_t(j));
  }

  /// Footprint `fp` of building b with its edges moved to the observed walls (wall_snap.hpp):
  /// the vertical surface near it that is not another building's, and per edge the eave height
  /// (a low quantile of the raster's top half a metre inside the edge).
  lod_detail::Ring2 snap_to_walls(int b, const lod_detail::Ring2& fp) {
    index_walls();
    const LodParams& prm = cx_.params;
    const double reach = std::max(prm.wall_snap_max_inward, prm.wall_snap_max_outward) + kWallCell;
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (const auto& q : fp) {
      x0 = std::min(x0, q.x); y0 = std::min(y0, q.y);
      x1 = std::max(x1, q.x); y1 = std::max(y1, q.y);
    }
    std::vector<lod_detail::WallSample> near;
    for (int i = int(std::floor((x0 - reach) / kWallCell)); i <= int(std::floor((x1 + reach) / kWallCell)); ++i)
      for (int j = int(std::floor((y0 - reach) / kWallCell)); j <= int(std::floor((y1 + reach) / kWallCell)); ++j) {
        auto it = wall_bucket_.find(cell_key(i, j));
        if (it == wall_bucket_.end()) continue;
        for (uint32_t k : it->second)
          if (wall_building_[k] < 0 || wall_building_[k] == b) near.push_back(walls_[k]);
      }
    const lod_detail::BuildingRaster& R = rasters_[b];
    const lod_detail::Grid& g = R.grid;
    std::vector<double> eave(fp.size(), NAN);
    for (std::size_t e = 0; e < fp.size(); ++e) {
      const lod_detail::P2 a = fp[e], d = fp[(e + 1) % fp.size()] - a;
      const double len = lod_detail::norm2(d);
      if (!(len > 0)) continue;
      const lod_detail::P2 u = (1.0 / len) * d, in{-u.y, u.x};
      std::vector<double> zs;
      for (double t = 0.5 * g.cell; t < len; t += g.cell) {
        const lod_detail::P2 q = a + t * u + 0.5 * in;
        const int i = int(std::floor((q.x - g.x0) / g.cell)), j = int(std::floor((q.y - g.y0) / g.cell));
        if (i < 0 || j < 0 || i >= g.nx || j >= g.ny) continue;
        const float z = R.top[std::size_t(j) * std::size_t(g.nx) + std::size_t(i)];
        if (std::isfinite(z)) zs.push_back(z);
      }
      if (zs.empty()) continue;
      std::sort(zs.begin(), zs.end());
      eave[e] = zs[std::size_t(0.2 * double(zs.size() - 1))];
    }
    lod_detail::WallSnapParams wp;
    wp.max_inward = prm.wall_snap_max_inward;
    wp.max_outward = prm.wall_snap_max_outward;
    wp.min_area = prm.wall_snap_min_area;
    wp.min_edge_length = prm.min_edge_length;
    int moved = 0;
    lod_detail::Ring2 r = lod_detail::snap_outline_to_walls(fp, near, eave, wp, &moved);
    walls_moved_[b] = moved;
    return r;
  }

  const LodContext& cx_;
  std::vector<std::array<double, 4>> bbox_;
  std::vector<lod_detail::BuildingRaster> rasters_;
  std::vector<lod_detail::Ring2> footprints_;
  std::vector<double> thetas_;
  std::vector<char> have_fp_;
  bool walls_indexed_ = false;
  std::vector<lod_detail::WallSample> walls_;
  std::vector<int32_t> wall_building_;
  std::unordered_map<uint64_t, std::vector<uint32_t>> wall_bucket_;
  std::vector<int> walls_moved_;
  std::vector<lod_detail::Ring2> unsnapped_;
};

/// The roof-driven model of building b into `rd`; fills in ground_z when it is not finite yet
/// (ground seam, else a low quantile of the bare earth under the footprint). Returns an error
/// text, empty on success.
std::string roof_driven_attempt(const LodContext& cx, FootprintCache& fpc, int b, double& ground_z,
                                BuildingModel& rd) {
  const auto& params = cx.params;
  const auto& seg = cx.seg;
  std::string rerr;
  try {
    if (!std::isfinite(ground_z)) {
      double median = NAN;
      ground_seam(cx.soup, seg, cx.planes, cx.fbuild, cx.fseg, b, cx.faces[b], cx.dmap, params, &ground_z, &median);
    }
    lod_detail::Ring2 fp = fpc.footprint_of(b);
    const auto& R = fpc.raster(b);
    if (!std::isfinite(ground_z)) {
      // No seam against the ground: a low quantile of the bare earth under the footprint.
      std::vector<double> zs;
      if (!seg.bare_earth.empty())
        for (const auto& q : fp) zs.push_back(seg.bare_earth.height(q.x, q.y));
      if (!zs.empty()) {
        std::sort(zs.begin(), zs.end());
        ground_z = zs[std::size_t(std::lround(params.ground_quantile * double(zs.size() - 1)))];
      } else {
        ground_z = R.zmin;
      }
    }
    std::vector<lod_detail::Ring2> earlier;
    for (int c = 0; c < b; ++c)
      if (fpc.overlaps(b, c)) {
        const auto& o = fpc.footprint_of(c);
        if (o.size() >= 3) earlier.push_back(o);
      }
    const auto model_over = [&](lod_detail::Ring2 f, BuildingModel& out) -> std::string {
      if (!earlier.empty() && f.size() >= 3) f = lod_detail::subtract_rings(f, earlier);
      if (f.size() < 3) return "no footprint";
      std::string err = lod_detail::roof_driven_model(cx.soup, cx.faces[b], cx.fseg, cx.planes, R, f, fpc.theta(b),
                                                      ground_z, params, out);
      out.walls_moved = fpc.walls_moved(b);
      return err.empty() ? validate_model(out, params) : err;
    };
    rerr = model_over(fp, rd);
    // The snap moved walls out of what the roof planes can reach (a corner out of the box): the
    // footprint before it, which later buildings then subtract.
    if (!rerr.empty() && fpc.unsnap(b)) {
      BuildingModel again;
      again.id = rd.id;
      const std::string err = model_over(fpc.footprint_of(b), again);
      if (err.empty()) {
        rd = std::move(again);
        rerr.clear();
      } else {
        rerr += " (and without the wall snap: " + err + ")";
      }
    }
  } catch (const std::exception& e) {
    rerr = e.what();
  }
  return rerr;
}

/// The last resort for building b, which failed for `reason`: a footprint prism from ground_z
/// (or the lowest face) to the mean roof height (status fallback), or status failed.
BuildingModel fallback_model(const LodContext& cx, int b, double ground_z, const std::string& reason) {
  const auto& soup = cx.soup;
  const auto& params = cx.params;
  BuildingModel fb;
  fb.id = b;
  fb.status = ModelStatus::failed;
  fb.reason = reason;
  if (params.fallback && !cx.faces[b].empty()) {
    try {
      std::vector<Vec3> pts;
      double zmin = INFINITY, zmax = -INFINITY, roof_z = 0, roof_a = 0;
      for (uint32_t f : cx.faces[b]) {
        for (int k = 0; k < 3; ++k) {
          const Vec3 p = soup.corner(f, k);
          pts.push_back(p);
          zmin = std::min(zmin, p.z);
          zmax = std::max(zmax, p.z);
        }
        const int s = cx.fseg[f];
        if (cx.valid_seg(s) && cx.planes[s].type == PlaneType::roof) {
          const double a = triangle_area(soup.corner(f, 0), soup.corner(f, 1), soup.corner(f, 2));
          roof_z += a * (soup.corner(f, 0).z + soup.corner(f, 1).z + soup.corner(f, 2).z) / 3.0;
          roof_a += a;
        }
      }
      const double z0 = std::isfinite(ground_z) ? ground_z : zmin;
      double z1 = roof_a > 0 ? roof_z / roof_a : zmax;
      if (!(z1 > z0 + 0.1)) z1 = zmax;
      BuildingModel prism = footprint_prism(pts, z0, z1, params.footprint_simplify);
      const std::string perr = validate_model(prism, params);
      if (perr.empty()) {
        fb = std::move(prism);
        fb.id = b;
        fb.status = ModelStatus::fallback;
        fb.reason = reason;
      } else {
        fb.reason = reason + "; footprint prism: " + perr;
      }
    } catch (const std::exception& e) {
      fb.reason = reason + "; footprint prism: " + e.what();
    }
  }
  return fb;
}

/// The model of building b: stitched, else roof-driven, else the fallback; marked partial when
/// the building is cut by the edge of the capture.
BuildingModel model_building(const LodContext& cx, FootprintCache& fpc, int b, bool partial) {
  const auto& params = cx.params;
  const auto& faces = cx.faces;
  BuildingModel m;
  m.id = b;
  double ground_z = NAN;
  std::string reason;
  if (params.stitch) {
    try {
      if (faces[b].empty()) throw std::runtime_error("no faces");
      reason = stitch_building(cx.soup, cx.seg, cx.planes, cx.fbuild, cx.fseg, b, faces[b], cx.dmap, params, m,
                               &ground_z);
      if (reason.empty()) reason = validate_model(m, params);
    } catch (const std::exception& e) {
      reason = std::string("stitching failed: ") + e.what();
    }
  } else {
    reason = "stitching off";
  }
  if (!reason.empty() && params.roof_driven && !faces[b].empty()) {
    BuildingModel rd;
    rd.id = b;
    const std::string rerr = roof_driven_attempt(cx, fpc, b, ground_z, rd);
    if (rerr.empty()) {
      rd.status = ModelStatus::ok;
      rd.method = ModelMethod::roof_driven;
      rd.reason = "stitching: " + reason;
      m = std::move(rd);
      reason.clear();
    } else {
      reason += "; roof-driven: " + rerr;
    }
  }
  if (!reason.empty()) m = fallback_model(cx, b, ground_z, reason);
  if (partial) {
    if (m.status == ModelStatus::ok) m.status = ModelStatus::partial;
    m.reason = m.reason.empty() ? "cut by the edge of the capture" : m.reason + "; cut by the edge of the capture";
  }
  return m;
}

}  // namespace

std::vector<BuildingModel> build_models(const TriangleSoup& soup, const Segmentation& seg,
                                        const LodParams& params) {
  check_lod_params(params);
  const std::size_t nf = soup.num_faces();
  if (seg.label.size() != nf || seg.segment.size() != nf || seg.building.size() != nf)
    throw UsageError("lod: the segmentation has " + std::to_string(seg.label.size()) + " labels for " +
                     std::to_string(nf) + " faces");
  int nb = int(seg.buildings);
  for (std::size_t f = 0; f < nf; ++f) nb = std::max(nb, seg.building[f] + 1);
  const EdgeMap dmap = building_edges(soup, seg);
  std::vector<int32_t> fbuild, fseg;
  assign_faces(soup, seg, dmap, params, fbuild, fseg);
  std::vector<Plane> planes = seg.planes;
  if (params.coplanar_angle_deg > 0) merge_coplanar_segments(soup, seg, dmap, params, fbuild, fseg, planes);
  if (params.vertical_wall_deg > 0) straighten_walls(soup, fseg, params, planes);
  std::vector<std::vector<uint32_t>> faces(std::size_t(std::max(nb, 0)));
  for (std::size_t f = 0; f < nf; ++f)
    if (fbuild[f] >= 0) faces[fbuild[f]].push_back(uint32_t(f));
  const std::vector<char> partial = partial_buildings(soup, fbuild, nb, params);
  const LodContext cx{soup, seg, params, planes, fbuild, fseg, faces, dmap, nb};
  FootprintCache fpc(cx);
  std::vector<BuildingModel> out;
  for (int b = 0; b < nb; ++b) out.push_back(model_building(cx, fpc, b, partial[b] != 0));
  return out;
}

std::vector<char> hidden_model_samples(const std::vector<Vec3>& points, const BuildingModel& m,
                                       const std::vector<BuildingModel>& models, const BareEarth& earth, double depth,
                                       double shared) {
  std::vector<char> hidden(points.size(), 0);
  if (!earth.empty())
    for (std::size_t i = 0; i < points.size(); ++i)
      hidden[i] = points[i].z < earth.height(points[i].x, points[i].y) - depth;
  Box3 box;
  for (const Vec3& p : points) box.extend(p);
  TriangleSoup neighbours;
  for (const BuildingModel& o : models) {
    if (o.id == m.id || o.solid.triangles.empty()) continue;
    if (!box.overlaps(o.solid.bbox(), shared)) continue;
    const uint32_t base = uint32_t(neighbours.positions.size());
    neighbours.positions.insert(neighbours.positions.end(), o.solid.positions.begin(), o.solid.positions.end());
    for (const Tri& t : o.solid.triangles) neighbours.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
  }
  if (!neighbours.triangles.empty()) {
    const std::vector<double> d = nearest_distances(neighbours, points);
    for (std::size_t i = 0; i < points.size(); ++i) hidden[i] = hidden[i] || d[i] < shared;
  }
  return hidden;
}

}  // namespace owt
