#pragma once
/// Source: the run's input as every stage that reads it sees it — the ingested soup and its
/// georeference, its textures decoded once, and ONE ray caster (Embree BVH) over it, built on
/// first use. The retextured patch, the artist plane atlas and the model bakes all read the same
/// Source, so a run decodes each texture once and builds one BVH over the input.
#include <owt/georef.hpp>
#include <owt/image.hpp>
#include <owt/raycast.hpp>
#include <owt/soup.hpp>

#include <memory>
#include <mutex>
#include <vector>

namespace owt {

class Source {
 public:
  /// Takes the soup, decodes its textures (load_textures: throws InputError for a texture that
  /// cannot be decoded). The ray caster is built lazily with at most `threads` threads (0 = all).
  explicit Source(TriangleSoup soup, Georef georef = {}, int threads = 0);
  /// With textures decoded by the caller (one per material, as load_textures returns them).
  /// Throws UsageError when their number differs from the soup's materials.
  Source(TriangleSoup soup, std::vector<Image> textures, Georef georef = {}, int threads = 0);
  Source(const Source&) = delete;
  Source& operator=(const Source&) = delete;

  const TriangleSoup& soup() const { return soup_; }
  const Georef& georef() const { return georef_; }
  /// Decoded textures, indexed like soup().materials (empty Image for an untextured material).
  const std::vector<Image>& textures() const { return textures_; }
  /// The ray caster over soup(); built on the first call (thread safe), then shared.
  const RayCaster& caster() const;
  /// 1 once caster() was called, else 0.
  std::size_t caster_builds() const { return caster_ ? 1 : 0; }
  /// Seconds spent building the caster.
  double caster_seconds() const { return caster_seconds_; }

 private:
  TriangleSoup soup_;
  Georef georef_;
  std::vector<Image> textures_;
  int threads_ = 0;
  mutable std::once_flag caster_once_;
  mutable std::unique_ptr<RayCaster> caster_;
  mutable double caster_seconds_ = 0;
};

}  // namespace owt
