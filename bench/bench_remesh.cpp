// Benchmarks of the remesh stage (Google Benchmark).
//  BM_Remesh/<voxel mm>/<threads>: a generated ~1M-face noisy soup (two overlapping, independently
//    triangulated tiles of a rolling terrain with box buildings, 2% flipped faces).
//  BM_RemeshInset42/<method>: the independent synthetic inset (shared data), plane_vote (0) vs
//    winding_number (1), with counters: symmetric distance to the true visible surface (RMS,
//    p95 in metres), output area / true visible area, components dropped.
#include <owt/diagnose.hpp>
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/remesh.hpp>
#include <owt/report.hpp>

#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <random>

namespace {

owt::TriangleSoup grid_tile(double x0, double y0, double x1, double y1, double step, uint32_t seed) {
  owt::TriangleSoup s;
  std::mt19937 rng(seed);
  std::normal_distribution<double> nd(0.0, 0.012);
  auto z = [](double x, double y) {
    double g = 0.8 * std::sin(0.05 * x) + 0.6 * std::cos(0.07 * y);
    // box buildings on a 20 m lattice
    double fx = std::fmod(x + 1000, 20.0), fy = std::fmod(y + 1000, 20.0);
    if (fx > 6 && fx < 14 && fy > 5 && fy < 15) g += 6.0;
    return g;
  };
  int nx = int((x1 - x0) / step), ny = int((y1 - y0) / step);
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      double x = x0 + i * step, y = y0 + j * step;
      s.positions.push_back({x, y, z(x, y) + nd(rng)});
    }
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      uint32_t a = j * (nx + 1) + i, b = a + 1, c = a + nx + 1, d = c + 1;
      owt::Tri t1{a, b, d}, t2{a, d, c};
      if (rng() % 100 < 2) std::swap(t1[1], t1[2]);
      if (rng() % 100 < 2) std::swap(t2[1], t2[2]);
      s.triangles.push_back(t1);
      s.triangles.push_back(t2);
    }
  return s;
}

const owt::TriangleSoup& bench_soup() {
  static owt::TriangleSoup s = [] {
    owt::TriangleSoup a = grid_tile(0, 0, 36, 70, 0.1, 1);
    owt::TriangleSoup b = grid_tile(35, 0, 70, 70, 0.1, 2);
    uint32_t o = uint32_t(a.positions.size());
    a.positions.insert(a.positions.end(), b.positions.begin(), b.positions.end());
    for (auto t : b.triangles) a.triangles.push_back({t[0] + o, t[1] + o, t[2] + o});
    return a;
  }();
  return s;
}

void BM_Remesh(benchmark::State& state) {
  const owt::TriangleSoup& s = bench_soup();
  owt::RemeshParams p;
  p.voxel_size = state.range(0) / 1000.0;
  p.threads = int(state.range(1));
  owt::RemeshResult r;
  for (auto _ : state) r = owt::remesh(s, p);
  state.counters["in_faces"] = double(s.triangles.size());
  state.counters["out_faces"] = double(r.faces);
  state.counters["band_voxels"] = double(r.band_voxels);
  state.counters["t_band"] = r.seconds_band;
  state.counters["t_sign"] = r.seconds_sign;
  state.counters["t_mc"] = r.seconds_mc;
  state.counters["t_cleanup"] = r.seconds_cleanup;
  state.counters["est_MiB"] = r.estimated_memory_bytes / 1048576.0;
  state.counters["peak_rss_MiB"] = owt::peak_rss_mb();
}
BENCHMARK(BM_Remesh)->Args({100, 1})->Args({100, 2})->Args({50, 1})->Args({50, 2})
    ->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

void BM_RemeshInset42(benchmark::State& state) {
  // The shared data folder: $OWT_SHARED_DATA_DIR, else <repo>/../shared/data.
  const char* env = std::getenv("OWT_SHARED_DATA_DIR");
  std::string src = __FILE__;
  std::string root = env ? env : src.substr(0, src.rfind("/bench/")) + "/../shared/data";
  const std::string dir = root + "/synthetic-inset-42";
  if (!std::filesystem::exists(dir + "/production")) {
    state.SkipWithError(("no " + dir).c_str());
    return;
  }
  static owt::TriangleSoup soup = owt::read_input(dir + "/production").soup;
  static owt::TriangleSoup truth = owt::load_true_visible_surface(dir + "/truth");
  owt::RemeshParams p;
  p.sign = state.range(0) == 0 ? owt::SignMethod::plane_vote : owt::SignMethod::winding_number;
  owt::RemeshResult r;
  for (auto _ : state) r = owt::remesh(soup, p);
  owt::TriangleSoup out = owt::soup_from_mesh(r.mesh);
  owt::SymmetricDistance d = owt::symmetric_distance(out, truth);
  state.counters["rms_m"] = d.both.rms;
  state.counters["p95_m"] = d.both.p95;
  state.counters["out_to_truth_p95"] = d.a_to_b.p95;
  state.counters["truth_to_out_p95"] = d.b_to_a.p95;
  state.counters["area_ratio"] = out.area() / truth.area();
  state.counters["components_dropped"] = double(r.components_dropped);
  state.counters["faces"] = double(r.faces);
  state.counters["t_sign"] = r.seconds_sign;
  // Self-intersections on the central 50 x 50 m (tile seams and buildings) of the output.
  owt::Box3 b = out.bbox();
  owt::Vec3 c = (b.min + b.max) * 0.5;
  owt::crop_xy(out, c.x - 25, c.y - 25, c.x + 25, c.y + 25);
  state.counters["crop_faces"] = double(out.triangles.size());
  state.counters["crop_self_intersections"] = double(owt::count_self_intersecting_pairs(out, 0));
}
BENCHMARK(BM_RemeshInset42)->Arg(0)->Arg(1)->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
