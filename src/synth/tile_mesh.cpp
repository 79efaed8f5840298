/// Per-tile triangulation of the visible surface (terrain minus footprints + walls + roofs) with
/// CGAL constrained Delaunay triangulations on independently jittered samples, so that the
/// overlaps of neighbouring tiles carry different, intersecting faces; then the planted defects:
/// holes, bowtie vertices, flipped faces, vertex noise, sinkers and floaters.
#include "synth/synth_internal.hpp"
#include <owt/union_find.hpp>

#include <CGAL/Constrained_Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_face_base_with_info_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <numeric>

namespace owt::synth {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
struct VInfo {
  int id = -1;
};
struct FInfo {
  int level = -1;
};
using Vb = CGAL::Triangulation_vertex_base_with_info_2<VInfo, K>;
using Fb = CGAL::Triangulation_face_base_with_info_2<FInfo, K, CGAL::Constrained_triangulation_face_base_2<K>>;
using TDS = CGAL::Triangulation_data_structure_2<Vb, Fb>;
using CDT = CGAL::Constrained_Delaunay_triangulation_2<K, TDS, CGAL::Exact_predicates_tag>;

/// Number of constraint crossings from the outside (mod 2 = inside a closed constrained loop
/// set); robust where a centroid test on a sliver is not.
void mark_levels(CDT& cdt) {
  for (auto f : cdt.all_face_handles()) f->info().level = -1;
  std::vector<std::pair<CDT::Face_handle, int>> border{{cdt.infinite_face(), 0}};
  while (!border.empty()) {
    auto [start, lvl] = border.back();
    border.pop_back();
    if (start->info().level != -1) continue;
    start->info().level = lvl;
    std::vector<CDT::Face_handle> stack{start};
    while (!stack.empty()) {
      auto f = stack.back();
      stack.pop_back();
      for (int i = 0; i < 3; ++i) {
        auto n = f->neighbor(i);
        if (n->info().level != -1) continue;
        if (cdt.is_constrained(CDT::Edge(f, i))) {
          border.push_back({n, lvl + 1});
        } else {
          n->info().level = lvl;
          stack.push_back(n);
        }
      }
    }
  }
}

/// Line tags of boundary vertices: vertices sharing a tag lie on one straight polygon edge.
using Tags = std::map<int, std::vector<int>>;

bool same_line(const Tags& tags, const Tri& t) {
  auto a = tags.find(int(t[0])), b = tags.find(int(t[1])), c = tags.find(int(t[2]));
  if (a == tags.end() || b == tags.end() || c == tags.end()) return false;
  for (int x : a->second)
    if (std::count(b->second.begin(), b->second.end(), x) && std::count(c->second.begin(), c->second.end(), x))
      return true;
  return false;
}

/// Replaces each degenerate triangle made of three (numerically almost) collinear boundary
/// points by flipping its long edge with the neighbouring triangle.
void fix_slivers(std::vector<Tri>& tris, const std::vector<Vec3>& pos, const Tags& tags) {
  for (int pass = 0; pass < 8; ++pass) {
    std::map<std::pair<uint32_t, uint32_t>, std::size_t> directed;
    for (std::size_t f = 0; f < tris.size(); ++f)
      for (int k = 0; k < 3; ++k) directed[{tris[f][k], tris[f][(k + 1) % 3]}] = f;
    bool changed = false;
    std::vector<char> touched(tris.size(), 0);
    for (std::size_t f = 0; f < tris.size(); ++f) {
      if (touched[f] || !same_line(tags, tris[f])) continue;
      // rotate so that the longest edge is t[2] -> t[0]
      Tri t = tris[f];
      int best = 0;
      double bl = -1;
      for (int k = 0; k < 3; ++k) {
        double l = squared_norm(pos[t[(k + 1) % 3]] - pos[t[k]]);
        if (l > bl) bl = l, best = k;
      }
      // edge best -> best+1 is the longest; want it as t[2] -> t[0]
      Tri r{t[(best + 1) % 3], t[(best + 2) % 3], t[best]};
      auto it = directed.find({r[0], r[2]});
      if (it == directed.end() || touched[it->second]) continue;
      std::size_t g = it->second;
      const Tri& u = tris[g];
      uint32_t y = u[0] != r[0] && u[0] != r[2] ? u[0] : (u[1] != r[0] && u[1] != r[2] ? u[1] : u[2]);
      tris[f] = {r[0], r[1], y};
      tris[g] = {r[1], r[2], y};
      touched[f] = touched[g] = 1;
      changed = true;
    }
    if (!changed) break;
  }
}

struct Builder {
  std::vector<Vec3> pos;
  std::vector<Tri> tris;
  std::vector<int> surface;
  int add(const Vec3& p) {
    pos.push_back(p);
    return int(pos.size() - 1);
  }
};

using Chain = std::vector<int>;  // closed loop of vertex ids (footprint bottom ring)

/// Triangulates the rectangle R minus the footprints; footprint rings are constrained chains
/// of existing vertices (shared with the walls).
void ground_cdt(const Terrain& terrain, const std::array<double, 4>& R, double h, double jitter, Rng& rng,
                const std::vector<Chain>& chains, const std::vector<const std::vector<P2>*>& footprints,
                Builder& M) {
  CDT cdt;
  double W = R[2] - R[0], H = R[3] - R[1];
  int nx = std::max(1, int(std::lround(W / h))), ny = std::max(1, int(std::lround(H / h)));
  double hx = W / nx, hy = H / ny;
  // boundary of R: corners exact, points along the sides jittered along the side
  std::vector<CDT::Vertex_handle> ring;
  auto side = [&](double x0, double y0, double x1, double y1, int n) {
    for (int k = 0; k < n; ++k) {
      double t = (k == 0) ? 0.0 : (k + jitter * rng.uniform(-0.25, 0.25)) / n;
      ring.push_back(cdt.insert(K::Point_2(x0 + (x1 - x0) * t, y0 + (y1 - y0) * t)));
    }
  };
  side(R[0], R[1], R[2], R[1], nx);
  side(R[2], R[1], R[2], R[3], ny);
  side(R[2], R[3], R[0], R[3], nx);
  side(R[0], R[3], R[0], R[1], ny);
  for (std::size_t k = 0; k < ring.size(); ++k) cdt.insert_constraint(ring[k], ring[(k + 1) % ring.size()]);
  // footprint rings
  for (const Chain& c : chains) {
    std::vector<CDT::Vertex_handle> vh;
    for (int id : c) {
      auto v = cdt.insert(K::Point_2(M.pos[id].x, M.pos[id].y));
      v->info().id = id;
      vh.push_back(v);
    }
    for (std::size_t k = 0; k < vh.size(); ++k) cdt.insert_constraint(vh[k], vh[(k + 1) % vh.size()]);
  }
  // interior jittered grid
  CDT::Face_handle hint;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      double jx = jitter * rng.uniform(-0.3, 0.3), jy = jitter * rng.uniform(-0.3, 0.3);
      double x = R[0] + (i + 0.5 + jx) * hx, y = R[1] + (j + 0.5 + jy) * hy;
      bool skip = false;
      for (const auto* fp : footprints)
        if (point_in_polygon(*fp, x, y) || distance_to_polygon_boundary(*fp, x, y) < 0.35 * h) {
          skip = true;
          break;
        }
      if (skip) continue;
      auto v = cdt.insert(K::Point_2(x, y), hint);
      hint = v->face();
    }
  mark_levels(cdt);
  std::vector<Tri> out;
  for (auto f : cdt.finite_face_handles()) {
    double cx = 0, cy = 0;
    for (int k = 0; k < 3; ++k) {
      cx += f->vertex(k)->point().x() / 3;
      cy += f->vertex(k)->point().y() / 3;
    }
    // odd parity = inside exactly one of R and the footprints; with the centroid in R that is
    // "in R, outside every footprint"
    if (cx <= R[0] || cx >= R[2] || cy <= R[1] || cy >= R[3]) continue;
    if (f->info().level % 2 != 1) continue;
    Tri t;
    for (int k = 0; k < 3; ++k) {
      auto v = f->vertex(k);
      if (v->info().id < 0) {
        double x = v->point().x(), y = v->point().y();
        v->info().id = M.add({x, y, terrain.height(x, y)});
      }
      t[k] = uint32_t(v->info().id);
    }
    out.push_back(t);
  }
  Tags tags;
  int line = 0;
  for (const Chain& c : chains) {
    // consecutive chain vertices between two footprint corners share a line tag; the corners
    // are the chain vertices where the direction changes
    const std::size_t n = c.size();
    std::vector<char> corner(n, 0);
    for (std::size_t k = 0; k < n; ++k) {
      const Vec3 &a = M.pos[c[(k + n - 1) % n]], &b = M.pos[c[k]], &d = M.pos[c[(k + 1) % n]];
      Vec3 u = normalized(Vec3{b.x - a.x, b.y - a.y, 0}), w = normalized(Vec3{d.x - b.x, d.y - b.y, 0});
      corner[k] = dot(u, w) < 0.999;
    }
    std::size_t start = 0;
    while (start < n && !corner[start]) ++start;
    if (start == n) continue;
    for (std::size_t k = 0; k < n; ++k) {
      std::size_t i = (start + k) % n;
      if (corner[i] && k > 0) ++line;
      tags[c[i]].push_back(line);
      if (corner[i]) tags[c[i]].push_back(line + 1);
    }
    line += 2;
  }
  fix_slivers(out, M.pos, tags);
  for (const Tri& t : out) {
    M.tris.push_back(t);
    M.surface.push_back(0);
  }
}

