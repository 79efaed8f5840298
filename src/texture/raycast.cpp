/// Embree 3 ray casting (owt/raycast.hpp; the only Embree translation unit).
/// Queries are "nearest surface along the normal, both ways": two rays per point, traced either
/// as single rays (rtcIntersect1, the scalar reference path) or as 8-wide packets
/// (rtcIntersect8; Embree selects its SSE / AVX2 / AVX-512 kernels at run time).
#include <owt/raycast.hpp>

#include <owt/error.hpp>

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <stdexcept>
#include <string>

namespace owt {

namespace {
std::atomic<std::size_t> g_builds{0};
}  // namespace

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  Vec3 offset;
  double extent = 0;
  bool empty = true;
  ~Impl() {
    if (scene) rtcReleaseScene(scene);
    if (device) rtcReleaseDevice(device);
  }
};

RayCaster::RayCaster(const TriangleSoup& source) : impl_(std::make_unique<Impl>()) {
  ++g_builds;
  impl_->device = rtcNewDevice(nullptr);
  if (!impl_->device) throw std::runtime_error("embree: cannot create device");
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_MEDIUM);
  if (source.num_faces() == 0) {
    rtcCommitScene(impl_->scene);
    return;
  }
  Box3 box = source.bbox();
  impl_->offset = (box.min + box.max) * 0.5;
  impl_->extent = norm(box.extent()) + norm(impl_->offset);
  RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
  // Embree may read 16 bytes past the last vertex: one spare vertex.
  float* vb = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), source.num_vertices() + 1));
  for (std::size_t i = 0; i < source.num_vertices(); ++i) {
    Vec3 p = source.positions[i] - impl_->offset;
    vb[3 * i] = float(p.x);
    vb[3 * i + 1] = float(p.y);
    vb[3 * i + 2] = float(p.z);
  }
  vb[3 * source.num_vertices()] = vb[3 * source.num_vertices() + 1] = vb[3 * source.num_vertices() + 2] = 0.f;
  unsigned* ib = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                3 * sizeof(unsigned), source.num_faces()));
  for (std::size_t f = 0; f < source.num_faces(); ++f)
    for (int k = 0; k < 3; ++k) ib[3 * f + k] = source.triangles[f][k];
  rtcCommitGeometry(g);
  rtcAttachGeometry(impl_->scene, g);
  rtcReleaseGeometry(g);
  rtcCommitScene(impl_->scene);
  RTCError err = rtcGetDeviceError(impl_->device);
  if (err != RTC_ERROR_NONE) throw std::runtime_error("embree: scene build failed (error " + std::to_string(int(err)) + ")");
  impl_->empty = false;
}

RayCaster::~RayCaster() = default;

bool RayCaster::native_packets() const {
  return rtcGetDeviceProperty(impl_->device, RTC_DEVICE_PROPERTY_NATIVE_RAY8_SUPPORTED) != 0;
}

namespace {

inline void keep_nearer(RayHit& best, unsigned geom, unsigned prim, float t, float u, float v) {
  if (geom == RTC_INVALID_GEOMETRY_ID) return;
  if (best.face < 0 || t < best.t) best = {int32_t(prim), t, u, v};
}

/// A single ray from o (already shifted into the scene frame) along d, t in [0, tfar], with no hit yet.
inline RTCRayHit single_ray(const Vec3& o, const Vec3& d, float tfar) {
  RTCRayHit rh;
  rh.ray.org_x = float(o.x);
  rh.ray.org_y = float(o.y);
  rh.ray.org_z = float(o.z);
  rh.ray.dir_x = float(d.x);
  rh.ray.dir_y = float(d.y);
  rh.ray.dir_z = float(d.z);
  rh.ray.tnear = 0.f;
  rh.ray.tfar = tfar;
  rh.ray.time = 0.f;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  return rh;
}

}  // namespace

