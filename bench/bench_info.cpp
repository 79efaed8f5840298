/// Benchmark of `owtbuild info` (owt::inspect) on a generated ~1M-face soup: a 700 x 700 noisy
/// height grid cut into 3 x 3 tiles that overlap by 8 cells, each tile with its own unwelded,
/// independently jittered vertices and its own diagonal pattern (so the overlap bands are full
/// of near-coincident, crossing triangles, as in a real tiled photogrammetry production).
/// Topology, self-intersections and the whole inspect() are timed separately at 1 and 2 threads;
/// the soup is generated once, outside the timed loops. Counter "faces/s" = faces per second.
///   bench_info --benchmark_filter='Inspect/2'
#include <owt/diagnose.hpp>

#include <benchmark/benchmark.h>

#include "../tests/scenes.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

namespace {

/// 5 cm cells: a 35 m x 35 m inset.
owt::TriangleSoup tiled_terrain(int cells, int tiles, int overlap, uint64_t seed) {
  return owt_test::tiled_terrain(cells, tiles, overlap, seed, 0.05, 0.3, 0.01,
                                 [](double x, double y) { return 2.0 * std::sin(0.3 * x) * std::cos(0.2 * y); });
}

const owt::TriangleSoup& soup() {
  static const owt::TriangleSoup s = [] {
    owt::TriangleSoup t = tiled_terrain(700, 3, 8, 42);
    std::fprintf(stderr, "bench_info: tiled terrain soup with %zu faces, %zu vertices\n", t.num_faces(),
                 t.num_vertices());
    return t;
  }();
  return s;
}

void set_rate(benchmark::State& state) {
  state.counters["faces/s"] =
      benchmark::Counter(static_cast<double>(soup().num_faces()) * state.iterations(), benchmark::Counter::kIsRate);
}

void BM_Topology(benchmark::State& state) {
  const auto& s = soup();
  owt::InspectParams p;
  p.threads = static_cast<int>(state.range(0));
  p.self_intersections = false;
  for (auto _ : state) benchmark::DoNotOptimize(owt::inspect(s, p));
  set_rate(state);
}

void BM_SelfIntersections(benchmark::State& state) {
  const auto& s = soup();
  std::size_t pairs = 0;
  for (auto _ : state) benchmark::DoNotOptimize(pairs = owt::count_self_intersecting_pairs(s, static_cast<int>(state.range(0))));
  set_rate(state);
  state.counters["pairs"] = static_cast<double>(pairs);
}

void BM_Inspect(benchmark::State& state) {
  const auto& s = soup();
  owt::InspectParams p;
  p.threads = static_cast<int>(state.range(0));
  owt::MeshDiagnostics d;
  for (auto _ : state) benchmark::DoNotOptimize(d = owt::inspect(s, p));
  set_rate(state);
  state.counters["pairs"] = static_cast<double>(d.self_intersecting_pairs);
  state.counters["s_topology"] = d.seconds_topology;
  state.counters["s_selfint"] = d.seconds_self_intersections;
}

BENCHMARK(BM_Topology)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_SelfIntersections)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();
BENCHMARK(BM_Inspect)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime()->MeasureProcessCPUTime();

}  // namespace

BENCHMARK_MAIN();
