#pragma once
/// Pictures of a textured soup (the QA page's views of the source and of each model), ray cast
/// with the project's Embree RayCaster (owt/raycast.hpp).
#include <owt/image.hpp>
#include <owt/raycast.hpp>
#include <owt/soup.hpp>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace owt {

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

/// Renders `soup` (`caster` built over it; textures as from load_textures, indexed like its
/// materials) from `camera`: texture colour (sample_texture) times ambient + diffuse (two-sided
/// Lambert). RGB image. Throws UsageError for a bad camera.
Image render_view(const RayCaster& caster, const TriangleSoup& soup, const std::vector<Image>& textures,
                  const Camera& camera, const RenderParams& params = {});

/// `count` cameras looking at the centre of `box` from around it (azimuths evenly spread from
/// the south-west, 35 degrees above the horizon), at a distance where the whole box fits the view
/// with a margin. Throws UsageError for an empty box or count < 1.
std::vector<Camera> views_around(const Box3& box, int count, int width = 320, int height = 240);

/// PNG bytes of an image (stb_image_write, in memory).
std::string encode_png(const Image& image);

}  // namespace owt
