/// Tests of owt::inspect / owt::count_self_intersecting_pairs on generated scenes whose answers
/// are known by construction (closed solids, grids, bowties, folds, crossing grids).
#include <owt/diagnose.hpp>
#include <owt/error.hpp>
#include <owt/io.hpp>
#include "diagnose/internal.hpp"
#include "scenes.hpp"
#include "test_support.hpp"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <unistd.h>
#include <vector>

namespace {

using owt::TriangleSoup;
using owt::Tri;
using owt::Vec3;

uint32_t add_v(TriangleSoup& s, double x, double y, double z) {
  s.positions.push_back({x, y, z});
  return static_cast<uint32_t>(s.positions.size() - 1);
}
void add_f(TriangleSoup& s, uint32_t a, uint32_t b, uint32_t c) { s.triangles.push_back({a, b, c}); }
/// Adds a triangle with 3 new vertices, numbered in argument order (a, b, c).
void add_tri(TriangleSoup& s, Vec3 a, Vec3 b, Vec3 c) {
  const uint32_t i = add_v(s, a.x, a.y, a.z), j = add_v(s, b.x, b.y, b.z), k = add_v(s, c.x, c.y, c.z);
  add_f(s, i, j, k);
}

/// Flat n x n grid of unit cells at height z, offset (x0, y0), consistently oriented (normal +z).
/// Each cell is split along its (i,j)-(i+1,j+1) diagonal. Returns the first vertex index.
uint32_t add_grid(TriangleSoup& s, int n, double x0 = 0, double y0 = 0, double z = 0) {
  const uint32_t base = static_cast<uint32_t>(s.positions.size());
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) add_v(s, x0 + i, y0 + j, z);
  auto id = [&](int i, int j) { return base + static_cast<uint32_t>(j * (n + 1) + i); };
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      add_f(s, id(i, j), id(i + 1, j), id(i + 1, j + 1));
      add_f(s, id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  return base;
}

TriangleSoup tetrahedron() {
  TriangleSoup s;
  add_v(s, 0, 0, 0);
  add_v(s, 1, 0, 0);
  add_v(s, 0, 1, 0);
  add_v(s, 0, 0, 1);
  add_f(s, 0, 2, 1);
  add_f(s, 0, 1, 3);
  add_f(s, 0, 3, 2);
  add_f(s, 1, 2, 3);
  return s;
}

TriangleSoup cube(double side) { return owt_test::box_soup({0, 0, 0}, {side, side, side}); }

using owt_test::splitmix;
using owt_test::uniform;

/// Noisy terrain of `cells` x `cells` unit cells cut into tiles x tiles overlapping tiles
/// (tests/scenes.hpp).
TriangleSoup tiled_terrain(int cells, int tiles, int overlap, uint64_t seed) {
  return owt_test::tiled_terrain(cells, tiles, overlap, seed, 1.0, 0.2, 0.05,
                                 [](double x, double y) { return 3 * std::sin(0.05 * x) * std::cos(0.07 * y); });
}

owt::InspectParams single() {
  owt::InspectParams p;
  p.threads = 1;
  return p;
}

TEST(Diagnose, ClosedTetrahedron) {
  const auto d = owt::inspect(tetrahedron());
  EXPECT_EQ(d.vertices, 4u);
  EXPECT_EQ(d.faces, 4u);
  EXPECT_TRUE(d.closed);
  EXPECT_EQ(d.boundary_edges, 0u);
  EXPECT_EQ(d.boundary_loops, 0u);
  EXPECT_EQ(d.nonmanifold_edges, 0u);
  EXPECT_EQ(d.nonmanifold_vertices, 0u);
  EXPECT_EQ(d.inconsistent_edges, 0u);
  EXPECT_EQ(d.components, 1u);
  EXPECT_EQ(d.largest_component_faces, 4u);
  EXPECT_EQ(d.self_intersecting_pairs, 0u);
  EXPECT_NEAR(d.area_m2, 1.5 + std::sqrt(3.0) / 2, 1e-14);
  EXPECT_EQ(d.bbox.min, Vec3(0, 0, 0));
  EXPECT_EQ(d.bbox.max, Vec3(1, 1, 1));
}

TEST(Diagnose, ClosedCube) {
  const auto d = owt::inspect(cube(2.0));
  EXPECT_TRUE(d.closed);
  EXPECT_EQ(d.boundary_edges, 0u);
  EXPECT_EQ(d.components, 1u);
  EXPECT_EQ(d.inconsistent_edges, 0u);
  EXPECT_EQ(d.nonmanifold_vertices, 0u);
  EXPECT_EQ(d.degenerate_faces, 0u);
  EXPECT_EQ(d.self_intersecting_pairs, 0u);
  EXPECT_DOUBLE_EQ(d.area_m2, 24.0);
}

TEST(Diagnose, OpenGridBoundary) {
  for (int n : {1, 3, 10}) {
    TriangleSoup s;
    add_grid(s, n);
    const auto d = owt::inspect(s);
    EXPECT_EQ(d.boundary_edges, static_cast<std::size_t>(4 * n)) << n;
    EXPECT_EQ(d.boundary_loops, 1u);
    EXPECT_FALSE(d.closed);
    EXPECT_EQ(d.components, 1u);
    EXPECT_EQ(d.nonmanifold_edges, 0u);
    EXPECT_EQ(d.nonmanifold_vertices, 0u);
    EXPECT_EQ(d.inconsistent_edges, 0u);
    EXPECT_EQ(d.self_intersecting_pairs, 0u) << "flat grid: coplanar neighbours only touch";
    EXPECT_DOUBLE_EQ(d.area_m2, double(n) * n);
  }
}

TEST(Diagnose, DisjointPiecesAndUnreferenced) {
  TriangleSoup s;
  add_grid(s, 2);
  add_grid(s, 3, 10, 0, 0);
  add_v(s, 100, 100, 100);  // unreferenced
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.components, 2u);
  EXPECT_EQ(d.largest_component_faces, 18u);
  EXPECT_EQ(d.boundary_loops, 2u);
  EXPECT_EQ(d.boundary_edges, 8u + 12u);
  EXPECT_EQ(d.unreferenced_vertices, 1u);
  EXPECT_EQ(d.bbox.max, Vec3(13, 3, 0)) << "bbox covers referenced vertices only";
}

