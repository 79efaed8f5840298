// The simplify stage wrapped for the run report: faces before and after, the both-way distance
// between the dense and the simplified surfaces, seconds and peak memory.
#include <owt/distance.hpp>
#include <owt/log.hpp>
#include <owt/pipeline.hpp>

#include <chrono>
#include <cstdio>

namespace owt {

TriangleSoup simplify_stage(const TriangleSoup& dense, const SimplifyParams& params, RunReport& report) {
  StageTimer timer("simplify");
  SimplifyResult r = simplify(dense, params);
  TriangleSoup simplified = soup_from_mesh(r.mesh);
  r.mesh = SurfaceMesh();
  StageReport& s = timer.report();
  s.counts = {{"max_error", r.max_error},
              {"min_angle_deg", params.min_angle_deg},
              {"crease_angle_deg", params.crease_angle_deg},
              {"rms_per_block", params.rms_per_block},
              {"faces_before", r.faces_before},
              {"faces_after", r.faces_after},
              {"vertices_before", r.vertices_before},
              {"vertices_after", r.vertices_after},
              {"blocks", r.blocks},
              {"crease_edges", r.crease_edges},
              {"seconds_blocks", r.seconds_blocks},
              {"seconds_final", r.seconds_final}};
  if (r.faces_after > 0) {
    // Both directions, sampled (the bound itself is enforced on every dense vertex).
    const auto t0 = std::chrono::steady_clock::now();
    DistanceParams dp;
    dp.samples_per_m2 = 20;
    dp.max_samples = 1000000;
    dp.threads = params.threads;
    const SymmetricDistance d = symmetric_distance(dense, simplified, dp);
    s.counts["distance_dense_to_simplified_max"] = d.a_to_b.max;
    s.counts["distance_simplified_to_dense_max"] = d.b_to_a.max;
    s.counts["distance_max"] = d.both.max;
    s.counts["distance_rms"] = d.both.rms;
    s.counts["distance_samples"] = d.both.samples;
    s.counts["seconds_distance"] =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  }
  const double dmax = s.counts.value("distance_max", 0.0), drms = s.counts.value("distance_rms", 0.0);
  report.stages.push_back(timer.finish());
  char buf[200];
  std::snprintf(buf, sizeof buf, "simplify: %zu -> %zu faces (bound %.4f m, both-way max %.4f m, rms %.4f m)",
                r.faces_before, r.faces_after, r.max_error,
                dmax, drms);
  log_info(buf);
  log_verbose("simplify: " + report.stages.back().counts.dump());
  return simplified;
}

}  // namespace owt
