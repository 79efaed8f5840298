// Ingest benchmark: OBJ parse throughput (MB/s per core, in memory) and whole-production ingest
// with 1 and 2 threads. Input: $OWT_BENCH_INSET (an inset folder with production/), else the
// `bench` synth preset (seed 7) generated once into /tmp/owt-bench-inset-7.
#include <owt/io.hpp>
#include <owt/synth.hpp>

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <filesystem>

namespace fs = std::filesystem;

namespace {

std::string bench_inset() {
  if (const char* e = std::getenv("OWT_BENCH_INSET")) return e;
  static const std::string dir = "/tmp/owt-bench-inset-7";
  if (!fs::exists(fs::path(dir) / "production/metadata.xml")) {
    owt::SynthParams p;
    p.seed = 7;
    p.preset = "bench";
    owt::write_synth_inset(dir, p);
  }
  return dir;
}

std::vector<std::string> tile_files(const std::string& production) {
  std::vector<std::string> files;
  for (auto& e : fs::recursive_directory_iterator(fs::path(production) / "Data"))
    if (e.path().extension() == ".obj") files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

void BM_ParseObjInMemory(benchmark::State& state) {
  const std::string production = bench_inset() + "/production";
  std::vector<std::pair<std::string, std::string>> texts;
  std::size_t bytes = 0, faces = 0;
  for (const std::string& f : tile_files(production)) {
    texts.emplace_back(f, owt::read_file_bytes(f));
    bytes += texts.back().second.size();
  }
  owt::ObjParseOptions opt;
  opt.root_dir = production;
  opt.check_textures = false;
  for (auto _ : state) {
    faces = 0;
    for (auto& [name, text] : texts) {
      std::string dir = fs::path(name).parent_path().string();
      owt::TriangleSoup s = owt::parse_obj(text, name, dir, nullptr, opt);
      faces += s.num_faces();
      benchmark::DoNotOptimize(s.positions.data());
    }
  }
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(bytes));
  state.counters["faces"] = double(faces);
  state.counters["MB"] = double(bytes) / 1e6;
}

void BM_ReadProduction(benchmark::State& state) {
  const std::string production = bench_inset() + "/production";
  std::size_t bytes = 0;
  for (const std::string& f : tile_files(production)) bytes += fs::file_size(f);
  owt::IngestParams p;
  p.threads = int(state.range(0));
  std::size_t faces = 0;
  for (auto _ : state) {
    owt::Ingested in = owt::read_production(production, p);
    faces = in.soup.num_faces();
    benchmark::DoNotOptimize(in.soup.positions.data());
  }
  state.SetBytesProcessed(int64_t(state.iterations()) * int64_t(bytes));
  state.counters["faces"] = double(faces);
  state.counters["threads"] = double(p.threads);
}

}  // namespace

BENCHMARK(BM_ParseObjInMemory)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ReadProduction)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->MinTime(2.0)->UseRealTime();
BENCHMARK_MAIN();
