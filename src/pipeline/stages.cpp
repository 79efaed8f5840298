// Stages wrapped for reporting: each runs one libowt function and records counts, warnings and
// timings into the run report.
#include <owt/error.hpp>
#include <owt/log.hpp>
#include <owt/pipeline.hpp>

#include <cctype>
#include <cmath>
#include <cstdlib>

namespace owt {

SurfaceMesh remesh_stage(const TriangleSoup& soup, const RemeshParams& params, RunReport& report) {
  StageTimer timer("remesh");
  RemeshResult r = remesh(soup, params);
  for (const std::string& w : r.warnings) log_warning(w);
  StageReport& s = timer.report();
  s.counts = {{"voxel_size", params.voxel_size},
              {"sign_method", params.sign == SignMethod::plane_vote ? "plane_vote" : "winding_number"},
              {"band_voxels", r.band_voxels},
              {"signed_voxels", r.signed_voxels},
              {"faces_before_cleanup", r.faces_before_cleanup},
              {"faces_gated", r.faces_gated},
              {"faces_pinch_removed", r.faces_pinch_removed},
              {"components_before", r.components_before},
              {"components_dropped", r.components_dropped},
              {"faces_dropped", r.faces_dropped},
              {"faces", r.faces},
              {"vertices", r.vertices},
              {"estimated_memory_mb", r.estimated_memory_bytes / (1024.0 * 1024.0)},
              {"seconds_band", r.seconds_band},
              {"seconds_sign", r.seconds_sign},
              {"seconds_marching_cubes", r.seconds_mc},
              {"seconds_cleanup", r.seconds_cleanup}};
  s.warnings = r.warnings;
  report.stages.push_back(timer.finish());
  log_info("remesh: " + std::to_string(r.faces) + " faces, " + std::to_string(r.components_dropped) +
           " components (" + std::to_string(r.faces_dropped) + " faces) dropped as floaters/sinkers");
  return std::move(r.mesh);
}

double parse_memory_size(const std::string& text) {
  const char* s = text.c_str();
  char* end = nullptr;
  double v = std::strtod(s, &end);
  if (end == s || !std::isfinite(v) || v <= 0) throw UsageError("--max-memory '" + text + "': expected a size like 8G");
  std::string suffix(end);
  if (!suffix.empty() && (suffix.back() == 'B' || suffix.back() == 'b')) suffix.pop_back();
  double mult = 1;
  if (suffix.empty()) mult = 1;
  else if (suffix.size() == 1) {
    switch (std::toupper(static_cast<unsigned char>(suffix[0]))) {
      case 'K': mult = 1024.0; break;
      case 'M': mult = 1024.0 * 1024; break;
      case 'G': mult = 1024.0 * 1024 * 1024; break;
      case 'T': mult = 1024.0 * 1024 * 1024 * 1024; break;
      default: throw UsageError("--max-memory '" + text + "': unknown unit");
    }
  } else {
    throw UsageError("--max-memory '" + text + "': unknown unit");
  }
  return v * mult;
}

}  // namespace owt
