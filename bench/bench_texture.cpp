// Bake throughput (texels/s): a 4096² page baked from a ~1M-face textured source, with 1 and
// 2 threads, Embree single rays (scalar reference path) vs rtcIntersect8 packets.
// Source: a 80 x 80 m wavy height field, 708² cells (1.0M triangles), planar UVs into a
// procedural 2048² texture; destination: the same surface as a 100² grid, one chart filling
// the page at 2 cm texels.
#include <owt/texture.hpp>

#include <benchmark/benchmark.h>

#include <memory>

#include <cmath>
#include <filesystem>

using namespace owt;

namespace {

double height(double x, double y) { return 1.5 * std::sin(x / 7.0) * std::cos(y / 9.0) + 0.3 * std::sin(x / 2.3 + y / 3.1); }

TriangleSoup grid(int n, double size, bool uvs) {
  TriangleSoup s;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      double x = size * i / n, y = size * j / n;
      s.positions.push_back({x, y, height(x, y)});
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      uint32_t a = uint32_t(j * (n + 1) + i), b = a + 1, c = a + uint32_t(n + 1), d = c + 1;
      s.triangles.push_back({a, b, d});
      s.triangles.push_back({a, d, c});
      if (uvs)
        for (uint32_t v : {a, b, d, a, d, c}) {
          int vi = int(v % uint32_t(n + 1)), vj = int(v / uint32_t(n + 1));
          s.corner_uvs.push_back({float(double(vi) / n), float(double(vj) / n)});
        }
    }
  if (uvs) s.face_material.assign(s.num_faces(), 0);
  return s;
}

struct Scene {
  TriangleSoup src, dst;
  std::vector<Image> tex;
  std::vector<std::array<int, 2>> pages;
  Scene() {
    const double size = 80.0;
    src = grid(708, size, true);
    Image im;
    im.width = im.height = 2048;
    im.channels = 3;
    im.pixels.resize(std::size_t(2048) * 2048 * 3);
    for (int y = 0; y < 2048; ++y)
      for (int x = 0; x < 2048; ++x) {
        uint8_t* p = im.at(x, y);
        p[0] = uint8_t(128 + 100 * std::sin(x * 0.05));
        p[1] = uint8_t(128 + 100 * std::cos(y * 0.03));
        p[2] = uint8_t((x ^ y) & 255);
      }
    tex.push_back(im);
    Material m;
    m.name = "src";
    m.texture_data = std::make_shared<const std::string>("in memory");
    src.materials.push_back(m);
    TextureParams p;
    p.page_size = 4096;
    p.crop_pages = false;
    p.max_stretch = 0.5;
    p.chart_angle_deg = 60;
    dst = make_atlas_uvs(grid(100, size, false), p, nullptr, &pages);
  }
};

Scene& scene() {
  static Scene s;
  return s;
}

void BM_Bake(benchmark::State& state) {
  Scene& s = scene();
  TextureParams p;
  p.threads = int(state.range(0));
  p.packets = state.range(1) != 0;
  BakeStats st;
  for (auto _ : state) {
    // A fresh Source per iteration: the bake builds its BVH, as the first bake of a run does.
    state.PauseTiming();
    auto source = std::make_unique<Source>(s.src, s.tex, Georef{}, p.threads);
    state.ResumeTiming();
    auto pages = bake(s.dst, s.pages, *source, p, &st);
    benchmark::DoNotOptimize(pages.data());
  }
  state.counters["texels"] = double(st.texels);
  state.counters["pages"] = double(s.pages.size());
  state.counters["coverage"] = st.coverage();
  state.counters["bvh_s"] = st.seconds_bvh;
  state.counters["dilate_s"] = st.seconds_dilate;
  state.counters["texels_per_s"] = benchmark::Counter(double(st.texels) * state.iterations(), benchmark::Counter::kIsRate);
}

}  // namespace

BENCHMARK(BM_Bake)->ArgNames({"threads", "packets"})->Args({1, 0})->Args({1, 1})->Args({2, 0})->Args({2, 1})
    ->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(2);

BENCHMARK_MAIN();