TEST(Diagnose, BowtieVertex) {
  TriangleSoup s;
  const uint32_t c = add_v(s, 0, 0, 0);
  const uint32_t a = add_v(s, 1, 0, 0), b = add_v(s, 1, 1, 0);
  const uint32_t e = add_v(s, -1, 0, 0), f = add_v(s, -1, -1, 0);
  add_f(s, c, a, b);
  add_f(s, c, e, f);
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.nonmanifold_vertices, 1u);
  EXPECT_EQ(d.nonmanifold_edges, 0u);
  EXPECT_EQ(d.components, 1u);
  EXPECT_EQ(d.boundary_edges, 6u);
  EXPECT_EQ(d.boundary_loops, 2u) << "loops touching at a bowtie vertex stay apart";
  EXPECT_EQ(d.self_intersecting_pairs, 0u);
}

TEST(Diagnose, BowtieInsideGrid) {
  // A grid with an extra triangle hanging off an interior-free corner vertex: that vertex becomes
  // non-manifold, nothing else does.
  TriangleSoup s;
  add_grid(s, 3);
  const uint32_t p = add_v(s, -1, -0.5, 0), q = add_v(s, -1, -1, 0);
  add_f(s, 0, p, q);
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.nonmanifold_vertices, 1u);
  EXPECT_EQ(d.components, 1u);
  EXPECT_EQ(d.boundary_loops, 2u);
}

TEST(Diagnose, NonManifoldEdge) {
  TriangleSoup s;
  const uint32_t v = add_v(s, 0, 0, 0), w = add_v(s, 1, 0, 0);
  add_f(s, v, w, add_v(s, 0.5, 1, 0));
  add_f(s, w, v, add_v(s, 0.5, -1, 0));
  add_f(s, v, w, add_v(s, 0.5, 0, 1));
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.nonmanifold_edges, 1u);
  EXPECT_EQ(d.boundary_edges, 6u);
  EXPECT_FALSE(d.closed);
  // Across the 3-face edge no fan continues: both of its vertices have 3 separate fans.
  EXPECT_EQ(d.nonmanifold_vertices, 2u);
  EXPECT_EQ(d.self_intersecting_pairs, 0u);
}