/// Meshes the walls and roofs of one building; returns the bottom ring chain.
Chain mesh_building(const Building& b, double h, double jitter, Rng& rng, Builder& M) {
  std::vector<int> corner(b.verts.size(), -1);
  auto cid = [&](int i) {
    if (corner[i] < 0) corner[i] = M.add(b.verts[i]);
    return corner[i];
  };
  std::map<std::pair<int, int>, std::vector<int>> edges;  // (min,max) -> interior ids min->max
  auto edge_points = [&](int i, int j) {
    auto key = std::minmax(i, j);
    auto it = edges.find(key);
    if (it == edges.end()) {
      const Vec3 &a = b.verts[key.first], &c = b.verts[key.second];
      int n = std::max(1, int(std::lround(norm(c - a) / h)));
      std::vector<int> ids;
      for (int k = 1; k < n; ++k) {
        double t = (k + jitter * rng.uniform(-0.25, 0.25)) / n;
        ids.push_back(M.add(a + (c - a) * t));
      }
      it = edges.emplace(key, std::move(ids)).first;
    }
    std::vector<int> out = it->second;
    if (i > j) std::reverse(out.begin(), out.end());
    return out;
  };
  for (const BFace& f : b.faces) {
    if (f.type == FaceType::floor) continue;
    std::vector<int> bnd;
    Tags tags;
    const int nl = int(f.loop.size());
    for (int k = 0; k < nl; ++k) {
      int i = f.loop[k], j = f.loop[(k + 1) % nl];
      bnd.push_back(cid(i));
      tags[cid(i)].push_back(k);
      tags[cid(i)].push_back((k + nl - 1) % nl);
      for (int id : edge_points(i, j)) {
        bnd.push_back(id);
        tags[id].push_back(k);
      }
    }
    auto to2 = [&](const Vec3& p) { return P2{dot(p - f.origin, f.u), dot(p - f.origin, f.v)}; };
    std::vector<P2> poly;
    for (int id : bnd) poly.push_back(to2(M.pos[id]));
    CDT cdt;
    std::vector<CDT::Vertex_handle> vh;
    for (std::size_t k = 0; k < bnd.size(); ++k) {
      auto v = cdt.insert(K::Point_2(poly[k][0], poly[k][1]));
      v->info().id = bnd[k];
      vh.push_back(v);
    }
    for (std::size_t k = 0; k < vh.size(); ++k) cdt.insert_constraint(vh[k], vh[(k + 1) % vh.size()]);
    double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;
    for (const auto& p : poly) {
      x0 = std::min(x0, p[0]);
      y0 = std::min(y0, p[1]);
      x1 = std::max(x1, p[0]);
      y1 = std::max(y1, p[1]);
    }
    int nx = std::max(1, int(std::ceil((x1 - x0) / h))), ny = std::max(1, int(std::ceil((y1 - y0) / h)));
    double hx = (x1 - x0) / nx, hy = (y1 - y0) / ny;
    CDT::Face_handle hint;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i) {
        double x = x0 + (i + 0.5 + jitter * rng.uniform(-0.3, 0.3)) * hx;
        double y = y0 + (j + 0.5 + jitter * rng.uniform(-0.3, 0.3)) * hy;
        if (!point_in_polygon(poly, x, y) || distance_to_polygon_boundary(poly, x, y) < 0.4 * h) continue;
        auto v = cdt.insert(K::Point_2(x, y), hint);
        hint = v->face();
      }
    mark_levels(cdt);
    std::vector<Tri> out;
    for (auto fh : cdt.finite_face_handles()) {
      if (fh->info().level % 2 != 1) continue;
      Tri t;
      for (int k = 0; k < 3; ++k) {
        auto v = fh->vertex(k);
        if (v->info().id < 0) {
          double x = v->point().x(), y = v->point().y();
          v->info().id = M.add(f.origin + f.u * x + f.v * y);
        }
        t[k] = uint32_t(v->info().id);
      }
      out.push_back(t);
    }
    fix_slivers(out, M.pos, tags);
    for (const Tri& t : out) {
      M.tris.push_back(t);
      M.surface.push_back(surface_code(b.id, f.id));
    }
  }
  // bottom ring: vertices 0..n-1 of the solid are the footprint corners
  Chain ring;
  const int n = int(b.footprint.size());
  for (int i = 0; i < n; ++i) {
    ring.push_back(cid(i));
    for (int id : edge_points(i, (i + 1) % n)) ring.push_back(id);
  }
  return ring;
}

