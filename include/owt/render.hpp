#pragma once
/// A small Embree 3 ray caster for pictures of a textured soup (the QA page's views of the source
/// and of each model) and for first-hit queries (the coarse level of the 3D Tiles patch).
/// No Embree type appears here; src/output/render.cpp is its only translation unit.
#include <owt/image.hpp>
#include <owt/soup.hpp>

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

namespace owt {

/// First hit of a ray: face index (-1 = none), distance along the (unit) direction and the
/// barycentric weights of corners 1 and 2 of that face.
struct SurfaceHit {
  int32_t face = -1;
  double t = 0, b1 = 0, b2 = 0;
};

/// An Embree scene over a soup. Coordinates are shifted by the soup's bounding-box centre so that
/// float precision holds away from the origin. Queries are thread safe after construction.
class RayScene {
 public:
  /// Builds the BVH (an empty soup gives a scene that nothing hits). Throws std::runtime_error
  /// when Embree fails.
  explicit RayScene(const TriangleSoup& soup);
  ~RayScene();
  RayScene(const RayScene&) = delete;
  RayScene& operator=(const RayScene&) = delete;
  /// First hit of each ray origins[i] + t dirs[i], 0 <= t <= tfar (dirs need not be unit; t is
  /// then in metres along the normalised direction).
  void intersect(const Vec3* origins, const Vec3* dirs, std::size_t n, double tfar, SurfaceHit* out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// A pinhole camera (right-handed, Z up by default).
struct Camera {
  Vec3 eye{0, -10, 5}, target{0, 0, 0}, up{0, 0, 1};
  double fov_y_deg = 40;  ///< vertical field of view
  int width = 320, height = 240;
};

struct RenderParams {
  Vec3 light{-0.35, -0.55, 0.76};  ///< direction towards the light (normalised inside)
  double ambient = 0.35;           ///< share of the colour that is not shaded (0..1)
  std::array<uint8_t, 3> background{236, 239, 243};
  int threads = 0;                 ///< 0 = all cores
};

/// Renders `soup` (textures as from load_textures, indexed like its materials) from `camera`:
/// texture colour (sample_texture) times ambient + diffuse (two-sided Lambert). RGB image.
Image render_view(const RayScene& scene, const TriangleSoup& soup, const std::vector<Image>& textures,
                  const Camera& camera, const RenderParams& params = {});

/// `count` cameras looking at the centre of `box` from around it (azimuths evenly spread from
/// the south-west, 35 degrees above the horizon), at a distance where the whole box fits the view
/// with a margin. Throws UsageError for an empty box or count < 1.
std::vector<Camera> views_around(const Box3& box, int count, int width = 320, int height = 240);

/// PNG bytes of an image (stb_image_write, in memory).
std::string encode_png(const Image& image);

}  // namespace owt
