// Embree 3 first-hit ray casting and a shaded, textured pinhole renderer (the QA page's pictures).
#include <owt/error.hpp>
#include <owt/render.hpp>
#include <owt/texture.hpp>

#include <embree3/rtcore.h>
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

struct RayScene::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  Vec3 offset;
  bool empty = true;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

RayScene::RayScene(const TriangleSoup& soup) : impl_(std::make_unique<Impl>()) {
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) throw std::runtime_error("embree: cannot create device");
  impl_->scene = rtcNewScene(impl_->device);
  if (soup.num_faces() == 0) {
    rtcCommitScene(impl_->scene);
    return;
  }
  const Box3 box = soup.bbox();
  impl_->offset = (box.min + box.max) * 0.5;
  RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  // Embree may read 16 bytes past the last vertex: one spare vertex.
  float* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), soup.num_vertices() + 1));
  for (std::size_t i = 0; i < soup.num_vertices(); ++i) {
    const Vec3 p = soup.positions[i] - impl_->offset;
    vb[3 * i] = float(p.x);
    vb[3 * i + 1] = float(p.y);
    vb[3 * i + 2] = float(p.z);
  }
  vb[3 * soup.num_vertices()] = vb[3 * soup.num_vertices() + 1] = vb[3 * soup.num_vertices() + 2] = 0.f;
  unsigned* ib = static_cast<unsigned*>(
      rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, 3 * sizeof(unsigned), soup.num_faces()));
  for (std::size_t f = 0; f < soup.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) ib[3 * f + k] = soup.triangles[f][k];
  rtcCommitGeometry(g);
  rtcAttachGeometry(impl_->scene, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(impl_->scene);
  const RTCError err = rtcGetDeviceError(impl_->device);
  if (err != RTC_ERROR_NONE) throw std::runtime_error("embree: scene build failed (error " + std::to_string(int(err)) + ")");
  impl_->empty = false;
}

RayScene::~RayScene() = default;

void RayScene::intersect(const Vec3* origins, const Vec3* dirs, std::size_t n, double tfar, SurfaceHit* out) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  for (std::size_t i = 0; i < n; ++i) {
    out[i] = SurfaceHit{};
    if (impl_->empty) continue;
    const Vec3 d = normalized(dirs[i]);
    if (d == Vec3{0, 0, 0}) continue;
    const Vec3 o = origins[i] - impl_->offset;
    RTCRayHit rh;
    rh.ray.org_x = float(o.x);
    rh.ray.org_y = float(o.y);
    rh.ray.org_z = float(o.z);
    rh.ray.dir_x = float(d.x);
    rh.ray.dir_y = float(d.y);
    rh.ray.dir_z = float(d.z);
    rh.ray.tnear = 0.f;
    rh.ray.tfar = float(tfar);
    rh.ray.time = 0.f;
    rh.ray.mask = 0xFFFFFFFFu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(impl_->scene, &ctx, &rh);
    if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;
    out[i] = {int32_t(rh.hit.primID), double(rh.ray.tfar), double(rh.hit.u), double(rh.hit.v)};
  }
}

Image render_view(const RayScene& scene, const TriangleSoup& soup, const std::vector<Image>& textures,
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
    std::vector<SurfaceHit> hits(static_cast<std::size_t>(img.width));
    for (int y = y0; y < y1; ++y) {
      const double sy = (1.0 - 2.0 * (y + 0.5) / img.height) * th;
      for (int x = 0; x < img.width; ++x) {
        const double sx = (2.0 * (x + 0.5) / img.width - 1.0) * tw;
        d[std::size_t(x)] = fwd + right * sx + up * sy;
      }
      scene.intersect(o.data(), d.data(), o.size(), far, hits.data());
      for (int x = 0; x < img.width; ++x) {
        uint8_t* px = img.at(x, y);
        const SurfaceHit& h = hits[std::size_t(x)];
        if (h.face < 0 || std::size_t(h.face) >= soup.num_faces()) {
          px[0] = params.background[0];
          px[1] = params.background[1];
          px[2] = params.background[2];
          continue;
        }
        const std::size_t f = std::size_t(h.face);
        const std::array<float, 3> c =
            sample_texture(soup, textures, f, {1.0 - h.b1 - h.b2, h.b1, h.b2});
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
