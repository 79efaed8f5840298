// Benchmarks of the eval module (Google Benchmark).
//  BM_SymmetricDistanceInset42/<samples per m²>/<threads>: the shared synthetic inset's bare earth
//    (28.8k faces) against its true visible surface (terrain_visible + walls + roofs, 112k faces):
//    area-uniform sampling of both surfaces, AABB trees, nearest distances. Counters: samples,
//    RMS (m) of both directions.
//  BM_SampleSurface/<samples>: area-uniform sampling of a 200k-face grid.
#include <owt/eval.hpp>
#include <owt/io.hpp>

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>
#include <string>

namespace {

std::string shared_data_dir() {
  // The shared data folder: $OWT_SHARED_DATA_DIR, else <repo>/../shared/data.
  const char* env = std::getenv("OWT_SHARED_DATA_DIR");
  const std::string src = __FILE__;
  return env ? env : src.substr(0, src.rfind("/bench/")) + "/../shared/data";
}

void BM_SymmetricDistanceInset42(benchmark::State& state) {
  const std::string dir = shared_data_dir() + "/synthetic-inset-42";
  if (!std::filesystem::exists(dir + "/truth/truth.json")) {
    state.SkipWithError("synthetic-inset-42 not found");
    return;
  }
  owt::IngestParams ip;
  ip.check_textures = false;
  const owt::TriangleSoup bare = owt::read_input(dir + "/bare_earth.obj", ip).soup;
  const owt::TriangleSoup truth = owt::load_true_visible_surface(dir);
  owt::DistanceParams p;
  p.samples_per_m2 = static_cast<double>(state.range(0));
  p.threads = static_cast<int>(state.range(1));
  owt::SymmetricDistance d;
  for (auto _ : state) {
    d = owt::symmetric_distance(bare, truth, p);
    benchmark::DoNotOptimize(d);
  }
  state.counters["samples"] = static_cast<double>(d.both.samples);
  state.counters["rms_m"] = d.both.rms;
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(d.both.samples), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_SymmetricDistanceInset42)
    ->Args({10, 1})
    ->Args({50, 1})
    ->Args({50, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_SampleSurface(benchmark::State& state) {
  owt::TriangleSoup s;
  const int n = 316;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) s.positions.push_back({double(i), double(j), 0.01 * ((i * 7 + j * 13) % 11)});
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const uint32_t a = j * (n + 1) + i, b = a + 1, c = a + n + 1, d = c + 1;
      s.triangles.push_back({a, b, d});
      s.triangles.push_back({a, d, c});
    }
  for (auto _ : state) benchmark::DoNotOptimize(owt::sample_surface(s, static_cast<std::size_t>(state.range(0)), 1));
  state.SetItemsProcessed(state.iterations() * state.range(0));
}
BENCHMARK(BM_SampleSurface)->Arg(1000000)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

BENCHMARK_MAIN();