// ---------------------------------------------------------------- topology on alive faces

struct Topo {
  const std::vector<Tri>& tris;
  std::vector<char>& alive;
  std::vector<uint32_t> off, inc;
  Topo(const std::vector<Tri>& t, std::vector<char>& a, std::size_t nv) : tris(t), alive(a) {
    off.assign(nv + 1, 0);
    for (const auto& tr : t)
      for (uint32_t v : tr) off[v + 1]++;
    for (std::size_t i = 0; i < nv; ++i) off[i + 1] += off[i];
    inc.resize(off[nv]);
    std::vector<uint32_t> fill(off.begin(), off.end() - 1);
    for (uint32_t f = 0; f < t.size(); ++f)
      for (uint32_t v : t[f]) inc[fill[v]++] = f;
  }
  std::vector<uint32_t> faces_of(uint32_t v) const {
    std::vector<uint32_t> r;
    for (uint32_t k = off[v]; k < off[v + 1]; ++k)
      if (alive[inc[k]]) r.push_back(inc[k]);
    return r;
  }
  /// Number of edge-connected fans of alive faces around v; `fan` receives a fan id per face.
  int fans(uint32_t v, std::vector<uint32_t>* fs = nullptr, std::vector<int>* fan = nullptr) const {
    std::vector<uint32_t> F = faces_of(v);
    UnionFind<int> sets(F.size());
    for (std::size_t a = 0; a < F.size(); ++a)
      for (std::size_t b = a + 1; b < F.size(); ++b)
        for (uint32_t wa : tris[F[a]])
          if (wa != v && std::find(tris[F[b]].begin(), tris[F[b]].end(), wa) != tris[F[b]].end())
            sets.unite(int(a), int(b));
    int count = 0;
    std::vector<int> id(F.size(), -1), root_id(F.size(), -1);
    for (std::size_t a = 0; a < F.size(); ++a) {
      int r = sets.find(int(a));
      if (root_id[r] < 0) root_id[r] = count++;
      id[a] = root_id[r];
    }
    if (fs) *fs = F;
    if (fan) *fan = id;
    return count;
  }
  /// Closed disc of alive faces around v (every neighbour in exactly two faces, one fan).
  bool interior(uint32_t v) const {
    std::vector<uint32_t> F = faces_of(v);
    if (F.size() < 3) return false;
    std::map<uint32_t, int> cnt;
    for (uint32_t f : F)
      for (uint32_t w : tris[f])
        if (w != v) cnt[w]++;
    for (const auto& kv : cnt)
      if (kv.second != 2) return false;
    return cnt.size() == F.size() && fans(v) == 1;
  }
};

