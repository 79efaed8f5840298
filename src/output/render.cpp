// A shaded, textured pinhole renderer over the project's RayCaster (the QA page's pictures).
#include <owt/error.hpp>
#include <owt/render.hpp>
#include <owt/texture.hpp>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#define STB_IMAGE_WRITE_STATIC
#define STB_IMAGE_WRITE_IMPLEMENTATION
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmissing-field-initializers"
#pragma GCC diagnostic ignored "-Wunused-function"
#include <stb_image_write.h>
#pragma GCC diagnostic pop

namespace owt {

Image render_view(const RayCaster& caster, const TriangleSoup& soup, const std::vector<Image>& textures,
                  const Camera& camera, const RenderParams& params) {
  if (camera.width < 1 || camera.height < 1 || !(camera.fov_y_deg > 0 && camera.fov_y_deg < 180))
    throw UsageError("render: bad camera (size " + std::to_string(camera.width) + "x" + std::to_string(camera.height) + ")");
  const Vec3 fwd = normalized(camera.target - camera.eye);
  const Vec3 right = normalized(cross(fwd, camera.up));
  const Vec3 up = cross(right, fwd);
  if (fwd == Vec3{0, 0, 0} || right == Vec3{0, 0, 0}) throw UsageError("render: camera looks along its up vector");
  const double th = std::tan(camera.fov_y_deg * M_PI / 360.0), tw = th * camera.width / camera.height;
  const Vec3 light = normalized(params.light);
  const double far = 1e7;
  Image img;
  img.width = camera.width;
  img.height = camera.height;
  img.channels = 3;
  img.pixels.resize(std::size_t(img.width) * img.height * 3);
  auto render_rows = [&](int y0, int y1) {
    std::vector<Vec3> o(std::size_t(img.width), camera.eye), d(std::size_t(img.width));
    std::vector<RayHit> hits(static_cast<std::size_t>(img.width));
    for (int y = y0; y < y1; ++y) {
      const double sy = (1.0 - 2.0 * (y + 0.5) / img.height) * th;
      for (int x = 0; x < img.width; ++x) {
        const double sx = (2.0 * (x + 0.5) / img.width - 1.0) * tw;
        d[std::size_t(x)] = fwd + right * sx + up * sy;
      }
      caster.first_hits(o.data(), d.data(), o.size(), far, hits.data());
      for (int x = 0; x < img.width; ++x) {
        uint8_t* px = img.at(x, y);
        const RayHit& h = hits[std::size_t(x)];
        if (h.face < 0 || std::size_t(h.face) >= soup.num_faces()) {
          px[0] = params.background[0];
          px[1] = params.background[1];
          px[2] = params.background[2];
          continue;
        }
        const std::size_t f = std::size_t(h.face);
        const std::array<float, 3> c =
            sample_texture(soup, textures, f, {1.0 - h.b1 - h.b2, double(h.b1), double(h.b2)});
        const Vec3 n = normalized(triangle_area_vector(soup.corner(f, 0), soup.corner(f, 1), soup.corner(f, 2)));
        const double shade = params.ambient + (1.0 - params.ambient) * std::fabs(dot(n, light));
        for (int k = 0; k < 3; ++k)
          px[k] = uint8_t(std::clamp(double(c[std::size_t(k)]) * shade * 255.0 + 0.5, 0.0, 255.0));
      }
    }
  };
  const int threads = params.threads > 0 ? params.threads : tbb::info::default_concurrency();
  tbb::task_arena arena(std::max(1, threads));
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<int>(0, img.height, 8),
                      [&](const tbb::blocked_range<int>& r) { render_rows(r.begin(), r.end()); });
  });
  return img;
}

std::vector<Camera> views_around(const Box3& box, int count, int width, int height) {
  if (box.empty()) throw UsageError("views_around: empty box");
  if (count < 1) throw UsageError("views_around: count must be >= 1");
  std::vector<Camera> cams;
  const Vec3 c = (box.min + box.max) * 0.5;
  const double radius = std::max(0.5, 0.5 * norm(box.extent()));
  const double fov = 40.0;
  // The bounding sphere fits the narrower field of view, with 15 % margin.
  const double half = std::min(fov, 2 * std::atan(std::tan(fov * M_PI / 360) * width / height) * 180 / M_PI) * M_PI / 360;
  const double dist = 1.15 * radius / std::sin(half);
  const double elev = 35.0 * M_PI / 180;
  for (int i = 0; i < count; ++i) {
    // Azimuth measured from east, counter-clockwise; the first view looks from the south-west.
    const double az = (225.0 + 360.0 * i / count) * M_PI / 180;
    Camera cam;
    cam.target = c;
    cam.eye = c + Vec3{std::cos(az) * std::cos(elev), std::sin(az) * std::cos(elev), std::sin(elev)} * dist;
    cam.fov_y_deg = fov;
    cam.width = width;
    cam.height = height;
    cams.push_back(cam);
  }
  return cams;
}

std::string encode_png(const Image& image) {
  if (image.empty() || image.channels < 1 || image.channels > 4) throw std::invalid_argument("encode_png: empty image");
  std::string out;
  auto sink = [](void* ctx, void* data, int size) {
    static_cast<std::string*>(ctx)->append(static_cast<const char*>(data), std::size_t(size));
  };
  if (!stbi_write_png_to_func(sink, &out, image.width, image.height, image.channels, image.pixels.data(),
                              image.width * image.channels))
    throw std::runtime_error("encode_png: stb_image_write failed");
  return out;
}

}  // namespace owt