TEST(Diagnose, FlippedInteriorTriangle) {
  TriangleSoup s;
  add_grid(s, 4);
  // Face of the cell (1,1): interior, its 3 neighbours exist.
  const std::size_t f = 2 * (1 * 4 + 1);
  std::swap(s.triangles[f][1], s.triangles[f][2]);
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.inconsistent_edges, 3u);
  EXPECT_EQ(d.boundary_edges, 16u);
  EXPECT_EQ(d.nonmanifold_vertices, 0u);
  EXPECT_EQ(d.nonmanifold_edges, 0u);
  EXPECT_EQ(d.self_intersecting_pairs, 0u);
}

TEST(Diagnose, DegenerateFaces) {
  TriangleSoup s;
  add_grid(s, 2);
  const uint32_t a = add_v(s, 0, 0, 5), b = add_v(s, 1, 1, 6), c = add_v(s, 2, 2, 7);
  add_f(s, a, a, b);  // repeated index
  add_f(s, a, b, c);  // exactly collinear
  // Not exactly collinear in doubles (3 * 0.1 != 0.3): an exact test must not flag it.
  const uint32_t p = add_v(s, 0, 0, 9), q = add_v(s, 0.1, 1, 9), r = add_v(s, 0.3, 3, 9);
  add_f(s, p, q, r);
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.degenerate_faces, 2u);
  EXPECT_NEAR(d.area_m2, 4.0, 1e-12);
  EXPECT_EQ(d.self_intersecting_pairs, 0u);
}

TEST(Diagnose, DuplicateFacesAreDuplicatesAndOverlaps) {
  TriangleSoup s;
  add_grid(s, 2);
  s.triangles.push_back(s.triangles[0]);
  s.triangles.push_back(s.triangles[0]);  // 3 copies of face 0
  Tri r = s.triangles[5];
  std::swap(r[0], r[1]);
  s.triangles.push_back(r);  // reversed copy of face 5
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.duplicate_faces, 3u);
  // Coincident triangles overlap in their whole area: 3 copies -> 3 pairs, plus 1 pair.
  EXPECT_EQ(d.self_intersecting_pairs, 4u);
  EXPECT_GE(d.nonmanifold_edges, 3u);
}

TEST(Diagnose, TwoCrossingTriangles) {
  TriangleSoup s;
  add_tri(s, {0, 0, 0}, {2, 0, 0}, {0, 2, 0});
  add_tri(s, {0.5, 0.5, -1}, {0.5, 0.5, 1}, {3, 3, 0.5});
  EXPECT_EQ(owt::count_self_intersecting_pairs(s), 1u);
  EXPECT_EQ(owt::inspect(s).components, 2u);
}

TEST(Diagnose, TouchingInAPointCounts) {
  // No shared vertex; a corner of one triangle lies exactly on an edge of the other.
  TriangleSoup s;
  add_tri(s, {0, 0, 0}, {2, 0, 0}, {0, 2, 0});
  add_tri(s, {1, 0, 0}, {1, -1, 1}, {1, -1, -1});
  EXPECT_EQ(owt::count_self_intersecting_pairs(s), 1u);
}