bool all_manifold(const Topo& T, const std::vector<uint32_t>& faces, uint32_t except = UINT32_MAX) {
  for (uint32_t f : faces)
    for (uint32_t w : T.tris[f])
      if (w != except && T.fans(w) > 1) return false;
  return true;
}

Vec3 round4(const Vec3& p) {
  return {std::round(p.x * 1e4) / 1e4, std::round(p.y * 1e4) / 1e4, std::round(p.z * 1e4) / 1e4};
}

/// The production tile's name ("Tile_+001_-002") and extent, with no geometry yet.
TileMesh empty_tile(const Scene& sc, int ix, int iy) {
  TileMesh tm;
  tm.ix = ix;
  tm.iy = iy;
  char name[64];
  std::snprintf(name, sizeof name, "Tile_%+04d_%+04d", ix, iy);
  tm.name = name;
  tm.extent = sc.tile_extent(ix, iy);
  return tm;
}

/// Walls and roofs of every building whose bbox comes within 1 m of R; their bottom rings and
/// footprints go to `chains` and `fps` for the ground triangulation.
void mesh_nearby_buildings(const Scene& sc, const std::array<double, 4>& R, Rng& rng, Builder& M,
                           std::vector<Chain>& chains, std::vector<const std::vector<P2>*>& fps) {
  for (const Building& b : sc.buildings) {
    if (b.xmax < R[0] - 1 || b.xmin > R[2] + 1 || b.ymax < R[1] - 1 || b.ymin > R[3] + 1) continue;
    chains.push_back(mesh_building(b, sc.preset.edge, 1.0, rng, M));
    fps.push_back(&b.footprint);
  }
}

