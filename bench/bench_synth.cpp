// Benchmarks of the synthetic inset generator: whole tiny inset (files included) and the
// triangulation of one easy / bench tile (no texture, no files).
#include <benchmark/benchmark.h>

#include <owt/synth.hpp>

#include "../src/synth/synth_internal.hpp"

#include <filesystem>
#include <unistd.h>

static void BM_SynthTinyInset(benchmark::State& state) {
  namespace fs = std::filesystem;
  fs::path dir = fs::temp_directory_path() / ("owt_bench_synth_" + std::to_string(::getpid()));
  owt::SynthParams p;
  p.preset = "tiny";
  for (auto _ : state) {
    fs::remove_all(dir);
    auto s = owt::write_synth_inset(dir.string(), p);
    benchmark::DoNotOptimize(s.faces);
  }
  fs::remove_all(dir);
}
BENCHMARK(BM_SynthTinyInset)->Unit(benchmark::kMillisecond);

static void BM_SynthBuildTile(benchmark::State& state, const char* preset) {
  auto sc = owt::synth::make_scene(1, owt::synth::get_preset(preset));
  std::size_t faces = 0;
  for (auto _ : state) {
    auto tm = owt::synth::build_tile(sc, 1, 1);
    faces = tm.tris.size();
    benchmark::DoNotOptimize(faces);
  }
  state.counters["faces"] = double(faces);
}
BENCHMARK_CAPTURE(BM_SynthBuildTile, easy, "easy")->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SynthBuildTile, bench, "bench")->Unit(benchmark::kMillisecond);

static void BM_SynthTextureTile(benchmark::State& state) {
  auto sc = owt::synth::make_scene(1, owt::synth::get_preset("easy"));
  auto tm = owt::synth::build_tile(sc, 1, 1);
  for (auto _ : state) {
    auto tt = owt::synth::texture_tile(sc, tm);
    benchmark::DoNotOptimize(tt.atlas.pixels.data());
  }
}
BENCHMARK(BM_SynthTextureTile)->Unit(benchmark::kMillisecond);
BENCHMARK_MAIN();