void RayCaster::nearest_both_ways(const Vec3* points, const Vec3* normals, std::size_t n, double dist,
                                  bool packets, RayHit* out) const {
  for (std::size_t i = 0; i < n; ++i) out[i] = RayHit{};
  if (impl_->empty || n == 0) return;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  if (packets) ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;  // neighbouring texels: coherent rays
  // Rays start `eps` behind the point (a surface through the point itself is hit at t = eps,
  // never at the degenerate t = 0) and the distance reported is |t - eps|.
  const double eps = std::max(5e-4, 1e-7 * impl_->extent);
  const float tfar = float(dist + eps);
  // The -normal ray only needs to look as far as the +normal hit (the nearer hit wins, ties keep
  // the +normal one): on a destination that lies on the source that is a ray of length ~eps.
  if (!packets) {
    for (std::size_t i = 0; i < n; ++i) {
      for (int s = 0; s < 2; ++s) {
        double sg = s == 0 ? 1.0 : -1.0;
        float far = s == 0 || out[i].face < 0 ? tfar : out[i].t + float(eps);
        Vec3 o = points[i] - impl_->offset - normals[i] * (sg * eps);
        RTCRayHit rh = single_ray(o, normals[i] * sg, far);
        rtcIntersect1(impl_->scene, &ctx, &rh);
        keep_nearer(out[i], rh.hit.geomID, rh.hit.primID, std::fabs(rh.ray.tfar - float(eps)), rh.hit.u, rh.hit.v);
      }
    }
    return;
  }
  // Packets: 8 queries per packet, the +normal packet then the -normal packet.
  alignas(32) RTCRayHit8 rh;
  alignas(32) int valid[8];
  for (std::size_t base = 0; base < n; base += 8) {
    std::size_t m = std::min<std::size_t>(8, n - base);
    for (int s = 0; s < 2; ++s) {
      double sg = s == 0 ? 1.0 : -1.0;
      for (int j = 0; j < 8; ++j) {
        bool on = std::size_t(j) < m;
        valid[j] = on ? -1 : 0;
        Vec3 o = on ? points[base + j] - impl_->offset - normals[base + j] * (sg * eps) : Vec3{};
        Vec3 d = on ? normals[base + j] * sg : Vec3{0, 0, 1};
        rh.ray.org_x[j] = float(o.x);
        rh.ray.org_y[j] = float(o.y);
        rh.ray.org_z[j] = float(o.z);
        rh.ray.dir_x[j] = float(d.x);
        rh.ray.dir_y[j] = float(d.y);
        rh.ray.dir_z[j] = float(d.z);
        rh.ray.tnear[j] = 0.f;
        rh.ray.tfar[j] = !on ? -1.f : s == 0 || out[base + j].face < 0 ? tfar : out[base + j].t + float(eps);
        rh.ray.time[j] = 0.f;
        rh.ray.mask[j] = 0xFFFFFFFFu;
        rh.ray.id[j] = unsigned(j);
        rh.ray.flags[j] = 0;
        rh.hit.geomID[j] = RTC_INVALID_GEOMETRY_ID;
        rh.hit.instID[0][j] = RTC_INVALID_GEOMETRY_ID;
      }
      rtcIntersect8(valid, impl_->scene, &ctx, &rh);
      for (std::size_t j = 0; j < m; ++j)
        keep_nearer(out[base + j], rh.hit.geomID[j], rh.hit.primID[j], std::fabs(rh.ray.tfar[j] - float(eps)), rh.hit.u[j],
                    rh.hit.v[j]);
    }
  }
}

void RayCaster::first_hits(const Vec3* origins, const Vec3* directions, std::size_t n, double max_t,
                           RayHit* out) const {
  for (std::size_t i = 0; i < n; ++i) out[i] = RayHit{};
  if (impl_->empty || n == 0) return;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  for (std::size_t i = 0; i < n; ++i) {
    RTCRayHit rh = single_ray(origins[i] - impl_->offset, directions[i], float(max_t));
    rtcIntersect1(impl_->scene, &ctx, &rh);
    keep_nearer(out[i], rh.hit.geomID, rh.hit.primID, rh.ray.tfar, rh.hit.u, rh.hit.v);
  }
}

std::size_t RayCaster::builds() { return g_builds.load(); }

}  // namespace owt
