/// remesh(): parameter checks, memory estimate and refusal, centring, then the band / sign /
/// marching cubes stages (narrow_band.cpp) and the cleanup (component filter, halfedge mesh).
#include <owt/error.hpp>
#include <owt/log.hpp>
#include <owt/remesh.hpp>
#include <owt/report.hpp>

#include "remesh/remesh_internal.hpp"

#include <tbb/task_arena.h>

#include <algorithm>
#ifdef __GLIBC__
#include <malloc.h>
#endif
#include <chrono>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <string>

namespace owt {
namespace remesh_detail {

CentredSoup centre_soup(const TriangleSoup& soup, double grid) {
  CentredSoup c;
  Box3 b;
  const std::size_t nv = soup.positions.size();
  std::vector<char> used(nv, 0);
  std::vector<Tri> keep;
  keep.reserve(soup.triangles.size());
  for (const Tri& t : soup.triangles) {
    if (t[0] >= nv || t[1] >= nv || t[2] >= nv) continue;
    const Vec3 &p = soup.positions[t[0]], &q = soup.positions[t[1]], &r = soup.positions[t[2]];
    if (!is_finite(p) || !is_finite(q) || !is_finite(r)) continue;
    if (!(squared_norm(triangle_area_vector(p, q, r)) > 0)) continue;
    keep.push_back(t);
    for (int k = 0; k < 3; ++k) {
      used[t[k]] = 1;
      b.extend(soup.positions[t[k]]);
    }
  }
  if (keep.empty()) return c;
  c.centre = (b.min + b.max) * 0.5;
  // Half a voxel off a multiple of the voxel size: the lattice lies at the same world positions
  // for any crop of the same input, so overlapping site tiles (owt/site.hpp) remesh their
  // overlap alike; the half voxel keeps faces at round coordinates off the lattice nodes.
  if (grid > 0)
    c.centre = {(std::round(c.centre.x / grid) + 0.5) * grid, (std::round(c.centre.y / grid) + 0.5) * grid,
                (std::round(c.centre.z / grid) + 0.5) * grid};
  std::vector<uint32_t> id(nv, UINT32_MAX);
  for (std::size_t i = 0; i < nv; ++i)
    if (used[i]) {
      id[i] = uint32_t(c.pos.size());
      Vec3 p = soup.positions[i] - c.centre;
      c.pos.push_back({float(p.x), float(p.y), float(p.z)});
    }
  c.tris.reserve(keep.size());
  for (const Tri& t : keep) c.tris.push_back({id[t[0]], id[t[1]], id[t[2]]});
  return c;
}

void release_free_memory() {
#ifdef __GLIBC__
  malloc_trim(0);
#endif
}

}  // namespace remesh_detail

namespace {

using remesh_detail::release_free_memory;

struct SoupStats {
  double area = 0;
  std::size_t faces = 0, vertices = 0;
  Box3 box;
};
SoupStats soup_stats(const TriangleSoup& s) {
  SoupStats st;
  st.faces = s.triangles.size();
  st.vertices = s.positions.size();
  for (const Tri& t : s.triangles) {
    if (t[0] >= st.vertices || t[1] >= st.vertices || t[2] >= st.vertices) continue;
    double a = triangle_area(s.positions[t[0]], s.positions[t[1]], s.positions[t[2]]);
    if (std::isfinite(a)) st.area += a;
    for (int k = 0; k < 3; ++k)
      if (is_finite(s.positions[t[k]])) st.box.extend(s.positions[t[k]]);
  }
  return st;
}

// Memory model (bytes), calibrated against peak RSS on the bench inputs (docs/remesh.md):
//   per surface voxel (area / h^2): udf band + sign queries + signed grid + marching cubes
//   buffers + halfedge mesh; per input face: face records, grid and the centred copy.
constexpr double kBytesPerSurfaceVoxel = 700.0;
constexpr double kBytesPerFace = 300.0;
constexpr double kBytesPerVertex = 40.0;

double model(const SoupStats& st, double h) {
  return kBytesPerSurfaceVoxel * st.area / (h * h) + kBytesPerFace * double(st.faces) +
         kBytesPerVertex * double(st.vertices);
}

std::string fmt(double v, int prec = 3) {
  char buf[64];
  // Very large or tiny values (--voxel 1e-300) in exponent form, never hundreds of digits.
  if (std::isfinite(v) && v != 0 && (std::fabs(v) >= 1e9 || std::fabs(v) < 1e-3)) std::snprintf(buf, sizeof buf, "%.3g", v);
  else std::snprintf(buf, sizeof buf, "%.*f", prec, v);
  return buf;
}

}  // namespace

double estimate_remesh_memory(const TriangleSoup& soup, double voxel) {
  if (!(voxel > 0)) return INFINITY;
  return model(soup_stats(soup), voxel);
}

double voxel_size_for_memory(const TriangleSoup& soup, double budget_bytes) {
  SoupStats st = soup_stats(soup);
  double fixed = model(st, INFINITY);
  double room = budget_bytes - fixed;
  if (!(room > 0)) return INFINITY;
  double h = std::sqrt(kBytesPerSurfaceVoxel * st.area / room);
  return std::max(0.005, std::ceil(h / 0.005 - 1e-9) * 0.005);
}

const char* to_string(SignMethod method) {
  return method == SignMethod::winding_number ? "winding_number" : "plane_vote";
}

const char* to_string(BandMethod method) { return method == BandMethod::openvdb ? "openvdb" : "exact"; }
const char* to_string(PlaneFit fit) { return fit == PlaneFit::nearest_points ? "nearest_points" : "centroids"; }

RemeshResult remesh(const TriangleSoup& soup, const RemeshParams& params) {
  using namespace remesh_detail;
  using Clock = std::chrono::steady_clock;
  if (!(params.voxel_size > 0) || !std::isfinite(params.voxel_size))
    throw UsageError("remesh: voxel size must be a positive number of metres (got " +
                     fmt(params.voxel_size) + ")");
  if (params.sign_neighbours < 3 || params.sign_neighbours > 64)
    throw UsageError("remesh: sign_neighbours must be in [3, 64]");
  if (!(params.surface_gate > 0) || params.surface_gate > 4)
    throw UsageError("remesh: surface_gate must be in (0, 4] voxels");
  if (!(params.outlier_angle_deg > 0) || params.outlier_angle_deg > 90)
    throw UsageError("remesh: outlier_angle_deg must be in (0, 90]");
  if (params.threads < 0) throw UsageError("remesh: threads must be >= 0");
  if (params.max_memory_bytes < 0) throw UsageError("remesh: max_memory_bytes must be >= 0");

  RemeshResult res;
  const SoupStats st = soup_stats(soup);
  const double h = params.voxel_size;
  double budget = params.max_memory_bytes > 0 ? params.max_memory_bytes : 0.75 * physical_memory_bytes();
  res.estimated_memory_bytes = model(st, h);
  if (budget > 0 && res.estimated_memory_bytes > budget) {
    double fit = voxel_size_for_memory(soup, budget);
    std::string msg = "remesh: voxel size " + fmt(h) + " m needs about " +
                      fmt(res.estimated_memory_bytes / 1048576.0, 0) + " MiB for " +
                      fmt(st.area, 0) + " m2 of input, more than the budget of " +
                      fmt(budget / 1048576.0, 0) + " MiB (--max-memory); ";
    msg += std::isfinite(fit) ? "use --voxel " + fmt(fit) + " or larger, or crop with --aoi"
                              : "the input alone exceeds the budget; crop with --aoi";
    throw UsageError(msg);
  }
  if (!st.box.empty()) {
    Vec3 e = st.box.extent();
    double m = std::max({e.x, e.y, e.z}) / h + 32;
    if (m >= double(1 << 20) - 16)
      throw UsageError("remesh: the input spans " + fmt(m, 0) + " voxels along an axis at voxel size " +
                       fmt(h) + " m (limit 1048000); use a larger --voxel or crop with --aoi");
  }

  tbb::task_arena arena(params.threads > 0 ? params.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    CentredSoup cs = centre_soup(soup, params.voxel_size);
    if (cs.tris.empty()) {
      res.warnings.push_back("remesh: the input has no non-degenerate faces; the mesh is empty");
      return;
    }
    McMesh m = band_sign_mc(cs, params, res);
    cs = CentredSoup();
    release_free_memory();  // the grids' leaves were many small blocks
    auto t0 = Clock::now();
    res.faces_before_cleanup = m.tris.size();
    res.faces_pinch_removed = split_pinched_vertices(m);
    std::vector<uint32_t> label;
    std::size_t nc = face_components(m, label);
    res.components_before = nc;
    std::vector<std::size_t> size(nc, 0);
    for (uint32_t l : label) ++size[l];
    std::size_t largest = nc ? std::size_t(std::max_element(size.begin(), size.end()) - size.begin()) : 0;
    std::vector<char> keep(nc, 0);
    for (std::size_t c = 0; c < nc; ++c)
      keep[c] = c == largest || (params.keep_components_above > 0 && size[c] > params.keep_components_above);
    TriangleSoup out;
    std::vector<uint32_t> id(m.positions.size(), UINT32_MAX);
    for (std::size_t f = 0; f < m.tris.size(); ++f) {
      if (!keep[label[f]]) {
        ++res.faces_dropped;
        continue;
      }
      Tri t;
      for (int k = 0; k < 3; ++k) {
        uint32_t v = m.tris[f][k];
        if (id[v] == UINT32_MAX) {
          id[v] = uint32_t(out.positions.size());
          out.positions.push_back(m.positions[v]);
        }
        t[k] = id[v];
      }
      out.triangles.push_back(t);
    }
    for (std::size_t c = 0; c < nc; ++c) res.components_dropped += !keep[c];
    m = McMesh();
    res.faces = out.num_faces();
    res.vertices = out.positions.size();
    if (params.halfedge_mesh)
      res.mesh = mesh_from_soup(out);
    else
      res.soup = std::move(out);
    res.seconds_cleanup = std::chrono::duration<double>(Clock::now() - t0).count();
  });
  release_free_memory();
  if (res.faces == 0 && res.warnings.empty())
    res.warnings.push_back("remesh: no surface was extracted (is the voxel size far larger than the input?)");
  if (res.components_dropped > 0)
    log_verbose("remesh: dropped " + std::to_string(res.components_dropped) + " components (" +
                std::to_string(res.faces_dropped) + " faces)");
  return res;
}

}  // namespace owt