/// Keeps the faces whose centroid lies strictly inside R (the ground is triangulated inside R).
void crop_by_centroid(const std::array<double, 4>& R, Builder& M) {
  std::vector<Tri> t2;
  std::vector<int> s2;
  for (std::size_t f = 0; f < M.tris.size(); ++f) {
    Vec3 c = (M.pos[M.tris[f][0]] + M.pos[M.tris[f][1]] + M.pos[M.tris[f][2]]) / 3.0;
    if (c.x > R[0] && c.x < R[2] && c.y > R[1] && c.y < R[3]) {
      t2.push_back(M.tris[f]);
      s2.push_back(M.surface[f]);
    }
  }
  M.tris.swap(t2);
  M.surface.swap(s2);
}

/// Removes the pinches left by the centroid crop: at each vertex with several fans only the
/// largest fan stays alive, until no vertex has more than one. Returns the faces removed.
std::size_t remove_crop_pinches(const Topo& T, std::size_t nv) {
  std::size_t removed = 0;
  for (bool changed = true; changed;) {
    changed = false;
    for (uint32_t v = 0; v < nv; ++v) {
      std::vector<uint32_t> F;
      std::vector<int> fan;
      int n = T.fans(v, &F, &fan);
      if (n <= 1) continue;
      std::vector<int> size(n, 0);
      for (int id : fan) size[id]++;
      int keep = int(std::max_element(size.begin(), size.end()) - size.begin());
      for (std::size_t k = 0; k < F.size(); ++k)
        if (fan[k] != keep) {
          T.alive[F[k]] = 0;
          removed++;
          changed = true;
        }
    }
  }
  return removed;
}

/// The tile's working mesh while holes and bowties are cut into it (faces die by clearing
/// `T.alive`), with the spots already used.
struct Planting {
  const Scene& sc;
  const std::array<double, 4>& R;
  const Builder& M;
  const Topo& T;
  std::vector<Vec3> planted;

