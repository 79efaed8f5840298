/// Benchmark of `owtbuild info` (owt::inspect) on a generated ~1M-face soup: a 700 x 700 noisy
/// height grid cut into 3 x 3 tiles that overlap by 8 cells, each tile with its own unwelded,
/// independently jittered vertices and its own diagonal pattern (so the overlap bands are full
/// of near-coincident, crossing triangles, as in a real tiled photogrammetry production).
/// Topology, self-intersections and the whole inspect() are timed separately at 1 and 2 threads;
/// the soup is generated once, outside the timed loops. Counter "faces/s" = faces per second.
///   bench_info --benchmark_filter='Inspect/2'
#include <owt/diagnose.hpp>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>

namespace {

uint64_t splitmix(uint64_t& x) {
  uint64_t z = (x += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}
double uniform(uint64_t& x) { return (splitmix(x) >> 11) * (1.0 / 9007199254740992.0); }

owt::TriangleSoup tiled_terrain(int cells, int tiles, int overlap, uint64_t seed) {
  owt::TriangleSoup s;
  const int per = cells / tiles;
  for (int ty = 0; ty < tiles; ++ty)
    for (int tx = 0; tx < tiles; ++tx) {
      const int i0 = std::max(0, tx * per - overlap), i1 = std::min(cells, (tx + 1) * per + overlap);
      const int j0 = std::max(0, ty * per - overlap), j1 = std::min(cells, (ty + 1) * per + overlap);
      uint64_t rng = seed * 1000003ULL + static_cast<uint64_t>(ty * tiles + tx);
      const uint32_t base = static_cast<uint32_t>(s.positions.size());
      const int w = i1 - i0 + 1;
      const double h = 0.05;  // 5 cm cells: a 35 m x 35 m inset
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          const double x = h * (i + 0.3 * (uniform(rng) - 0.5)), y = h * (j + 0.3 * (uniform(rng) - 0.5));
          const double z = 2.0 * std::sin(0.3 * x) * std::cos(0.2 * y) + 0.01 * (uniform(rng) - 0.5);
          s.positions.push_back({x, y, z});
        }
      const int pattern = (ty * tiles + tx) % 3;
      for (int j = j0; j < j1; ++j)
        for (int i = i0; i < i1; ++i) {
          const uint32_t a = base + (j - j0) * w + (i - i0), b = a + 1, c = a + w + 1, d = a + w;
          const bool diag = pattern == 0 ? true : pattern == 1 ? false : (splitmix(rng) & 1);
          if (diag) {
            s.triangles.push_back({a, b, c});
            s.triangles.push_back({a, c, d});
          } else {
            s.triangles.push_back({a, b, d});
            s.triangles.push_back({b, c, d});
          }
        }
    }
  return s;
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