TEST(Diagnose, GridCrossedByTiltedGrid) {
  // Grid A: flat n x n at z = 0. Grid B: in the plane x = c + s/2, z = s (s in -1.5..1.5), its y
  // rows offset by 1/4. Only B's middle row (s in [-0.5, 0.5]) meets z = 0, on the line x = c
  // through A's column k; there A's triangles cover y-pieces [m/2, (m+1)/2] and B's triangles
  // pieces [1/4 + m/2, 3/4 + m/2]; every B piece overlaps the 2 A pieces around it except the
  // last one, which sticks out of A: 2 * 2n - 1 pairs.
  const int n = 8, k = 3;
  const double c = k + 0.5;
  TriangleSoup s;
  add_grid(s, n);
  const uint32_t base = static_cast<uint32_t>(s.positions.size());
  const double srow[4] = {-1.5, -0.5, 0.5, 1.5};
  for (int j = 0; j <= n; ++j)
    for (int r = 0; r < 4; ++r) add_v(s, c + 0.5 * srow[r], 0.25 + j, srow[r]);
  auto id = [&](int r, int j) { return base + static_cast<uint32_t>(j * 4 + r); };
  for (int j = 0; j < n; ++j)
    for (int r = 0; r < 3; ++r) {
      add_f(s, id(r, j), id(r + 1, j), id(r + 1, j + 1));
      add_f(s, id(r, j), id(r + 1, j + 1), id(r, j + 1));
    }
  EXPECT_EQ(owt::count_self_intersecting_pairs(s, 1), static_cast<std::size_t>(4 * n - 1));
  EXPECT_EQ(owt::count_self_intersecting_pairs(s, 2), static_cast<std::size_t>(4 * n - 1));
}

TEST(Diagnose, SharedEdgeOrVertexTouchingIsNotAnIntersection) {
  TriangleSoup s;
  // Folded along a shared edge (not coplanar).
  add_tri(s, {0, 0, 0}, {1, 0, 0}, {0, 1, 0});
  add_f(s, 1, 0, add_v(s, 0.5, -1, 1));
  // Coplanar on opposite sides of the shared edge 0-1 with the first: the grid case.
  add_f(s, 1, 0, add_v(s, 0.5, -1, 0));
  // Sharing only vertex 0, its opposite edge crosses z = 0 outside the first triangle.
  {
    const uint32_t u1 = add_v(s, -1, -1, 1);
    const uint32_t u2 = add_v(s, -1, -1, -1);
    add_f(s, 0, u1, u2);
  }
  // Sharing only vertex 2, coplanar, in the adjacent sector across the edge 0-2 line.
  {
    const uint32_t u1 = add_v(s, -1, 0.5, 0);
    const uint32_t u2 = add_v(s, -1, 1.5, 0);
    add_f(s, 2, u1, u2);
  }
  EXPECT_EQ(owt::count_self_intersecting_pairs(s), 0u);
  EXPECT_EQ(owt::count_self_intersecting_pairs(s, 1), 0u);
}

TEST(Diagnose, CoplanarOverlapAcrossSharedEdgeCounts) {
  TriangleSoup s;
  add_tri(s, {0, 0, 0}, {2, 0, 0}, {0, 2, 0});
  add_f(s, 1, 0, add_v(s, 1, 1, 0));  // same side of edge 0-1, same plane: overlap
  EXPECT_EQ(owt::count_self_intersecting_pairs(s), 1u);
  TriangleSoup t;
  add_tri(t, {0, 0, 0}, {2, 0, 0}, {0, 2, 0});
  {
    const uint32_t u1 = add_v(t, 1, 0, 0);
    const uint32_t u2 = add_v(t, 1, -1, 0);
    add_f(t, 0, u1, u2);
  }  // shares vertex 0, edge along edge 0-1
  EXPECT_EQ(owt::count_self_intersecting_pairs(t), 1u) << "collinear partial overlap of edges";
}

TEST(Diagnose, UnweldedCopiesShareByPosition) {
  // Two grids side by side, the second with its own copy of the seam vertices (like tiles), and
  // one grid duplicated with new vertex indices: the seam is touching (shared by position), the
  // duplicate overlaps face for face.
  TriangleSoup s;
  add_grid(s, 3);
  add_grid(s, 3, 3, 0, 0);
  EXPECT_EQ(owt::count_self_intersecting_pairs(s), 0u);
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.components, 2u) << "topology is on indices as stored";
  EXPECT_EQ(d.boundary_edges, 24u);

  TriangleSoup t;
  add_grid(t, 2);
  add_grid(t, 2);  // same positions, new indices
  EXPECT_EQ(owt::inspect(t).duplicate_faces, 0u) << "duplicates are by index";
  // 8 coincident pairs; besides, every copy touches the other copy's neighbours only along
  // shared (by position) edges and vertices.
  EXPECT_EQ(owt::count_self_intersecting_pairs(t), 8u);
}

