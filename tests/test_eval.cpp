/// Tests of the eval module (docs/quality.md): distances, sampling, segmentation measures and
/// evaluate() on constructed scenes whose answers are known exactly or analytically.
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/synth.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <unistd.h>

namespace fs = std::filesystem;
using owt::TriangleSoup;
using owt::Vec3;

namespace {

void add_tri(TriangleSoup& s, Vec3 a, Vec3 b, Vec3 c) {
  const uint32_t n = static_cast<uint32_t>(s.positions.size());
  s.positions.insert(s.positions.end(), {a, b, c});
  s.triangles.push_back({n, n + 1, n + 2});
}
/// Quad a-b-c-d (counter-clockwise seen from its normal) as two triangles.
void add_quad(TriangleSoup& s, Vec3 a, Vec3 b, Vec3 c, Vec3 d) {
  add_tri(s, a, b, c);
  add_tri(s, a, c, d);
}
/// Axis-aligned horizontal rectangle at height z, split into nx*ny cells.
void add_grid(TriangleSoup& s, double x0, double y0, double x1, double y1, double z, int nx, int ny) {
  for (int i = 0; i < nx; ++i)
    for (int j = 0; j < ny; ++j) {
      const double xa = x0 + (x1 - x0) * i / nx, xb = x0 + (x1 - x0) * (i + 1) / nx;
      const double ya = y0 + (y1 - y0) * j / ny, yb = y0 + (y1 - y0) * (j + 1) / ny;
      add_quad(s, {xa, ya, z}, {xb, ya, z}, {xb, yb, z}, {xa, yb, z});
    }
}
/// Surface of the box [lo, hi] (outward oriented).
TriangleSoup box_surface(Vec3 lo, Vec3 hi) {
  TriangleSoup s;
  const Vec3 p[8] = {{lo.x, lo.y, lo.z}, {hi.x, lo.y, lo.z}, {hi.x, hi.y, lo.z}, {lo.x, hi.y, lo.z},
                     {lo.x, lo.y, hi.z}, {hi.x, lo.y, hi.z}, {hi.x, hi.y, hi.z}, {lo.x, hi.y, hi.z}};
  add_quad(s, p[0], p[3], p[2], p[1]);  // bottom
  add_quad(s, p[4], p[5], p[6], p[7]);  // top
  add_quad(s, p[0], p[1], p[5], p[4]);  // y = lo
  add_quad(s, p[1], p[2], p[6], p[5]);  // x = hi
  add_quad(s, p[2], p[3], p[7], p[6]);  // y = hi
  add_quad(s, p[3], p[0], p[4], p[7]);  // x = lo
  return s;
}

owt::DistanceParams dense(double per_m2 = 400) {
  owt::DistanceParams p;
  p.samples_per_m2 = per_m2;
  return p;
}

void expect_all(const owt::DistanceStats& s, double v, double tol) {
  EXPECT_NEAR(s.mean, v, tol);
  EXPECT_NEAR(s.rms, v, tol);
  EXPECT_NEAR(s.p95, v, tol);
  EXPECT_NEAR(s.max, v, tol);
}

/// A building box [x0,x1]x[y0,y1]x[z0,z1] as truth faces (4 walls, roof, floor) in JSON.
nlohmann::json box_building_json(int id, double x0, double y0, double x1, double y1, double z0, double z1) {
  auto face = [](int fid, const char* type, std::vector<std::array<double, 3>> poly, std::array<double, 4> plane,
                 double area) {
    nlohmann::json jp = nlohmann::json::array();
    for (auto& p : poly) jp.push_back({p[0], p[1], p[2]});
    return nlohmann::json{{"id", fid}, {"type", type}, {"polygon", jp}, {"plane", plane}, {"area", area}};
  };
  const double h = z1 - z0, wx = x1 - x0, wy = y1 - y0;
  nlohmann::json faces = nlohmann::json::array();
  faces.push_back(face(0, "wall", {{x0, y0, z0}, {x1, y0, z0}, {x1, y0, z1}, {x0, y0, z1}}, {0, -1, 0, y0}, wx * h));
  faces.push_back(face(1, "wall", {{x1, y0, z0}, {x1, y1, z0}, {x1, y1, z1}, {x1, y0, z1}}, {1, 0, 0, -x1}, wy * h));
  faces.push_back(face(2, "wall", {{x1, y1, z0}, {x0, y1, z0}, {x0, y1, z1}, {x1, y1, z1}}, {0, 1, 0, -y1}, wx * h));
  faces.push_back(face(3, "wall", {{x0, y1, z0}, {x0, y0, z0}, {x0, y0, z1}, {x0, y1, z1}}, {-1, 0, 0, x0}, wy * h));
  faces.push_back(face(4, "roof", {{x0, y0, z1}, {x1, y0, z1}, {x1, y1, z1}, {x0, y1, z1}}, {0, 0, 1, -z1}, wx * wy));
  faces.push_back(face(5, "floor", {{x0, y1, z0}, {x1, y1, z0}, {x1, y0, z0}, {x0, y0, z0}}, {0, 0, -1, z0}, wx * wy));
  return {{"id", id}, {"faces", faces}};
}

void write_obj_text(const fs::path& path, const TriangleSoup& s) {
  std::ofstream o(path);
  o.precision(17);
  for (const Vec3& p : s.positions) o << "v " << p.x << ' ' << p.y << ' ' << p.z << '\n';
  for (const auto& t : s.triangles) o << "f " << t[0] + 1 << ' ' << t[1] + 1 << ' ' << t[2] + 1 << '\n';
}

void write_ply_ascii(const fs::path& path, const TriangleSoup& s, const std::vector<int>& label,
                     const std::vector<int>& segment) {
  std::ofstream o(path);
  o.precision(17);
  o << "ply\nformat ascii 1.0\nelement vertex " << s.positions.size()
    << "\nproperty double x\nproperty double y\nproperty double z\nelement face " << s.triangles.size()
    << "\nproperty list uchar int vertex_indices\nproperty int label\nproperty int segment\nend_header\n";
  for (const Vec3& p : s.positions) o << p.x << ' ' << p.y << ' ' << p.z << '\n';
  for (std::size_t f = 0; f < s.triangles.size(); ++f)
    o << "3 " << s.triangles[f][0] << ' ' << s.triangles[f][1] << ' ' << s.triangles[f][2] << ' ' << label[f] << ' '
      << segment[f] << '\n';
}

owt::TrueBuilding building_from_json(const nlohmann::json& jb) {
  owt::TrueBuilding b;
  b.id = jb["id"];
  for (const auto& jf : jb["faces"]) {
    owt::TrueFace f;
    f.id = jf["id"];
    f.type = jf["type"];
    for (const auto& p : jf["polygon"]) f.polygon.push_back({p[0], p[1], p[2]});
    for (int k = 0; k < 4; ++k) f.plane[k] = jf["plane"][k];
    f.area = jf["area"];
    b.faces.push_back(f);
  }
  return b;
}

/// Test scene: 10 x 10 m flat ground at z = 0 and one 2 x 2 x 3 m box building on [4,6]².
struct Scene {
  owt::Truth truth;
  TriangleSoup terrain_visible;  // unit cells minus the footprint
  TriangleSoup buildings;        // walls + roof
};
Scene make_scene() {
  Scene sc;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j)
      if (!(i >= 4 && i < 6 && j >= 4 && j < 6)) add_grid(sc.terrain_visible, i, j, i + 1, j + 1, 0, 1, 1);
  const owt::TrueBuilding b = building_from_json(box_building_json(7, 4, 4, 6, 6, 0, 3));
  sc.truth.buildings.push_back(b);
  sc.truth.domain = {0, 0, 10, 10};
  sc.truth.has_domain = true;
  sc.buildings = owt::true_building_surfaces(sc.truth);
  return sc;
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() / ("owt_eval_test_" + std::to_string(::getpid()) + "_" +
                                        std::to_string(std::random_device{}()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

/// Writes the scene as a truth folder <dir>/truth/ (truth.json, terrain_visible.obj).
void write_truth_folder(const fs::path& dir, const Scene& sc) {
  fs::create_directories(dir / "truth");
  write_obj_text(dir / "truth" / "terrain_visible.obj", sc.terrain_visible);
  nlohmann::json j = {{"format", "owtbuild-eval-truth/1"},
                      {"domain", {0, 0, 10, 10}},
                      {"terrain", {{"mesh", nullptr}, {"visible_mesh", "terrain_visible.obj"}}},
                      {"buildings", {box_building_json(7, 4, 4, 6, 6, 0, 3)}}};
  std::ofstream(dir / "truth" / "truth.json") << j.dump(1);
}

}  // namespace

// ------------------------------------------------------------------------------- distances

TEST(EvalDistance, ParallelUnitSquaresAreOneTenthApart) {
  TriangleSoup a, b;
  add_quad(a, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
  add_quad(b, {0, 0, 0.1}, {1, 0, 0.1}, {1, 1, 0.1}, {0, 1, 0.1});
  const owt::SymmetricDistance d = owt::symmetric_distance(a, b, dense());
  expect_all(d.a_to_b, 0.1, 1e-9);
  expect_all(d.b_to_a, 0.1, 1e-9);
  expect_all(d.both, 0.1, 1e-9);
  EXPECT_EQ(d.a_to_b.samples, 400u);
  EXPECT_EQ(d.both.samples, 800u);
}

TEST(EvalDistance, NearbyFacesAreAllThatCountAndNeverFartherThanASubset) {
  // A unit square model; the capture holds a square 0.3 m above it (its own faces, say) and
  // one 0.1 m below it but 1.5 m to the side (a wall the segmentation gave to the ground,
  // only partly under the model), and a square 0.05 m above it but 10 m away.
  TriangleSoup model, own, capture;
  add_quad(model, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
  add_quad(own, {0, 0, 0.3}, {1, 0, 0.3}, {1, 1, 0.3}, {0, 1, 0.3});
  capture = own;
  add_quad(capture, {0.5, 0, -0.1}, {2.5, 0, -0.1}, {2.5, 1, -0.1}, {0.5, 1, -0.1});
  add_quad(capture, {10, 0, 0.05}, {11, 0, 0.05}, {11, 1, 0.05}, {10, 1, 0.05});
  const owt::DistanceStats to_own = owt::symmetric_distance(model, own, dense()).a_to_b;
  expect_all(to_own, 0.3, 1e-9);
  // Margin 2: the far square is left out; half the model is 0.1 from the side square.
  const owt::DistanceStats near = owt::distance_to_nearby_faces(owt::surface_samples(model, dense()), capture, 2.0, dense());
  EXPECT_EQ(near.samples, to_own.samples);
  EXPECT_NEAR(near.max, 0.3, 1e-9);
  EXPECT_NEAR(near.p90, 0.3, 1e-9);
  EXPECT_LT(near.rms, to_own.rms);
  EXPECT_GT(near.rms, 0.1);
  // Margin 20: the far square is in, but farther than both others (never nearer than 0.05).
  const owt::DistanceStats all = owt::distance_to_nearby_faces(owt::surface_samples(model, dense()), capture, 20.0, dense());
  EXPECT_NEAR(all.rms, near.rms, 1e-12);
  // No face within the margin: every sample is unreachable.
  TriangleSoup far;
  add_quad(far, {10, 0, 0}, {11, 0, 0}, {11, 1, 0}, {10, 1, 0});
  EXPECT_TRUE(std::isinf(owt::distance_to_nearby_faces(owt::surface_samples(model, dense()), far, 1.0, dense()).median));
  EXPECT_THROW(owt::distance_to_nearby_faces(owt::surface_samples(model, dense()), capture, -1.0, dense()), owt::UsageError);
  EXPECT_THROW(owt::surface_samples(TriangleSoup{}, dense()), owt::UsageError);
}

TEST(EvalDistance, SameSquareIsZero) {
  TriangleSoup a;
  add_quad(a, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
  TriangleSoup b;  // same square, other triangulation and a finer grid
  add_grid(b, 0, 0, 1, 1, 0, 3, 5);
  const owt::SymmetricDistance d = owt::symmetric_distance(a, b, dense());
  expect_all(d.both, 0.0, 1e-12);
}

TEST(EvalDistance, TiltedPlaneOffsetAlongItsNormal) {
  // A tilted, irregularly triangulated rectangle and the same rectangle moved by 0.37 m along
  // its normal: every nearest distance is exactly 0.37 in both directions.
  const Vec3 o{100, 200, 50}, u = owt::normalized(Vec3{1, 2, 0.5}), w0 = owt::normalized(owt::cross(u, Vec3{0, 0, 1}));
  const Vec3 n = owt::normalized(owt::cross(u, w0)), v = owt::cross(n, u);
  auto pt = [&](double s, double t, double off) { return o + u * s + v * t + n * off; };
  TriangleSoup a, b;
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 4; ++j) {
      const double s0 = i * i * 0.25, s1 = (i + 1) * (i + 1) * 0.25, t0 = j, t1 = j + 1;
      add_quad(a, pt(s0, t0, 0), pt(s1, t0, 0), pt(s1, t1, 0), pt(s0, t1, 0));
    }
  add_quad(b, pt(0, 0, 0.37), pt(9, 0, 0.37), pt(9, 4, 0.37), pt(0, 4, 0.37));
  const owt::SymmetricDistance d = owt::symmetric_distance(a, b, dense(50));
  expect_all(d.both, 0.37, 1e-9);
}

TEST(EvalDistance, NestedCubesHaveAnalyticBounds) {
  // Inner unit cube, outer cube grown by d: inner -> outer is exactly d everywhere;
  // outer -> inner lies in [d, sqrt(3) d] (corner regions are farther).
  const double d = 0.05;
  const TriangleSoup inner = box_surface({0, 0, 0}, {1, 1, 1});
  const TriangleSoup outer = box_surface({-d, -d, -d}, {1 + d, 1 + d, 1 + d});
  const owt::SymmetricDistance r = owt::symmetric_distance(inner, outer, dense(2000));
  expect_all(r.a_to_b, d, 1e-9);
  EXPECT_GE(r.b_to_a.mean, d);
  EXPECT_LE(r.b_to_a.max, std::sqrt(3.0) * d + 1e-9);
  EXPECT_GT(r.b_to_a.max, 1.3 * d);  // samples near the outer corners exist
  // Edge strips of the outer cube (width d along each edge) have distance in (d, sqrt(2) d];
  // they are ~ 12 * 2 * d / 6.6 of the area, so the mean is slightly above d.
  EXPECT_LT(r.b_to_a.mean, 1.05 * d);
}

TEST(EvalDistance, P95OnAStepOfKnownShare) {
  // Truth: flat 10 x 1 m strip. Result: the same strip with the last 10 % (or 4 %) lifted by h.
  const double h = 0.2;
  TriangleSoup truth;
  add_quad(truth, {0, 0, 0}, {10, 0, 0}, {10, 1, 0}, {0, 1, 0});
  for (double share : {0.10, 0.04}) {
    const double xs = 10 * (1 - share);
    TriangleSoup result;
    add_quad(result, {0, 0, 0}, {xs, 0, 0}, {xs, 1, 0}, {0, 1, 0});
    add_quad(result, {xs, 0, h}, {10, 0, h}, {10, 1, h}, {xs, 1, h});
    const owt::SymmetricDistance d = owt::symmetric_distance(result, truth, dense(100));
    const auto& s = d.a_to_b;
    ASSERT_EQ(s.samples, 1000u);
    EXPECT_NEAR(s.max, h, 1e-9);
    EXPECT_NEAR(s.mean, share * h, 2 * h / 1000.0);  // stratified: share * N samples, +-1
    EXPECT_NEAR(s.rms, std::sqrt(share) * h, 0.02 * h);
    if (share > 0.05)
      EXPECT_NEAR(s.p95, h, 1e-9);
    else
      EXPECT_NEAR(s.p95, 0.0, 1e-9);
  }
}

TEST(EvalDistance, TiledSearchGivesTheSameDistancesAsOneTree) {
  // A wavy 40 x 40 m terrain of 12,800 faces and a tall box on it, searched through tiles of
  // 500 faces: the points are on and near it, outside its box and 60 m above it (farther than
  // any first-round margin, so they need the later, larger rounds). Every distance must equal
  // the single tree's.
  TriangleSoup target;
  const int n = 80;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i)
      target.positions.push_back({i * 0.5, j * 0.5, 0.3 * std::sin(i * 0.3) * std::cos(j * 0.2)});
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
      target.triangles.push_back({a, b, d});
      target.triangles.push_back({a, d, c});
    }
  owt::append_soup(target, box_surface({10, 10, 0}, {14, 13, 25}));
  std::vector<Vec3> points = owt::sample_surface(target, 3000, 7);
  for (int k = 0; k < 400; ++k) {
    const double u = (k % 20) / 19.0, v = (k / 20) / 19.0;
    points.push_back({-30 + 100 * u, -30 + 100 * v, 2.0 * (k % 7) - 4});  // around and outside
    points.push_back({40 * u, 40 * v, 60.0});                               // high above
  }
  const std::vector<double> one = owt::nearest_distances(target, points, 0, 2);
  const std::vector<double> tiled = owt::nearest_distances(target, points, 500, 2);
  ASSERT_EQ(tiled.size(), one.size());
  double worst = 0, farthest = 0;
  for (std::size_t i = 0; i < one.size(); ++i) {
    worst = std::max(worst, std::fabs(tiled[i] - one[i]));
    farthest = std::max(farthest, one[i]);
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(farthest, 35.0);  // the far points were there
  // symmetric_distance takes the same route
  owt::DistanceParams p = dense(2);
  p.tile_faces = 500;
  const TriangleSoup lifted = box_surface({5, 5, 1}, {30, 20, 8});
  const owt::SymmetricDistance a = owt::symmetric_distance(lifted, target, p);
  p.tile_faces = 0;
  const owt::SymmetricDistance b = owt::symmetric_distance(lifted, target, p);
  EXPECT_NEAR(a.a_to_b.max, b.a_to_b.max, 1e-9);
  EXPECT_NEAR(a.b_to_a.rms, b.b_to_a.rms, 1e-9);
  EXPECT_NEAR(a.both.p95, b.both.p95, 1e-9);
}

TEST(EvalDistance, RejectsEmptyAndBadParameters) {
  TriangleSoup a, empty;
  add_quad(a, {0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0});
  EXPECT_THROW(owt::symmetric_distance(a, empty), owt::UsageError);
  EXPECT_THROW(owt::symmetric_distance(empty, a), owt::UsageError);
  owt::DistanceParams p;
  p.samples_per_m2 = 0;
  EXPECT_THROW(owt::symmetric_distance(a, a, p), owt::UsageError);
  p.samples_per_m2 = 1e9;  // capped by max_samples
  p.max_samples = 1000;
  EXPECT_EQ(owt::symmetric_distance(a, a, p).a_to_b.samples, 1000u);
}

TEST(EvalDistance, StatsNearestRankPercentile) {
  std::vector<double> v;
  for (int i = 100; i >= 1; --i) v.push_back(i);  // descending: the ranks must not depend on order
  const owt::DistanceStats s = owt::distance_stats(v);
  EXPECT_DOUBLE_EQ(s.median, 50.0);
  EXPECT_DOUBLE_EQ(s.p90, 90.0);
  EXPECT_DOUBLE_EQ(s.p95, 95.0);
  EXPECT_DOUBLE_EQ(s.max, 100.0);
  EXPECT_DOUBLE_EQ(s.mean, 50.5);
  EXPECT_NEAR(s.rms, std::sqrt(101.0 * 201.0 / 6.0), 1e-9);
  EXPECT_EQ(owt::distance_stats({}).samples, 0u);
  const owt::DistanceStats one = owt::distance_stats({3.0});
  EXPECT_DOUBLE_EQ(one.median, 3.0);
  EXPECT_DOUBLE_EQ(one.p90, 3.0);
}

// -------------------------------------------------------------------------------- sampling

TEST(EvalSample, AreaUniformOnUnequalTrianglesAndDeterministic) {
  // Left half [0,1]x[0,1]: 2 big triangles; right half [1,2]x[0,1]: 2*20*20 small ones.
  // Faces are shuffled so that halves are interleaved in face order.
  TriangleSoup s;
  add_grid(s, 0, 0, 1, 1, 0, 1, 1);
  add_grid(s, 1, 0, 2, 1, 0, 20, 20);
  std::mt19937 rng(3);
  std::shuffle(s.triangles.begin(), s.triangles.end(), rng);
  const std::size_t n = 20000;
  const std::vector<Vec3> p = owt::sample_surface(s, n, 42);
  ASSERT_EQ(p.size(), n);
  std::size_t left = 0, bottom = 0;
  for (const Vec3& q : p) {
    ASSERT_EQ(q.z, 0.0);
    ASSERT_TRUE(q.x >= 0 && q.x <= 2 && q.y >= 0 && q.y <= 1);
    left += q.x < 1;
    bottom += q.y < 0.5;
  }
  // Binomial bound: 4 sigma = 4 * sqrt(n / 4).
  const double bound = 4 * std::sqrt(n / 4.0);
  EXPECT_NEAR(static_cast<double>(left), n / 2.0, bound);
  EXPECT_NEAR(static_cast<double>(bottom), n / 2.0, bound);
  // Deterministic per seed, different for another seed.
  const std::vector<Vec3> again = owt::sample_surface(s, n, 42);
  const std::vector<Vec3> other = owt::sample_surface(s, n, 43);
  std::size_t same = 0, differ = 0;
  for (std::size_t i = 0; i < n; ++i) {
    same += p[i] == again[i];
    differ += p[i] != other[i];
  }
  EXPECT_EQ(same, n);
  EXPECT_GT(differ, n - 10);
}

TEST(EvalSample, PointsLieInsideTheirTriangle) {
  TriangleSoup s;
  add_tri(s, {0, 0, 0}, {4, 0, 0}, {0, 1, 3});
  add_tri(s, {1, 1, 1}, {1, 1, 1}, {2, 2, 2});  // degenerate: never sampled
  for (const Vec3& q : owt::sample_surface(s, 5000, 7)) {
    // On the plane through the first triangle, with non-negative barycentric coordinates.
    const Vec3 a{0, 0, 0}, b{4, 0, 0}, c{0, 1, 3};
    const Vec3 nrm = owt::triangle_area_vector(a, b, c);
    ASSERT_NEAR(owt::dot(q - a, nrm), 0.0, 1e-9);
    const double area = owt::norm(nrm);
    const double wa = owt::dot(owt::triangle_area_vector(q, b, c), nrm) / (area * area);
    const double wb = owt::dot(owt::triangle_area_vector(a, q, c), nrm) / (area * area);
    ASSERT_GE(wa, -1e-12);
    ASSERT_GE(wb, -1e-12);
    ASSERT_LE(wa + wb, 1 + 1e-12);
  }
  EXPECT_TRUE(owt::sample_surface(TriangleSoup{}, 10, 1).empty());
}

// --------------------------------------------------------------------------- triangulation

TEST(EvalPolygon, EarClippingHandlesNonConvexPolygons) {
  // L-shaped roof (fan triangulation from corner 0 would cover the notch) and a comb.
  const std::vector<Vec3> L = {{0, 0, 5}, {4, 0, 5}, {4, 1, 5}, {1, 1, 5}, {1, 3, 5}, {0, 3, 5}};
  const std::vector<Vec3> comb = {{0, 0, 0}, {7, 0, 0}, {7, 2, 0}, {6, 2, 0}, {6, 1, 0}, {5, 1, 0},
                                   {5, 2, 0}, {4, 2, 0}, {4, 1, 0}, {3, 1, 0}, {3, 2, 0}, {2, 2, 0},
                                   {2, 1, 0}, {1, 1, 0}, {1, 2, 0}, {0, 2, 0}};
  const double expect_area[] = {4 + 2, 7 + 4};
  int idx = 0;
  for (const auto& poly : {L, comb}) {
    TriangleSoup s;
    const std::size_t nt = owt::triangulate_polygon(poly, s);
    EXPECT_EQ(nt, poly.size() - 2);
    double signed_area = 0;
    for (std::size_t f = 0; f < s.num_faces(); ++f) {
      const Vec3 av = owt::triangle_area_vector(s.corner(f, 0), s.corner(f, 1), s.corner(f, 2));
      EXPECT_GE(av.z, 0.0) << "flipped triangle " << f;
      signed_area += 0.5 * av.z;
    }
    EXPECT_NEAR(signed_area, expect_area[idx], 1e-9);
    EXPECT_NEAR(s.area(), expect_area[idx], 1e-9);
    ++idx;
  }
  // A vertical wall polygon keeps its orientation (normal +x).
  TriangleSoup w;
  owt::triangulate_polygon({{1, 0, 0}, {1, 2, 0}, {1, 2, 3}, {1, 0, 3}}, w);
  ASSERT_EQ(w.num_faces(), 2u);
  EXPECT_GT(owt::triangle_area_vector(w.corner(0, 0), w.corner(0, 1), w.corner(0, 2)).x, 0);
  TriangleSoup none;
  EXPECT_EQ(owt::triangulate_polygon({{0, 0, 0}, {1, 1, 1}, {2, 2, 2}}, none), 0u);
}

// ---------------------------------------------------------------------------- segmentation

TEST(EvalSegmentation, GroundIoUOnALabelledMesh) {
  const Scene sc = make_scene();
  // Result: the visible ground (96 unit cells, 1 cm above), the roof as 4 unit cells and a
  // floater cell 10 m up. Mislabel one roof cell as ground and one ground cell as building.
  TriangleSoup r;
  std::vector<int32_t> label;
  for (int i = 0; i < 10; ++i)
    for (int j = 0; j < 10; ++j) {
      const bool roof = i >= 4 && i < 6 && j >= 4 && j < 6;
      add_grid(r, i, j, i + 1, j + 1, roof ? 3.02 : 0.01, 1, 1);
      int l = roof ? 1 : 0;
      if (i == 4 && j == 4) l = 0;  // roof cell called ground
      if (i == 0 && j == 0) l = 1;  // ground cell called building
      label.insert(label.end(), 2, l);
    }
  add_grid(r, 2, 2, 3, 3, 10, 1, 1);
  label.insert(label.end(), 2, 2);
  const owt::GroundSegmentationStats g = owt::ground_segmentation(r, label, sc.buildings, sc.terrain_visible);
  EXPECT_NEAR(g.area, 101, 1e-9);
  EXPECT_NEAR(g.iou_building, 3.0 / (4 + 4 - 3), 1e-12);
  EXPECT_NEAR(g.building_accuracy, 99.0 / 101.0, 1e-12);
  EXPECT_NEAR(g.accuracy, 99.0 / 101.0, 1e-12);
  EXPECT_NEAR(g.iou_ground, 95.0 / 97.0, 1e-12);
  EXPECT_NEAR(g.confusion[2][2], 1.0, 1e-12);  // the floater is "other" in truth and prediction
  EXPECT_NEAR(g.confusion[1][0], 1.0, 1e-12);
  EXPECT_NEAR(g.confusion[0][1], 1.0, 1e-12);
  EXPECT_THROW(owt::ground_segmentation(r, std::vector<int32_t>(3, 0), sc.buildings, sc.terrain_visible),
               owt::UsageError);
}

TEST(EvalSegmentation, PlaneRecallAndPrecisionOnAConstructedExample) {
  const Scene sc = make_scene();
  TriangleSoup r;
  std::vector<int32_t> seg;
  auto quad = [&](Vec3 a, Vec3 b, Vec3 c, Vec3 d, int s) {
    add_quad(r, a, b, c, d);
    seg.insert(seg.end(), 2, s);
  };
  add_grid(r, 4, 4, 6, 6, 3, 2, 2);  // roof: one segment -> matched
  seg.insert(seg.end(), 8, 0);
  for (int k = 0; k < 3; ++k)  // east wall x = 6 split in 3 segments of 2 m² -> not matched
    quad({6, 4, double(k)}, {6, 6, double(k)}, {6, 6, k + 1.0}, {6, 4, k + 1.0}, 1 + k);
  // west wall x = 4: 4 m² in segment 4 (matched: >= half of the wall and of the segment),
  // 2 m² in segment 5 (unmatched).
  quad({4, 6, 0}, {4, 4, 0}, {4, 4, 2}, {4, 6, 2}, 4);
  quad({4, 6, 2}, {4, 4, 2}, {4, 4, 3}, {4, 6, 3}, 5);
  // north wall y = 6 in one segment together with 8 m² of ground: overlap 6 < 14 / 2 -> not matched.
  quad({6, 6, 0}, {4, 6, 0}, {4, 6, 3}, {6, 6, 3}, 6);
  quad({0, 0, 0}, {4, 0, 0}, {4, 2, 0}, {0, 2, 0}, 6);
  // south wall: nothing. Ground with segment -1 is ignored.
  quad({7, 7, 0}, {9, 7, 0}, {9, 9, 0}, {7, 9, 0}, -1);
  owt::SegmentationParams sp;
  sp.tolerance = 0.2;
  const owt::PlaneSegmentationStats p = owt::plane_segmentation(r, seg, sc.truth, sp);
  EXPECT_EQ(p.true_faces, 5u);  // 4 walls of 6 m² and a roof of 4 m²; the floor is not visible
  EXPECT_EQ(p.matched_faces, 2u);
  EXPECT_EQ(p.segments, 7u);
  EXPECT_EQ(p.matched_segments, 2u);
  EXPECT_DOUBLE_EQ(p.recall, 2.0 / 5.0);
  EXPECT_DOUBLE_EQ(p.precision, 2.0 / 7.0);
  for (const auto& f : p.faces) {
    if (f.type == "roof") {
      EXPECT_TRUE(f.matched);
      EXPECT_EQ(f.best_segment, 0);
      EXPECT_NEAR(f.overlap, 4, 1e-12);
    } else if (f.face == 1) {  // east
      EXPECT_FALSE(f.matched);
      EXPECT_NEAR(f.overlap, 2, 1e-12);
    } else if (f.face == 3) {  // west
      EXPECT_TRUE(f.matched);
      EXPECT_EQ(f.best_segment, 4);
    } else if (f.face == 2) {  // north
      EXPECT_FALSE(f.matched);
      EXPECT_EQ(f.best_segment, 6);
      EXPECT_NEAR(f.segment_area, 14, 1e-12);
    } else if (f.face == 0) {  // south
      EXPECT_EQ(f.best_segment, -1);
    }
  }
}

TEST(EvalSegmentation, PlaneMatchingWithManyBuildings) {
  // 5 x 4 box buildings; the result is their true walls and roofs, one segment per true face,
  // except the roofs of the odd buildings, which are left unsegmented (-1).
  owt::Truth truth;
  for (int k = 0; k < 20; ++k) {
    const double x = (k % 5) * 10.0, y = (k / 5) * 10.0;
    truth.buildings.push_back(building_from_json(box_building_json(k, x, y, x + 4, y + 3, 0, 2 + k % 3)));
  }
  const TriangleSoup r = owt::true_building_surfaces(truth);
  ASSERT_EQ(r.num_faces(), 20u * 5 * 2);
  std::vector<int32_t> seg(r.num_faces());
  for (std::size_t f = 0; f < r.num_faces(); ++f) {
    const std::size_t face = f / 2, building = face / 5;
    seg[f] = (face % 5 == 4 && building % 2 == 1) ? -1 : static_cast<int32_t>(face);
  }
  owt::SegmentationParams sp;
  sp.tolerance = 0.1;
  const owt::PlaneSegmentationStats p = owt::plane_segmentation(r, seg, truth, sp);
  EXPECT_EQ(p.true_faces, 100u);
  EXPECT_EQ(p.matched_faces, 90u);
  EXPECT_EQ(p.segments, 90u);
  EXPECT_DOUBLE_EQ(p.recall, 0.9);
  EXPECT_DOUBLE_EQ(p.precision, 1.0);
}

TEST(EvalSegmentation, PlanarRegionsOfABox) {
  TriangleSoup s = box_surface({0, 0, 0}, {2, 3, 4});
  EXPECT_EQ(owt::count_planar_regions(s), 6u);
  // The truth solid, triangulated per polygon (vertices not shared between polygons).
  TriangleSoup t = owt::true_building_solid(make_scene().truth.buildings[0]);
  EXPECT_EQ(owt::count_planar_regions(t), 6u);
}

// -------------------------------------------------------------------------------- evaluate

TEST(EvalEvaluate, TruthFolderWrittenByTheTest) {
  TempDir tmp;
  const Scene sc = make_scene();
  write_truth_folder(tmp.path, sc);
  owt::EvalParams ep;
  ep.truth_dir = tmp.path.string();
  ep.distance.samples_per_m2 = 20;

  // The truth's own visible surface -> distance 0, area ratio 1; twice (double-sided) -> 2.
  TriangleSoup visible = sc.terrain_visible;
  owt::append_soup(visible, sc.buildings);
  EXPECT_NEAR(owt::load_true_visible_surface(ep.truth_dir).area(), 96 + 4 * 6 + 4, 1e-9);
  write_obj_text(tmp.path / "same.obj", visible);
  nlohmann::json j = owt::evaluate((tmp.path / "same.obj").string(), ep);
  EXPECT_EQ(j["what"], "remesh");
  EXPECT_NEAR(j["distance"]["both"]["max"].get<double>(), 0.0, 1e-9);
  EXPECT_NEAR(j["area"]["ratio"].get<double>(), 1.0, 1e-9);

  TriangleSoup twice = visible, back = visible;
  for (auto& t : back.triangles) std::swap(t[1], t[2]);
  for (auto& p : back.positions) p.z -= 0.002;
  owt::append_soup(twice, back);
  // Faces outside the domain are cropped first: they change neither the area nor the distance.
  add_grid(twice, 20, 20, 30, 30, 50, 1, 1);
  write_obj_text(tmp.path / "double.obj", twice);
  j = owt::evaluate((tmp.path / "double.obj").string(), ep);
  EXPECT_NEAR(j["area"]["ratio"].get<double>(), 2.0, 1e-9);
  EXPECT_EQ(j["faces_outside_domain"].get<int>(), 2);
  EXPECT_LE(j["distance"]["both"]["max"].get<double>(), 0.002 + 1e-9);

  // Segmented PLY: the labelled mesh of the ground-IoU test.
  TriangleSoup r;
  std::vector<int> label, segment;
  for (int i = 0; i < 10; ++i)
    for (int jj = 0; jj < 10; ++jj) {
      const bool roof = i >= 4 && i < 6 && jj >= 4 && jj < 6;
      add_grid(r, i, jj, i + 1, jj + 1, roof ? 3.0 : 0.0, 1, 1);
      const int l = (i == 4 && jj == 4) ? 0 : (i == 0 && jj == 0) ? 1 : roof ? 1 : 0;
      label.insert(label.end(), 2, l);
      segment.insert(segment.end(), 2, roof ? 0 : -1);
    }
  write_ply_ascii(tmp.path / "segmented.ply", r, label, segment);
  j = owt::evaluate((tmp.path / "segmented.ply").string(), ep);
  EXPECT_EQ(j["what"], "segment");
  EXPECT_NEAR(j["ground_segmentation"]["iou_building"].get<double>(), 0.6, 1e-12);
  EXPECT_NEAR(j["ground_segmentation"]["building_accuracy"].get<double>(), 98.0 / 100.0, 1e-12);
  EXPECT_EQ(j["plane_segmentation"]["matched_faces"].get<int>(), 1);  // the roof
  EXPECT_EQ(j["plane_segmentation"]["true_faces"].get<int>(), 5);
  EXPECT_NEAR(j["area"]["ratio"].get<double>(), 100.0 / 124.0, 1e-9);  // no walls in the result

  // LoD folder: the true solid as model.obj -> 0 distance and 6 polygons.
  fs::create_directories(tmp.path / "run" / "buildings" / "0");
  write_obj_text(tmp.path / "run" / "buildings" / "0" / "model.obj", owt::true_building_solid(sc.truth.buildings[0]));
  // A broken model (face index out of range) is reported and does not stop the others.
  fs::create_directories(tmp.path / "run" / "buildings" / "1");
  std::ofstream(tmp.path / "run" / "buildings" / "1" / "model.obj") << "v 0 0 0\nf 1 2 3\n";
  j = owt::evaluate((tmp.path / "run").string(), ep);
  EXPECT_EQ(j["what"], "lod");
  ASSERT_EQ(j["buildings"].size(), 2u);
  EXPECT_EQ(j["evaluated"], 1);
  EXPECT_TRUE(j["buildings"][1].contains("error"));
  EXPECT_EQ(j["buildings"][0]["truth_id"], 7);
  EXPECT_EQ(j["buildings"][0]["polygons"], 6);
  EXPECT_EQ(j["buildings"][0]["true_polygons"], 6);
  EXPECT_NEAR(j["buildings"][0]["hausdorff"].get<double>(), 0.0, 1e-9);
  EXPECT_TRUE(j["truth_buildings_without_model"].empty());

  // Errors.
  ep.what = "bogus";
  EXPECT_THROW(owt::evaluate((tmp.path / "same.obj").string(), ep), owt::UsageError);
  ep.what = "lod";
  EXPECT_THROW(owt::evaluate((tmp.path / "same.obj").string(), ep), owt::UsageError);
  ep.what = "segment";
  EXPECT_THROW(owt::evaluate((tmp.path / "same.obj").string(), ep), owt::InputError);
  ep.what = "auto";
  EXPECT_THROW(owt::evaluate((tmp.path / "missing.obj").string(), ep), owt::InputError);
  ep.truth_dir = (tmp.path / "run").string();
  EXPECT_THROW(owt::evaluate((tmp.path / "same.obj").string(), ep), owt::InputError);
  std::ofstream(tmp.path / "bad.json") << R"({"format": "something-else/2"})";
  ep.truth_dir = (tmp.path / "bad.json").string();
  EXPECT_THROW(owt::read_truth(ep.truth_dir), owt::InputError);
  std::ofstream(tmp.path / "garbage.json") << "{ not json";
  EXPECT_THROW(owt::read_truth((tmp.path / "garbage.json").string()), owt::InputError);
}

TEST(EvalEvaluate, SharedSyntheticInset) {
  const fs::path dir = fs::path(OWT_SHARED_DATA_DIR) / "synthetic-inset-42";
  if (!fs::exists(dir / "truth" / "truth.json")) GTEST_SKIP() << "no " << dir;
  const owt::Truth truth = owt::read_truth(dir.string());
  ASSERT_EQ(truth.buildings.size(), 2u);
  ASSERT_TRUE(truth.has_domain);
  // The L-shaped roof of building 2 is non-convex: its triangulation must keep its area.
  for (const auto& b : truth.buildings)
    for (const auto& f : b.faces) {
      TriangleSoup s;
      owt::triangulate_polygon(f.polygon, s);
      EXPECT_NEAR(s.area(), f.area, 1e-6 * f.area) << "building " << b.id << " face " << f.id;
    }
  owt::EvalParams ep;
  ep.truth_dir = dir.string();
  ep.distance.samples_per_m2 = 2;
  owt::IngestParams ip;
  ip.check_textures = false;
  const TriangleSoup visible = owt::load_true_terrain(truth);
  const owt::SymmetricDistance self = owt::symmetric_distance(visible, visible, ep.distance);
  EXPECT_LT(self.both.max, 1e-9);
  // bare_earth.obj: 1 m grid with 3 cm vertex noise against the exact whole terrain. Between
  // noisy vertices the noise averages (RMS about 3 cm / sqrt(2) for independent vertex noise).
  const TriangleSoup whole = owt::read_input((dir / "truth" / "terrain.obj").string(), ip).soup;
  const TriangleSoup bare = owt::read_input((dir / "bare_earth.obj").string(), ip).soup;
  const owt::SymmetricDistance d = owt::symmetric_distance(bare, whole, ep.distance);
  RecordProperty("bare_vs_terrain_rms_mm", static_cast<int>(std::lround(d.both.rms * 1000)));
  RecordProperty("bare_vs_terrain_max_mm", static_cast<int>(std::lround(d.both.max * 1000)));
  // Measured 21 mm (3 cm / sqrt(2) = 21.2 mm); nearest distances can only be below vertical ones.
  EXPECT_GT(d.both.rms, 0.015);
  EXPECT_LT(d.both.rms, 0.027);
  EXPECT_LT(d.both.max, 0.2);
  // Against the true visible surface the bare earth misses walls and roofs and runs under the
  // buildings (the centre of building 1 is about 6 m from its walls).
  const nlohmann::json j = owt::evaluate((dir / "bare_earth.obj").string(), ep);
  EXPECT_GT(j["distance"]["result_to_truth"]["max"].get<double>(), 3.0);
  EXPECT_GT(j["distance"]["truth_to_result"]["max"].get<double>(), 3.0);
  const double ratio = j["area"]["ratio"].get<double>();
  EXPECT_GT(ratio, 0.85);
  EXPECT_LT(ratio, 1.0);
}

namespace {

/// owt-brick on the wall y = 0 (u = +x, v = +z), 8 m x 4 m: blocks 0.5 x 0.25 m, 3 cm joints,
/// one row of windows.
nlohmann::json wall_colour() {
  return {{"fn", "owt-brick"},
          {"params",
           {{"seed", 5}, {"color", {0.62, 0.3, 0.22}}, {"origin", {0, 0, 0}}, {"u", {1, 0, 0}}, {"v", {0, 0, 1}},
            {"mortar", {0.69, 0.49, 0.43}}, {"block_w", 0.5}, {"block_h", 0.25}, {"joint", 0.03}, {"floor_h", 3.0},
            {"sill", 0.9}, {"win_w", 1.2}, {"win_h", 1.4}, {"win_pitch", 2.8}, {"win_off", 1.0}, {"top", 4.0},
            {"length", 8.0}}}};
}

/// The wall quad at y = `y`, UV = (x / 8, z / 4), one textured material.
TriangleSoup textured_wall(double y) {
  TriangleSoup s;
  add_quad(s, {0, y, 0}, {8, y, 0}, {8, y, 4}, {0, y, 4});
  s.corner_uvs = {{0, 0}, {1, 0}, {1, 1}, {0, 0}, {1, 1}, {0, 1}};
  owt::Material m;
  m.name = "atlas";
  m.texture_path = "in-memory";
  s.materials.push_back(m);
  s.face_material.assign(2, 0);
  return s;
}

/// 1 cm atlas of the wall, each texel the true colour at its centre shifted by `shift` metres
/// along the wall (0 = exact).
owt::Image wall_atlas(const owt::ColourFunction& fn, double shift) {
  owt::Image img;
  img.width = 800;
  img.height = 400;
  img.channels = 3;
  img.pixels.resize(std::size_t(img.width) * img.height * 3);
  for (int py = 0; py < img.height; ++py)
    for (int px = 0; px < img.width; ++px) {
      // sample_texture: texel (px, py) has its centre at u = (px + .5) / W, v = 1 - (py + .5) / H
      const Vec3 p{(px + 0.5) * 0.01 + shift, 0, 4.0 * (1 - (py + 0.5) / img.height)};
      const auto c = fn(p);
      for (int k = 0; k < 3; ++k) img.at(px, py)[k] = uint8_t(std::lround(std::clamp(c[k], 0.f, 1.f) * 255));
    }
  return img;
}

owt::ColouredSurface coloured_wall(const nlohmann::json& colour) {
  owt::ColouredSurface cs;
  add_quad(cs.soup, {0, 0, 0}, {8, 0, 0}, {8, 0, 4}, {0, 0, 4});
  cs.fns.push_back(owt::synth_colour_function(colour));
  cs.fn_class.push_back("wall");
  cs.face_fn.assign(2, 0);
  return cs;
}

}  // namespace

TEST(EvalTexture, ExactAtlasScoresHighShiftedAtlasLow) {
  const owt::ColouredSurface truth = coloured_wall(wall_colour());
  const TriangleSoup mesh = textured_wall(0.01);  // 1 cm in front of the true wall
  owt::TextureEvalParams tp;
  tp.samples_per_m2 = 1000;
  const auto exact = owt::texture_quality(mesh, {wall_atlas(truth.fns[0], 0)}, truth, tp);
  const auto shifted = owt::texture_quality(mesh, {wall_atlas(truth.fns[0], 0.1)}, truth, tp);
  std::printf("wall texture: exact 1 cm atlas %.1f dB (MAE %.2f), shifted 10 cm %.1f dB\n", exact.all.psnr,
              exact.all.mae, shifted.all.psnr);
  EXPECT_EQ(exact.all.samples, 32000u);
  EXPECT_EQ(exact.all.scored, exact.all.samples);
  EXPECT_DOUBLE_EQ(exact.all.coverage, 1.0);
  EXPECT_GE(exact.all.psnr, 30.0);  // only the bilinear rounding of 3 cm joints at 1 cm texels
  EXPECT_LT(shifted.all.psnr, exact.all.psnr - 8.0);
  EXPECT_LT(shifted.all.psnr, 25.0);
  ASSERT_EQ(exact.classes.size(), 1u);
  EXPECT_EQ(exact.classes[0].first, "wall");
  // Deterministic for a seed, whatever the thread count.
  tp.threads = 1;
  const auto again = owt::texture_quality(mesh, {wall_atlas(truth.fns[0], 0)}, truth, tp);
  EXPECT_DOUBLE_EQ(again.all.psnr, exact.all.psnr);
}

TEST(EvalTexture, PlainColourCoverageAndFarSamples) {
  const nlohmann::json plain = {{"fn", "owt-plain"}, {"params", {{"color", {0.2, 0.4, 0.6}}}}};
  const owt::ColouredSurface truth = coloured_wall(plain);
  TriangleSoup mesh = textured_wall(0.0);
  owt::Image img = wall_atlas(truth.fns[0], 0);
  owt::TextureEvalParams tp;
  tp.samples_per_m2 = 500;
  auto q = owt::texture_quality(mesh, {img}, truth, tp);
  EXPECT_GE(q.all.psnr, 50.0);  // 8-bit rounding only
  EXPECT_LT(q.all.mae, 0.5);
  // Left half of the atlas black (background: the bake found no source there).
  for (int py = 0; py < img.height; ++py)
    for (int px = 0; px < img.width / 2; ++px) img.at(px, py)[0] = img.at(px, py)[1] = img.at(px, py)[2] = 0;
  q = owt::texture_quality(mesh, {img}, truth, tp);
  EXPECT_NEAR(q.all.coverage, 0.5, 0.02);
  EXPECT_GE(q.all.psnr, 30.0);  // the covered half is still right (but for the bilinear seam)
  // A floater 2 m in front of the wall (same area) is not scored.
  TriangleSoup more = textured_wall(0.0);
  TriangleSoup floater = textured_wall(2.0);
  owt::append_soup(more, floater);
  more.face_material.assign(4, 0);
  more.face_material[0] = more.face_material[1] = 0;
  q = owt::texture_quality(more, {wall_atlas(truth.fns[0], 0)}, truth, tp);
  EXPECT_EQ(q.all.samples, 32000u);
  EXPECT_NEAR(double(q.all.scored), 16000.0, 10.0);
  EXPECT_GE(q.all.psnr, 50.0);
  tp.max_distance = 1e9;
  q = owt::texture_quality(more, {wall_atlas(truth.fns[0], 0)}, truth, tp);
  EXPECT_EQ(q.all.scored, 32000u);
  tp.max_distance = 0;
  EXPECT_THROW(owt::texture_quality(more, {img}, truth, tp), owt::UsageError);
}

TEST(EvalTexture, UnknownColourFunctionIsNotMeasurable) {
  owt::TrueBuilding b;
  b.id = 3;
  owt::TrueFace f;
  f.id = 0;
  f.type = "wall";
  f.polygon = {{0, 0, 0}, {8, 0, 0}, {8, 0, 4}, {0, 0, 4}};
  f.color = {{"fn", "wall"}, {"params", {{"block_w", 0.54}}}};
  b.faces.push_back(f);
  try {
    owt::true_coloured_building(b);
    FAIL() << "expected UsageError";
  } catch (const owt::UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("'wall'"), std::string::npos) << e.what();
  }
  b.faces[0].color = nullptr;
  EXPECT_THROW(owt::true_coloured_building(b), owt::UsageError);
  b.faces[0].color = wall_colour();
  EXPECT_EQ(owt::true_coloured_building(b).soup.num_faces(), 2u);
}

TEST(EvalTexture, SynthTileAgainstItsTruth) {
  // A production tile of owtbuild synth is a textured mesh of its own truth: measurable, fully
  // covered, and as good as its 2.5 cm JPEG atlas allows. The shared inset's truth uses another
  // generator's colour functions: not measurable, with the reason.
  TempDir tmp;
  owt::SynthParams sp;
  sp.seed = 1;
  sp.preset = "tiny";
  owt::write_synth_inset((tmp.path / "tiny").string(), sp);
  const fs::path tile = tmp.path / "tiny/production/Data/Tile_+000_+000/Tile_+000_+000.obj";
  ASSERT_TRUE(fs::exists(tile));
  owt::EvalParams ep;
  ep.truth_dir = (tmp.path / "tiny").string();
  ep.distance.samples_per_m2 = 20;
  ep.what = "texture";
  nlohmann::json j = owt::evaluate(tile.string(), ep);
  ASSERT_TRUE(j["texture"]["measurable"].get<bool>()) << j["texture"].dump();
  const auto& t = j["texture"];
  std::printf("synth tile texture: %.1f dB, coverage %.4f (%s)\n", t["psnr_db"].get<double>(),
              t["coverage"].get<double>(), t["classes"].dump().c_str());
  EXPECT_GE(t["coverage"].get<double>(), 0.99);
  EXPECT_GE(t["psnr_db"].get<double>(), 27.0);
  EXPECT_TRUE(t["classes"].contains("ground"));
  EXPECT_TRUE(t["classes"].contains("wall"));
  EXPECT_GT(t["scored"].get<double>(), 0.97 * t["samples"].get<double>());  // floaters are not scored
  EXPECT_EQ(j["what"], "texture");
  // `auto` on a textured mesh file and on a folder holding textured.obj: texture measured too.
  ep.what = "auto";
  j = owt::evaluate(tile.string(), ep);
  EXPECT_TRUE(j["texture"]["measurable"].get<bool>());
  fs::create_directories(tmp.path / "run");
  for (const auto& e : fs::directory_iterator(tile.parent_path()))
    fs::copy_file(e.path(), tmp.path / "run" / (e.path().extension() == ".obj" ? fs::path("textured.obj") : e.path().filename()));
  j = owt::evaluate((tmp.path / "run").string(), ep);
  EXPECT_EQ(j["what"], "texture");
  EXPECT_TRUE(j["texture"]["measurable"].get<bool>());

  const fs::path shared = fs::path(OWT_SHARED_DATA_DIR) / "synthetic-inset-42";
  if (!fs::exists(shared / "truth" / "truth.json")) return;
  ep.truth_dir = shared.string();
  ep.what = "texture";
  j = owt::evaluate((shared / "production/Data/Tile_+001_+001/Tile_+001_+001.obj").string(), ep);
  EXPECT_FALSE(j["texture"]["measurable"].get<bool>());
  EXPECT_NE(j["texture"]["reason"].get<std::string>().find("does not know"), std::string::npos) << j["texture"].dump();
  EXPECT_FALSE(j["warnings"].empty());
}