  /// Ground (0) or a roof face of a building.
  bool is_roof(int s) const {
    if (s == 0) return true;
    if (s < 1000) return false;
    const Building& b = sc.buildings[s / 1000 - 1];
    return b.faces[s % 1000].type == FaceType::roof;
  }
  /// Holes and bowties stay 2 m away from each other and from the tile border, so that each
  /// is a separate, recognisable defect.
  bool clear_spot(const Vec3& p) const {
    if (p.x < R[0] + 2 || p.x > R[2] - 2 || p.y < R[1] + 2 || p.y > R[3] - 2) return false;
    for (const Vec3& q : planted)
      if (norm(p - q) < 2.0) return false;
    return true;
  }
};

/// One attempt at a hole: the union of the stars of a short path (1-3) of interior vertices
/// on ground or roofs, starting at a random face. Returns the faces removed (empty when the
/// attempt failed, with every face alive again).
std::vector<uint32_t> try_hole(Planting& pl, Rng& rng) {
  const Builder& M = pl.M;
  const Topo& T = pl.T;
  uint32_t f0 = uint32_t(rng.next() % M.tris.size());
  if (!T.alive[f0] || !pl.is_roof(M.surface[f0])) return {};
  uint32_t v = M.tris[f0][0];
  if (!pl.clear_spot(M.pos[v]) || !T.interior(v)) return {};
  std::vector<uint32_t> path{v};
  int len = rng.range(1, 3);
  while (int(path.size()) < len) {
    auto F = T.faces_of(path.back());
    uint32_t f = F[rng.next() % F.size()];
    uint32_t w = M.tris[f][rng.range(0, 2)];
    if (std::find(path.begin(), path.end(), w) != path.end()) continue;
    if (!T.interior(w)) return {};
    path.push_back(w);
  }
  std::vector<uint32_t> rem;
  for (uint32_t p : path)
    for (uint32_t f : T.faces_of(p))
      if (std::find(rem.begin(), rem.end(), f) == rem.end()) rem.push_back(f);
  for (uint32_t f : rem)
    for (uint32_t w : M.tris[f])
      if (!T.interior(w)) return {};
  for (uint32_t f : rem) T.alive[f] = 0;
  if (!all_manifold(T, rem)) {
    for (uint32_t f : rem) T.alive[f] = 1;
    return {};
  }
  pl.planted.push_back(M.pos[v]);
  return rem;
}

/// The alive faces F around v in fan order: face (v, a, b) is followed by the face (v, b, c).
/// Shorter than F when the fan is not closed.
std::vector<uint32_t> fan_cycle(const std::vector<Tri>& tris, const std::vector<uint32_t>& F, uint32_t v) {
  std::map<uint32_t, uint32_t> by_first;
  for (uint32_t f : F) {
    const Tri& t = tris[f];
    int k = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
    by_first[t[(k + 1) % 3]] = f;
  }
  std::vector<uint32_t> cyc{F[0]};
  while (cyc.size() < F.size()) {
    const Tri& t = tris[cyc.back()];
    int k = t[0] == v ? 0 : (t[1] == v ? 1 : 2);
    auto it = by_first.find(t[(k + 2) % 3]);
    if (it == by_first.end()) break;
    cyc.push_back(it->second);
  }
  return cyc;
}

/// One attempt at a bowtie: removes two opposite faces of a closed fan (at least 5 faces) of
/// interior vertices on the ground, starting at a random face. False (every face alive again)
/// when the attempt failed.
bool try_bowtie(Planting& pl, Rng& rng) {
  const Builder& M = pl.M;
  const Topo& T = pl.T;
  uint32_t f0 = uint32_t(rng.next() % M.tris.size());
  if (!T.alive[f0] || M.surface[f0] != 0) return false;
  uint32_t v = M.tris[f0][1];
  if (!pl.clear_spot(M.pos[v]) || !T.interior(v)) return false;
  auto F = T.faces_of(v);
  if (F.size() < 5) return false;
  for (uint32_t f : F)
    for (uint32_t w : M.tris[f])
      if (w != v && !T.interior(w)) return false;
  std::vector<uint32_t> cyc = fan_cycle(M.tris, F, v);
  if (cyc.size() != F.size()) return false;
  std::vector<uint32_t> rem{cyc[1], cyc[1 + cyc.size() / 2]};
  for (uint32_t f : rem) T.alive[f] = 0;
  if (T.fans(v) != 2 || !all_manifold(T, rem, v)) {
    for (uint32_t f : rem) T.alive[f] = 1;
    return false;
  }
  pl.planted.push_back(M.pos[v]);
  return true;
}