TEST(Diagnose, FanWithNeighbourFoldingThrough) {
  TriangleSoup s;
  const uint32_t c = add_v(s, 0, 0, 0);
  const uint32_t o[4] = {add_v(s, 1, 0, 0), add_v(s, 0, 1, 0), add_v(s, -1, 0, 0), add_v(s, 0, -1, 0)};
  for (int i = 0; i < 4; ++i) add_f(s, c, o[i], o[(i + 1) % 4]);
  // Shares the outer vertex (1,0,0); its opposite edge pierces the fan triangle (c, o0, o1).
  add_f(s, o[0], add_v(s, 0.2, 0.1, 1), add_v(s, 0.2, 0.1, -1));
  EXPECT_EQ(owt::count_self_intersecting_pairs(s), 1u);
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.self_intersecting_pairs, 1u);
  EXPECT_EQ(d.nonmanifold_vertices, 1u);  // the folding triangle hangs at o0 by a vertex only
}

TEST(Diagnose, BoxStageFindsEveryPair) {
  // Random triangles: the count equals a brute force over all pairs tested one by one.
  uint64_t rng = 7;
  TriangleSoup s;
  for (int i = 0; i < 150; ++i) {
    const double x = 10 * uniform(rng), y = 10 * uniform(rng), z = 10 * uniform(rng);
    uint32_t v[3];
    for (int k = 0; k < 3; ++k) v[k] = add_v(s, x + 3 * uniform(rng), y + 3 * uniform(rng), z + 3 * uniform(rng));
    add_f(s, v[0], v[1], v[2]);
  }
  std::size_t brute = 0;
  for (std::size_t a = 0; a < s.triangles.size(); ++a)
    for (std::size_t b = a + 1; b < s.triangles.size(); ++b) {
      TriangleSoup pair;
      for (std::size_t f : {a, b}) {
        const uint32_t i0 = add_v(pair, s.corner(f, 0).x, s.corner(f, 0).y, s.corner(f, 0).z);
        const uint32_t i1 = add_v(pair, s.corner(f, 1).x, s.corner(f, 1).y, s.corner(f, 1).z);
        const uint32_t i2 = add_v(pair, s.corner(f, 2).x, s.corner(f, 2).y, s.corner(f, 2).z);
        add_f(pair, i0, i1, i2);
      }
      brute += owt::count_self_intersecting_pairs(pair, 1);
    }
  EXPECT_GT(brute, 20u);
  EXPECT_EQ(owt::count_self_intersecting_pairs(s, 1), brute);
  EXPECT_EQ(owt::count_self_intersecting_pairs(s, 2), brute);
}

TEST(Diagnose, ThreadsDoNotChangeResults) {
  const TriangleSoup s = tiled_terrain(60, 3, 3, 11);
  owt::InspectParams p1, p2;
  p1.threads = 1;
  p2.threads = 2;
  const auto a = owt::inspect(s, p1), b = owt::inspect(s, p2);
  EXPECT_GT(a.self_intersecting_pairs, 100u) << "overlapping tiles cross each other";
  EXPECT_EQ(a.self_intersecting_pairs, b.self_intersecting_pairs);
  EXPECT_EQ(a.components, 9u);
  EXPECT_EQ(b.components, 9u);
  EXPECT_EQ(a.boundary_loops, 9u);
  EXPECT_EQ(a.boundary_edges, b.boundary_edges);
  EXPECT_EQ(a.nonmanifold_vertices, 0u);
  EXPECT_EQ(a.inconsistent_edges, 0u);
  EXPECT_EQ(a.duplicate_faces, 0u);
  EXPECT_EQ(a.area_m2, b.area_m2) << "deterministic summation";
  EXPECT_EQ(a.bbox.min, b.bbox.min);
  EXPECT_EQ(a.bbox.max, b.bbox.max);
}

