// Benchmarks of the texture quality measure (src/eval/texture.cpp, Google Benchmark).
//  BM_TextureQualitySynthTile/<samples per m²>/<threads>: texture PSNR of one production tile of
//    `owtbuild synth --preset easy --seed 3` (its own 2.5 cm JPEG atlas) against the synth truth:
//    AABB tree over the coloured true visible surface, nearest point + colour function per
//    sample, bilinear atlas lookup. Counters: psnr_db, coverage, samples, samples_per_s. The
//    tile and truth are generated once into a temporary folder (not timed).
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/synth.hpp>
#include <owt/texture.hpp>

#include <benchmark/benchmark.h>

#include <filesystem>
#include <string>
#include <unistd.h>

namespace {

struct Inset {
  std::filesystem::path dir;
  Inset() {
    dir = std::filesystem::temp_directory_path() / ("owt_bench_quality_" + std::to_string(::getpid()));
    owt::SynthParams p;
    p.seed = 3;
    p.preset = "easy";
    owt::write_synth_inset(dir.string(), p);
  }
  ~Inset() {
    std::error_code ec;
    std::filesystem::remove_all(dir, ec);
  }
};

void BM_TextureQualitySynthTile(benchmark::State& state) {
  static Inset inset;
  const std::string tile = (inset.dir / "production/Data/Tile_+001_+001/Tile_+001_+001.obj").string();
  const owt::TriangleSoup mesh = owt::read_input(tile).soup;
  const std::vector<owt::Image> textures = owt::load_textures(mesh);
  const owt::Truth truth = owt::read_truth(inset.dir.string());
  const owt::ColouredSurface coloured = owt::true_coloured_surface(truth);
  owt::TextureEvalParams tp;
  tp.samples_per_m2 = static_cast<double>(state.range(0));
  tp.threads = static_cast<int>(state.range(1));
  owt::TextureQuality q;
  for (auto _ : state) {
    q = owt::texture_quality(mesh, textures, coloured, tp);
    benchmark::DoNotOptimize(q);
  }
  state.counters["psnr_db"] = q.all.psnr;
  state.counters["coverage"] = q.all.coverage;
  state.counters["samples"] = static_cast<double>(q.all.samples);
  state.counters["samples_per_s"] =
      benchmark::Counter(static_cast<double>(q.all.samples), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_TextureQualitySynthTile)->Args({50, 1})->Args({50, 2})->Args({200, 2})->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