/// Up to P.holes_per_tile holes, then up to P.bowties_per_tile bowties, 200 attempts each.
void plant_holes_and_bowties(Planting& pl, const Preset& P, Rng& rng, TileMesh& tm) {
  for (int h = 0, attempts = 0; h < P.holes_per_tile && attempts < 200; ++attempts) {
    std::vector<uint32_t> rem = try_hole(pl, rng);
    if (rem.empty()) continue;
    tm.hole_faces += rem.size();
    tm.holes++;
    ++h;
  }
  for (int h = 0, attempts = 0; h < P.bowties_per_tile && attempts < 200; ++attempts) {
    if (!try_bowtie(pl, rng)) continue;
    tm.bowties++;
    tm.bowtie_faces += 2;
    ++h;
  }
}

/// Copies the alive faces in order and the vertices they use in index order (rounded to
/// 0.1 mm) into tm.clean, tm.tris and tm.surface.
void compact_alive(const Builder& M, const std::vector<char>& alive, TileMesh& tm) {
  std::vector<int> vmap(M.pos.size(), -1);
  for (std::size_t f = 0; f < M.tris.size(); ++f)
    if (alive[f])
      for (uint32_t v : M.tris[f]) vmap[v] = 0;
  for (std::size_t v = 0; v < M.pos.size(); ++v)
    if (vmap[v] == 0) {
      vmap[v] = int(tm.clean.size());
      tm.clean.push_back(round4(M.pos[v]));
    }
  for (std::size_t f = 0; f < M.tris.size(); ++f)
    if (alive[f]) {
      tm.tris.push_back({uint32_t(vmap[M.tris[f][0]]), uint32_t(vmap[M.tris[f][1]]), uint32_t(vmap[M.tris[f][2]])});
      tm.surface.push_back(M.surface[f]);
    }
}

/// Flips an exact share of the surface faces, chosen by a partial Fisher-Yates shuffle; their
/// indices go to tm.flipped, sorted.
void flip_faces(double rate, Rng& rng, TileMesh& tm) {
  const std::size_t ns = tm.tris.size();
  std::size_t nflip = std::size_t(std::llround(rate * double(ns)));
  std::vector<uint32_t> order(ns);
  std::iota(order.begin(), order.end(), 0u);
  for (std::size_t k = 0; k < nflip && k < ns; ++k) {
    std::size_t j = k + std::size_t(rng.next() % (ns - k));
    std::swap(order[k], order[j]);
    std::swap(tm.tris[order[k]][1], tm.tris[order[k]][2]);
    tm.flipped.push_back(order[k]);
  }
  std::sort(tm.flipped.begin(), tm.flipped.end());
}

/// Appends the sinkers, then the floaters, that tile `tile_index` carries (surface code -1).
void add_defect_blobs(const Scene& sc, int tile_index, TileMesh& tm) {
  for (const auto* list : {&sc.sinkers, &sc.floaters})
    for (const Blob& bl : *list) {
      if (bl.tile != tile_index) continue;
      uint32_t base = uint32_t(tm.clean.size());
      for (const Vec3& p : bl.pos) tm.clean.push_back(round4(p));
      for (const Tri& t : bl.tris) {
        tm.tris.push_back({t[0] + base, t[1] + base, t[2] + base});
        tm.surface.push_back(-1);
      }
      if (list == &sc.sinkers) {
        tm.sinkers++;
        tm.sinker_faces += bl.tris.size();
      } else {
        tm.floaters++;
        tm.floater_faces += bl.tris.size();
      }
    }
}