TEST(Diagnose, EmptyAndBadInput) {
  TriangleSoup s;
  const auto d = owt::inspect(s);
  EXPECT_EQ(d.faces, 0u);
  EXPECT_FALSE(d.closed);
  EXPECT_TRUE(d.bbox.empty());
  add_v(s, 0, 0, 0);
  add_f(s, 0, 1, 2);
  EXPECT_THROW(owt::inspect(s), owt::UsageError);
  TriangleSoup n;
  add_tri(n, {0, 0, 0}, {NAN, 0, 0}, {0, 1, 0});
  add_f(n, 0, 2, add_v(n, -1, 0, 0));
  EXPECT_EQ(owt::count_self_intersecting_pairs(n), 0u) << "non-finite faces are skipped";
}


TEST(Diagnose, GridBroadPhaseMatchesCgalBoxIntersection) {
  // Tiled terrain (many near-coincident boxes) plus a few huge triangles slicing through it
  // (boxes over many grid cells take the "large box" path).
  TriangleSoup s = tiled_terrain(40, 2, 3, 5);
  uint64_t rng = 99;
  for (int i = 0; i < 6; ++i)
    add_tri(s, {40 * uniform(rng), 40 * uniform(rng), -5.0}, {40 * uniform(rng), 40 * uniform(rng), 5.0},
            {40 * uniform(rng), 40 * uniform(rng), 4 * uniform(rng) - 2});
  const std::size_t grid1 = owt::count_self_intersecting_pairs(s, 1);
  const std::size_t grid2 = owt::count_self_intersecting_pairs(s, 2);
  const std::size_t cgal1 = owt::diagnose_detail::count_self_intersecting_pairs_cgal(s, 1);
  const std::size_t cgal2 = owt::diagnose_detail::count_self_intersecting_pairs_cgal(s, 2);
  EXPECT_GT(grid1, 200u);
  EXPECT_EQ(grid1, cgal1);
  EXPECT_EQ(grid2, cgal1);
  EXPECT_EQ(cgal2, cgal1);
}


TEST(Diagnose, CrowdedCellPath) {
  // A coarse grid plus a patch of tiny triangles crossing one coarse face: the patch puts
  // thousands of boxes in a few grid cells (CGAL path inside the cell). Crossing pattern: the
  // tiny triangles stand vertically through z = 0 inside face 0 and each meets it once.
  TriangleSoup s;
  add_grid(s, 100);  // the coarse faces must be the majority: they set the grid cell size
  const std::size_t before = s.triangles.size();
  for (int i = 0; i < 80; ++i)
    for (int j = 0; j < 80; ++j) {
      const double x = 0.55 + 0.005 * i, y = 0.05 + 0.005 * j;  // inside face 0: y < x
      if (!(y < x - 0.004)) continue;
      add_tri(s, {x, y, -0.001}, {x + 0.002, y, 0.001}, {x, y + 0.002, 0.001});
    }
  const std::size_t tiny = s.triangles.size() - before;
  ASSERT_GT(tiny, 4096u);
  EXPECT_EQ(owt::count_self_intersecting_pairs(s, 2), tiny);
  EXPECT_EQ(owt::diagnose_detail::count_self_intersecting_pairs_cgal(s, 1), tiny);
}

TEST(Diagnose, SyntheticInsetAgainstItsTruth) {
  // The independent inset: its truth lists the bowtie vertices planted per tile, the floaters
  // and sinkers (separate components) and the tiles (one component each, unwelded).
  const std::string root = std::string(OWT_SHARED_DATA_DIR) + "/synthetic-inset-42";
  if (!std::filesystem::exists(root + "/production/metadata.xml")) GTEST_SKIP() << "no " << root;
  std::ifstream in(root + "/truth/truth.json");
  const auto truth = nlohmann::json::parse(in);
  std::size_t bowties = 0, tiles = 0;
  for (const auto& t : truth["production"]["tiles"]) {
    bowties += t["bowties"].get<std::size_t>();
    ++tiles;
  }
  const std::size_t pieces = truth["defects"]["floaters"].size() + truth["defects"]["sinkers"].size();
  owt::IngestParams ip;
  ip.check_textures = false;
  const owt::Ingested ing = owt::read_input(root + "/production", ip);
  owt::InspectParams p;
  p.self_intersections = true;
  const auto d = owt::inspect(ing.soup, p);
  EXPECT_EQ(d.faces, truth["production"]["total_triangles"].get<std::size_t>());
  EXPECT_EQ(d.nonmanifold_vertices, bowties);
  EXPECT_EQ(d.components, tiles + pieces);
  EXPECT_EQ(d.nonmanifold_edges, 0u);
  EXPECT_GT(d.self_intersecting_pairs, 1000u) << "the tile overlaps cross each other";
  EXPECT_FALSE(d.closed);
}


