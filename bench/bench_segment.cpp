// Benchmark of the segment stage on a remeshed synthetic inset.
//
// Input: OWT_SEGMENT_MESH = a remeshed PLY (e.g. `owtbuild remesh <inset>/production -o m.ply
// --voxel 0.1`) and OWT_SEGMENT_TRUTH = the inset folder (bare_earth.obj + truth/). Without them,
// the inset /work/shared/data/synthetic-inset-42 is remeshed once at OWT_SEGMENT_VOXEL (0.2 m).
// Reported per refinement method: whole-stage time, max-flow time, and the quality counters
// (ground / building IoU, plane recall / precision from owt::ground_segmentation /
// owt::plane_segmentation). Run with --benchmark_filter and `taskset -c 0` / `-c 0,1` for 1 / 2 cores.
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/remesh.hpp>
#include <owt/segment.hpp>

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <memory>
#include <string>

namespace {

std::string shared_data_dir() {
  // $OWT_SHARED_DATA_DIR, else <repo>/../shared/data.
  const char* env = std::getenv("OWT_SHARED_DATA_DIR");
  std::string src = __FILE__;
  return env ? env : src.substr(0, src.rfind("/bench/")) + "/../shared/data";
}

struct Input {
  owt::TriangleSoup mesh;
  owt::BareEarth bare_earth;
  owt::Truth truth;
  owt::TriangleSoup true_buildings, true_terrain;
};

const Input& input() {
  static std::unique_ptr<Input> in = [] {
    auto p = std::make_unique<Input>();
    const char* dir_env = std::getenv("OWT_SEGMENT_TRUTH");
    std::string dir = dir_env ? dir_env : shared_data_dir() + "/synthetic-inset-42";
    if (const char* m = std::getenv("OWT_SEGMENT_MESH")) {
      std::vector<std::string> w;
      p->mesh = owt::read_ply(m, &w).soup;
    } else {
      const char* v = std::getenv("OWT_SEGMENT_VOXEL");
      owt::RemeshParams rp;
      rp.voxel_size = v ? std::atof(v) : 0.2;
      p->mesh = owt::soup_from_mesh(owt::remesh(owt::read_input(dir + "/production").soup, rp).mesh);
    }
    p->bare_earth = owt::read_bare_earth(dir + "/bare_earth.obj");
    p->truth = owt::read_truth(dir);
    p->true_buildings = owt::true_building_surfaces(p->truth);
    p->true_terrain = owt::load_true_terrain(p->truth);
    return p;
  }();
  return *in;
}

void run(benchmark::State& state, owt::RefineMethod method, bool given_bare_earth) {
  const Input& in = input();
  owt::SegmentParams params;
  params.refine = method;
  owt::Segmentation s;
  for (auto _ : state) {
    s = owt::segment_mesh(in.mesh, given_bare_earth ? &in.bare_earth : nullptr, params);
    benchmark::DoNotOptimize(s.label.data());
  }
  auto g = owt::ground_segmentation(in.mesh, s.label, in.true_buildings, in.true_terrain);
  auto pl = owt::plane_segmentation(in.mesh, s.segment, in.truth);
  state.counters["faces"] = double(in.mesh.num_faces());
  state.counters["seconds_maxflow"] = s.seconds_maxflow;
  state.counters["seconds_refine"] = s.seconds_refine;
  state.counters["seconds_bare_earth"] = s.seconds_bare_earth;
  state.counters["iou_building"] = g.iou_building;
  state.counters["iou_ground"] = g.iou_ground;
  state.counters["plane_recall"] = pl.recall;
  state.counters["plane_precision"] = pl.precision;
  state.counters["buildings"] = double(s.buildings);
}

void BM_SegmentAlpha(benchmark::State& st) { run(st, owt::RefineMethod::alpha_expansion, true); }
void BM_SegmentBinary(benchmark::State& st) { run(st, owt::RefineMethod::binary, true); }
void BM_SegmentNoRefine(benchmark::State& st) { run(st, owt::RefineMethod::none, true); }
void BM_SegmentEstimatedBareEarth(benchmark::State& st) { run(st, owt::RefineMethod::alpha_expansion, false); }

BENCHMARK(BM_SegmentAlpha)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_SegmentBinary)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_SegmentNoRefine)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_SegmentEstimatedBareEarth)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
