// Vegetation faces from the source texture (see owt/vegetation.hpp).
#include <owt/error.hpp>
#include <owt/raycast.hpp>
#include <owt/source.hpp>
#include <owt/texture.hpp>
#include <owt/vegetation.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <cmath>
#include <thread>

namespace owt {

bool is_vegetation_colour(const std::array<float, 3>& rgb, double min_excess_green) {
  const double r = rgb[0], g = rgb[1], b = rgb[2], sum = r + g + b;
  if (!(sum >= 0.15)) return false;
  return (2 * g - r - b) / sum > min_excess_green;
}

std::vector<uint8_t> face_vegetation(const TriangleSoup& surface, const Source& source, double ray_distance,
                                     double min_excess_green, int threads) {
  if (!(ray_distance > 0) || !std::isfinite(ray_distance)) throw UsageError("face_vegetation: ray distance must be > 0");
  const std::size_t nf = surface.num_faces();
  std::vector<uint8_t> veg(nf, 0);
  if (nf == 0 || source.soup().triangles.empty()) return veg;
  const RayCaster& caster = source.caster();
  tbb::task_arena arena(threads > 0 ? threads : int(std::max(1u, std::thread::hardware_concurrency())));
  constexpr std::size_t kBatch = 4096;
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, kBatch), [&](const tbb::blocked_range<std::size_t>& range) {
      std::vector<Vec3> pts, nrm;
      std::vector<std::size_t> face;
      pts.reserve(range.size());
      nrm.reserve(range.size());
      face.reserve(range.size());
      for (std::size_t f = range.begin(); f < range.end(); ++f) {
        const Vec3 a = surface.corner(f, 0), b = surface.corner(f, 1), c = surface.corner(f, 2);
        const Vec3 n = triangle_area_vector(a, b, c);
        if (!(norm(n) > 0)) continue;
        pts.push_back((a + b + c) / 3.0);
        nrm.push_back(normalized(n));
        face.push_back(f);
      }
      std::vector<RayHit> hit(pts.size());
      caster.nearest_both_ways(pts.data(), nrm.data(), pts.size(), ray_distance, true, hit.data());
      for (std::size_t i = 0; i < pts.size(); ++i) {
        if (hit[i].face < 0) continue;
        const double b1 = hit[i].b1, b2 = hit[i].b2;
        const auto rgb = sample_texture(source.soup(), source.textures(), std::size_t(hit[i].face), {1.0 - b1 - b2, b1, b2});
        veg[face[i]] = is_vegetation_colour(rgb, min_excess_green) ? 1 : 0;
      }
    });
  });
  return veg;
}

}  // namespace owt