/// Runs scripts/independent_info.py (python3 + numpy) on an OBJ written from the soup and
/// compares every count it reports with inspect(); skipped when no python3 with numpy exists.
TEST(Diagnose, IndependentPythonCounterAgrees) {
  const std::string script = std::string(OWT_DATA_DIR) + "/../scripts/independent_info.py";
  std::string python;
  for (const char* py : {"/usr/bin/python3", "python3"})
    if (std::system((std::string(py) + " -c 'import numpy' >/dev/null 2>&1").c_str()) == 0) {
      python = py;
      break;
    }
  if (python.empty() || !std::filesystem::exists(script)) GTEST_SKIP() << "no python3 with numpy";

  TriangleSoup s = tiled_terrain(16, 2, 2, 3);
  uint64_t rng = 5;
  const std::size_t nf = s.triangles.size();
  for (int i = 0; i < 12; ++i) {
    const std::size_t f = splitmix(rng) % nf;
    std::swap(s.triangles[f][1], s.triangles[f][2]);  // flips
  }
  for (int i = 0; i < 5; ++i) s.triangles.push_back(s.triangles[splitmix(rng) % nf]);  // duplicates
  for (int i = 0; i < 7; ++i) {  // fins: non-manifold edges
    const Tri t = s.triangles[splitmix(rng) % nf];
    add_f(s, t[0], t[1], add_v(s, s.positions[t[0]].x, s.positions[t[0]].y, 5.0 + i));
  }
  s.triangles.push_back({3, 3, 4});  // repeated index
  add_tri(s, {50, 0, 0}, {51, 1, 1}, {53, 3, 3});  // collinear
  add_v(s, 1, 2, 3);  // unreferenced

  const auto dir = std::filesystem::temp_directory_path() / ("owt_diag_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const std::string obj = (dir / "x.obj").string(), out = (dir / "x.json").string();
  {
    std::ofstream o(obj);
    char buf[128];
    for (const Vec3& p : s.positions) {
      std::snprintf(buf, sizeof buf, "v %.17g %.17g %.17g\n", p.x, p.y, p.z);
      o << buf;
    }
    for (const Tri& t : s.triangles) o << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
  }
  ASSERT_EQ(std::system((python + " " + script + " " + obj + " > " + out).c_str()), 0);
  std::ifstream in(out);
  const auto j = nlohmann::json::parse(in);
  const auto d = owt::inspect(s);
  std::filesystem::remove_all(dir);
  EXPECT_EQ(j["vertices"].get<std::size_t>(), d.vertices);
  EXPECT_EQ(j["faces"].get<std::size_t>(), d.faces);
  EXPECT_EQ(j["boundary_edges"].get<std::size_t>(), d.boundary_edges);
  EXPECT_EQ(j["nonmanifold_edges"].get<std::size_t>(), d.nonmanifold_edges);
  EXPECT_EQ(j["inconsistent_edges"].get<std::size_t>(), d.inconsistent_edges);
  EXPECT_EQ(j["degenerate_faces"].get<std::size_t>(), d.degenerate_faces);
  EXPECT_EQ(j["duplicate_faces"].get<std::size_t>(), d.duplicate_faces);
  EXPECT_EQ(j["components"].get<std::size_t>(), d.components);
  EXPECT_EQ(j["largest_component_faces"].get<std::size_t>(), d.largest_component_faces);
  EXPECT_EQ(j["unreferenced_vertices"].get<std::size_t>(), d.unreferenced_vertices);
  EXPECT_NEAR(j["area_m2"].get<double>(), d.area_m2, 1e-9 * d.area_m2);
  EXPECT_EQ(d.degenerate_faces, 2u);
  EXPECT_GE(d.duplicate_faces, 1u);
  EXPECT_GE(d.nonmanifold_edges, 7u);
}

}  // namespace
