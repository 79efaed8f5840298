// Benchmark of the segment stage on a remeshed synthetic inset.
//
// Input: OWT_SEGMENT_MESH = a remeshed PLY (e.g. `owtbuild remesh <inset>/production -o m.ply
// --voxel 0.1`) and OWT_SEGMENT_TRUTH = the inset folder (bare_earth.obj + truth/). Without them,
// the inset /work/shared/data/synthetic-inset-42 is remeshed once at OWT_SEGMENT_VOXEL (0.2 m).
// Reported per refinement method: whole-stage time, max-flow time, and the quality counters
// (ground / building IoU, plane recall / precision from owt::ground_segmentation /
// owt::plane_segmentation), every sub-step's seconds and the process CPU seconds of the stage.
// The *Threads benchmarks take SegmentParams::threads as their argument (1 and 2).
#include <owt/eval.hpp>
#include <owt/io.hpp>
#include <owt/remesh.hpp>
#include <owt/segment.hpp>

#include <benchmark/benchmark.h>

#include <sys/resource.h>

#include <cstdio>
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

/// OWT_SEGMENT_SET="name=value,..." overrides SegmentParams (sensitivity runs, docs/segment.md):
/// plane_distance, plane_angle_deg, wall_min_height, ground_smoothness, convex_eta,
/// nonground_height, ground_height_sigma, merge_angle_deg, absorb_width, building_wall_height,
/// clutter_max_radius, clutter_max_area.
void apply_overrides(owt::SegmentParams& p) {
  const char* env = std::getenv("OWT_SEGMENT_SET");
  if (!env) return;
  std::string s = env;
  for (std::size_t i = 0; i < s.size();) {
    std::size_t j = s.find(',', i);
    if (j == std::string::npos) j = s.size();
    std::string item = s.substr(i, j - i);
    i = j + 1;
    std::size_t eq = item.find('=');
    if (eq == std::string::npos) continue;
    std::string k = item.substr(0, eq);
    double v = std::atof(item.c_str() + eq + 1);
    if (k == "plane_distance") p.plane_distance = v;
    else if (k == "plane_angle_deg") p.plane_angle_deg = v;
    else if (k == "wall_min_height") p.wall_min_height = v;
    else if (k == "ground_smoothness") p.ground_smoothness = v;
    else if (k == "convex_eta") p.convex_eta = v;
    else if (k == "nonground_height") p.nonground_height = v;
    else if (k == "ground_height_sigma") p.ground_height_sigma = v;
    else if (k == "merge_angle_deg") p.merge_angle_deg = v;
    else if (k == "absorb_width") p.absorb_width = v;
    else if (k == "building_wall_height") p.building_wall_height = v;
    else if (k == "clutter_max_radius") p.clutter_max_radius = v;
    else if (k == "clutter_max_area") p.clutter_max_area = v;
    else std::fprintf(stderr, "bench_segment: unknown parameter %s\n", k.c_str());
  }
}

double process_cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return double(u.ru_utime.tv_sec + u.ru_stime.tv_sec) + 1e-6 * double(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

void run(benchmark::State& state, owt::RefineMethod method, bool given_bare_earth, int threads = 0) {
  const Input& in = input();
  owt::SegmentParams params;
  params.refine = method;
  params.threads = threads;
  apply_overrides(params);
  owt::Segmentation s;
  double cpu = 0;
  for (auto _ : state) {
    const double c0 = process_cpu_seconds();
    s = owt::segment_mesh(in.mesh, given_bare_earth ? &in.bare_earth : nullptr, params);
    cpu += process_cpu_seconds() - c0;
    benchmark::DoNotOptimize(s.label.data());
  }
  auto g = owt::ground_segmentation(in.mesh, s.label, in.true_buildings, in.true_terrain);
  auto pl = owt::plane_segmentation(in.mesh, s.segment, in.truth);
  state.counters["faces"] = double(in.mesh.num_faces());
  state.counters["threads"] = double(threads);
  state.counters["process_cpu_s"] = cpu / double(state.iterations());
  state.counters["seconds_total"] = s.seconds_total;
  state.counters["seconds_graph"] = s.seconds_graph;
  state.counters["seconds_initial"] = s.seconds_initial;
  state.counters["seconds_maxflow"] = s.seconds_maxflow;
  state.counters["seconds_planes"] = s.seconds_planes;
  state.counters["seconds_refine"] = s.seconds_refine;
  state.counters["seconds_bare_earth"] = s.seconds_bare_earth;
  state.counters["iou_building"] = g.iou_building;
  state.counters["iou_ground"] = g.iou_ground;
  state.counters["plane_recall"] = pl.recall;
  state.counters["plane_precision"] = pl.precision;
  state.counters["buildings"] = double(s.buildings);
  state.counters["clutter_segments"] = double(s.clutter_segments);
  state.counters["other_faces"] = double(s.other_faces);
}

void BM_SegmentAlpha(benchmark::State& st) { run(st, owt::RefineMethod::alpha_expansion, true); }
void BM_SegmentBinary(benchmark::State& st) { run(st, owt::RefineMethod::binary, true); }
void BM_SegmentNoRefine(benchmark::State& st) { run(st, owt::RefineMethod::none, true); }
void BM_SegmentEstimatedBareEarth(benchmark::State& st) { run(st, owt::RefineMethod::alpha_expansion, false); }

void BM_SegmentThreads(benchmark::State& st) { run(st, owt::RefineMethod::binary, true, int(st.range(0))); }
void BM_SegmentEstimatedThreads(benchmark::State& st) { run(st, owt::RefineMethod::binary, false, int(st.range(0))); }

BENCHMARK(BM_SegmentThreads)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_SegmentEstimatedThreads)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_SegmentAlpha)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_SegmentBinary)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_SegmentNoRefine)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK(BM_SegmentEstimatedBareEarth)->Unit(benchmark::kMillisecond)->Iterations(1);

}  // namespace

BENCHMARK_MAIN();