/// tm.pos = tm.clean plus clamped (3 sigma) Gaussian noise, rounded to 0.1 mm; the noise is
/// withdrawn from the vertices of any face it would turn by 60 degrees or more.
void add_vertex_noise(double sigma, Rng& rng, TileMesh& tm) {
  tm.pos.resize(tm.clean.size());
  for (std::size_t v = 0; v < tm.clean.size(); ++v) {
    Vec3 n{rng.normal(), rng.normal(), rng.normal()};
    for (int k = 0; k < 3; ++k) n[k] = std::clamp(n[k], -3.0, 3.0);
    tm.pos[v] = round4(tm.clean[v] + n * sigma);
  }
  for (int pass = 0; pass < 8; ++pass) {
    bool changed = false;
    for (const Tri& t : tm.tris) {
      Vec3 n0 = triangle_area_vector(tm.clean[t[0]], tm.clean[t[1]], tm.clean[t[2]]);
      Vec3 n1 = triangle_area_vector(tm.pos[t[0]], tm.pos[t[1]], tm.pos[t[2]]);
      if (dot(n0, n1) <= 0.5 * norm(n0) * norm(n1)) {
        for (uint32_t v : t)
          if (tm.pos[v] != tm.clean[v]) {
            tm.pos[v] = tm.clean[v];
            changed = true;
          }
      }
    }
    if (!changed) break;
  }
}

}  // namespace

TileMesh build_tile(const Scene& sc, int ix, int iy) {
  const Preset& P = sc.preset;
  TileMesh tm = empty_tile(sc, ix, iy);
  const auto& R = tm.extent;
  const int tile_index = iy * P.tiles_x + ix;
  Rng rng(hash_combine(hash_combine(sc.seed, 0x711e), uint64_t(tile_index)));

  Builder M;
  std::vector<Chain> chains;
  std::vector<const std::vector<P2>*> fps;
  mesh_nearby_buildings(sc, R, rng, M, chains, fps);
  crop_by_centroid(R, M);
  ground_cdt(sc.terrain, R, P.edge, 1.0, rng, chains, fps, M);

  std::vector<char> alive(M.tris.size(), 1);
  Topo T(M.tris, alive, M.pos.size());
  tm.crop_fixed = remove_crop_pinches(T, M.pos.size());
  Planting pl{sc, R, M, T, {}};
  plant_holes_and_bowties(pl, P, rng, tm);
  compact_alive(M, alive, tm);

  flip_faces(P.flip_rate, rng, tm);
  add_defect_blobs(sc, tile_index, tm);
  add_vertex_noise(P.noise_sigma, rng, tm);
  return tm;
}

void triangulate_visible_terrain(const Scene& sc, double spacing, std::vector<Vec3>& pos, std::vector<Tri>& tris) {
  Builder M;
  std::vector<Chain> chains;
  std::vector<const std::vector<P2>*> fps;
  for (const Building& b : sc.buildings) {
    Chain c;
    const std::size_t n = b.footprint.size();
    for (std::size_t i = 0; i < n; ++i) {
      const P2 &a = b.footprint[i], &e = b.footprint[(i + 1) % n];
      int m = std::max(1, int(std::ceil(std::hypot(e[0] - a[0], e[1] - a[1]) / spacing)));
      for (int k = 0; k < m; ++k) {
        double t = double(k) / m;
        c.push_back(M.add({a[0] + (e[0] - a[0]) * t, a[1] + (e[1] - a[1]) * t, b.base_z}));
      }
    }
    chains.push_back(c);
    fps.push_back(&b.footprint);
  }
  Rng rng(1);
  ground_cdt(sc.terrain, {0, 0, sc.size_x, sc.size_y}, spacing, 0.0, rng, chains, fps, M);
  {
    std::vector<int> vmap(M.pos.size(), -1);
    pos.clear();
    tris.clear();
    for (const Tri& t : M.tris)
      for (uint32_t v : t) vmap[v] = 0;
    for (std::size_t v = 0; v < M.pos.size(); ++v)
      if (vmap[v] == 0) {
        vmap[v] = int(pos.size());
        pos.push_back(M.pos[v]);
      }
    for (const Tri& t : M.tris) tris.push_back({uint32_t(vmap[t[0]]), uint32_t(vmap[t[1]]), uint32_t(vmap[t[2]])});
  }
}

}  // namespace owt::synth
