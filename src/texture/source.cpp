// Source: the input soup, its decoded textures and one lazily built ray caster (owt/source.hpp).
#include <owt/error.hpp>
#include <owt/source.hpp>
#include <owt/texture.hpp>

#include "texture/texture_internal.hpp"

#include <tbb/task_arena.h>

#include <chrono>

namespace owt {

namespace {
void check_indices(const TriangleSoup& soup) {
  for (const Tri& t : soup.triangles)
    for (uint32_t v : t)
      if (v >= soup.num_vertices()) throw UsageError("source: a face has an out-of-range vertex index");
}
}  // namespace

Source::Source(TriangleSoup soup, Georef georef, int threads)
    : soup_(std::move(soup)), georef_(std::move(georef)), threads_(threads) {
  check_indices(soup_);
  textures_ = load_textures(soup_);
}

Source::Source(TriangleSoup soup, std::vector<Image> textures, Georef georef, int threads)
    : soup_(std::move(soup)), georef_(std::move(georef)), textures_(std::move(textures)), threads_(threads) {
  check_indices(soup_);
  if (textures_.size() != soup_.materials.size())
    throw UsageError("source: " + std::to_string(textures_.size()) + " textures for " +
                     std::to_string(soup_.materials.size()) + " materials");
}

const RayCaster& Source::caster() const {
  std::call_once(caster_once_, [&] {
    const auto t0 = std::chrono::steady_clock::now();
    tbb::task_arena arena(tex::thread_count(threads_));
    arena.execute([&] { caster_ = std::make_unique<RayCaster>(soup_); });
    caster_seconds_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  });
  return *caster_;
}

}  // namespace owt
