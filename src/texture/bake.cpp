/// Bake: rasterises the destination triangles in UV space (texel centres), casts for every
/// covered texel two rays along the face normal into the source (RayCaster, Embree), samples
/// the source texture bilinearly at the nearest hit, then dilates the gutters. Rows of a page
/// are processed in bands of 32 in parallel (TBB); faces are binned by band first.
/// Also: retexture() (the whole stage) and write_textured_mesh().
#include "texture/texture_internal.hpp"

#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/log.hpp>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_group.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <memory>

namespace owt {
namespace {

constexpr int kBand = 32;
constexpr std::size_t kBatch = 256;

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

void check_bake_inputs(const TriangleSoup& dst, const std::vector<std::array<int, 2>>& page_sizes) {
  const std::size_t nf = dst.num_faces();
  if (!dst.has_uvs() || dst.corner_uvs.size() != 3 * nf) throw UsageError("bake: destination has no per-corner UVs");
  if (dst.face_material.size() != nf) throw UsageError("bake: destination has no per-face page index");
  for (const auto& ps : page_sizes)
    if (ps[0] <= 0 || ps[1] <= 0 || ps[0] > 32768 || ps[1] > 32768) throw UsageError("bake: bad page size");
  for (const Tri& t : dst.triangles)
    for (uint32_t v : t)
      if (v >= dst.num_vertices()) throw UsageError("bake: destination has an out-of-range vertex index");
}

/// Unit normal per destination face (float: it only aims the rays).
std::vector<Vec3> face_normals(const TriangleSoup& dst, tbb::task_arena& arena) {
  const std::size_t nf = dst.num_faces();
  std::vector<Vec3> fnormal(nf);
  arena.execute([&] {
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 4096), [&](const tbb::blocked_range<std::size_t>& r) {
      for (std::size_t f = r.begin(); f != r.end(); ++f)
        fnormal[f] = normalized(triangle_area_vector(dst.corner(f, 0), dst.corner(f, 1), dst.corner(f, 2)));
    });
  });
  return fnormal;
}

/// The faces of page `p` (height H texels) per row band of kBand rows: binned in parallel over
/// face ranges, merged in face order.
std::vector<std::vector<uint32_t>> faces_by_band(const TriangleSoup& dst, std::size_t p, int H, tbb::task_arena& arena) {
  const std::size_t nf = dst.num_faces();
  const int nbands = (H + kBand - 1) / kBand;
  std::vector<std::vector<uint32_t>> band_faces(static_cast<std::size_t>(nbands));
  const std::size_t chunk = 1 << 16, nchunks = (nf + chunk - 1) / chunk;
  std::vector<std::vector<std::pair<int, uint32_t>>> part(nchunks);  // (band, face)
  arena.execute([&] {
    tbb::parallel_for(std::size_t(0), nchunks, [&](std::size_t c) {
      for (std::size_t f = c * chunk; f < std::min(nf, (c + 1) * chunk); ++f) {
        if (dst.face_material[f] != int32_t(p)) continue;
        double y0 = INFINITY, y1 = -INFINITY;
        for (int k = 0; k < 3; ++k) {
          double Y = (1.0 - dst.corner_uvs[3 * f + k].v) * H;
          y0 = std::min(y0, Y), y1 = std::max(y1, Y);
        }
        if (!(y1 >= 0 && y0 <= H)) continue;
        int b0 = std::max(0, int(std::floor(y0)) / kBand), b1 = std::min(nbands - 1, int(std::floor(y1)) / kBand);
        for (int b = b0; b <= b1; ++b) part[c].push_back({b, uint32_t(f)});
      }
    });
  });
  for (auto& pc : part)
    for (auto& [b, f] : pc) band_faces[std::size_t(b)].push_back(f);
  return band_faces;
}

/// Per-thread scratch of a band (texel -> face, barycentrics) and of a ray batch.
struct Scratch {
  std::vector<int32_t> face;
  std::vector<std::array<float, 2>> bary;
  std::vector<uint32_t> idx;
  std::vector<Vec3> pts, nrm;
  std::vector<RayHit> hit;
};

/// Rasterises `faces` in UV space over rows [row0, row1) of a W x H page: per texel of the band
/// (row-major from row0) the face covering its centre (-1 = none) and its barycentrics.
void rasterize_band(const TriangleSoup& dst, const std::vector<uint32_t>& faces, int W, int H, int row0, int row1,
                    std::vector<int32_t>& face, std::vector<std::array<float, 2>>& bary) {
  face.assign(std::size_t(W) * (row1 - row0), -1);
  bary.resize(face.size());
  for (uint32_t f : faces) {
    double X[3], Y[3];
    for (int k = 0; k < 3; ++k) {
      X[k] = dst.corner_uvs[3 * f + k].u * double(W);
      Y[k] = (1.0 - dst.corner_uvs[3 * f + k].v) * double(H);
    }
    double area = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0]);
    if (!(std::fabs(area) > 1e-12)) continue;
    double inv = 1.0 / area;
    int xa = std::max(0, int(std::floor(std::min({X[0], X[1], X[2]}) - 0.5)));
    int xb = std::min(W - 1, int(std::ceil(std::max({X[0], X[1], X[2]}) - 0.5)));
    int ya = std::max(row0, int(std::floor(std::min({Y[0], Y[1], Y[2]}) - 0.5)));
    int yb = std::min(row1 - 1, int(std::ceil(std::max({Y[0], Y[1], Y[2]}) - 0.5)));
    const double eps = -1e-6;
    // Barycentrics are affine in the texel position: step them along the row.
    const double d1x = (Y[2] - Y[0]) * inv, d2x = -(Y[1] - Y[0]) * inv;
    for (int y = ya; y <= yb; ++y) {
      double px = xa + 0.5, py = y + 0.5;
      double w1 = ((px - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (py - Y[0])) * inv;
      double w2 = ((X[1] - X[0]) * (py - Y[0]) - (px - X[0]) * (Y[1] - Y[0])) * inv;
      std::size_t i = std::size_t(y - row0) * W + xa;
      for (int x = xa; x <= xb; ++x, ++i, w1 += d1x, w2 += d2x) {
        if (w1 < eps || w2 < eps || 1.0 - w1 - w2 < eps) continue;
        face[i] = int32_t(f);
        bary[i] = {float(w1), float(w2)};
      }
    }
  }
}

/// What bake_band needs besides the band: the destination, its face normals, the source and
/// its ray caster, the parameters and the ray reach.
struct BakeInputs {
  const TriangleSoup& dst;
  const std::vector<Vec3>& fnormal;
  const Source& src;
  const RayCaster& caster;
  const TextureParams& params;
  double dist;
};

/// Bakes rows [row0, row1) of page `img`: background, then for every texel covered by one of
/// `faces` two rays along the face normal, the source texture sampled at the nearest hit
/// (`mask` set there). Rays go in batches of texels in row order (neighbouring rays, coherent
/// packets). Adds the covered texels and the hits to `texels` / `hits`.
void bake_band(const BakeInputs& in, const std::vector<uint32_t>& faces, int row0, int row1, Image& img,
               std::vector<uint8_t>& mask, Scratch& sc, std::atomic<std::size_t>& texels,
               std::atomic<std::size_t>& hits) {
  const TriangleSoup& dst = in.dst;
  const TextureParams& params = in.params;
  const int W = img.width, H = img.height;
  // Background for the band's rows (written here so the page is touched in parallel).
  {
    uint8_t* row = img.pixels.data() + std::size_t(row0) * W * 3;
    for (std::size_t i = 0; i < std::size_t(W) * (row1 - row0); ++i)
      for (int c = 0; c < 3; ++c) row[3 * i + c] = params.background[c];
  }
  rasterize_band(dst, faces, W, H, row0, row1, sc.face, sc.bary);
  const std::vector<int32_t>& face = sc.face;
  sc.idx.clear();
  sc.pts.clear();
  sc.nrm.clear();
  sc.hit.resize(kBatch);
  std::size_t local_texels = 0, local_hits = 0;
  auto flush = [&] {
    in.caster.nearest_both_ways(sc.pts.data(), sc.nrm.data(), sc.pts.size(), in.dist, params.packets, sc.hit.data());
    for (std::size_t j = 0; j < sc.pts.size(); ++j) {
      const RayHit& h = sc.hit[j];
      if (h.face < 0) continue;
      auto c = sample_texture(in.src.soup(), in.src.textures(), std::size_t(h.face),
                              {1.0 - double(h.b1) - double(h.b2), double(h.b1), double(h.b2)});
      std::size_t gi = sc.idx[j] + std::size_t(row0) * W;
      uint8_t* px = img.pixels.data() + 3 * gi;
      for (int k = 0; k < 3; ++k) px[k] = uint8_t(std::clamp(c[k], 0.f, 1.f) * 255.f + 0.5f);
      mask[gi] = 1;
      ++local_hits;
    }
    sc.idx.clear();
    sc.pts.clear();
    sc.nrm.clear();
  };
  for (std::size_t i = 0; i < face.size(); ++i) {
    if (face[i] < 0) continue;
    std::size_t f = std::size_t(face[i]);
    double b1 = sc.bary[i][0], b2 = sc.bary[i][1], b0 = 1.0 - b1 - b2;
    sc.idx.push_back(uint32_t(i));
    sc.pts.push_back(dst.corner(f, 0) * b0 + dst.corner(f, 1) * b1 + dst.corner(f, 2) * b2);
    sc.nrm.push_back(in.fnormal[f]);
    ++local_texels;
    if (sc.pts.size() == kBatch) flush();
  }
  if (!sc.pts.empty()) flush();
  texels += local_texels;
  hits += local_hits;
}

}  // namespace

std::vector<Image> bake(const TriangleSoup& dst, const std::vector<std::array<int, 2>>& page_sizes,
                        const Source& src, const TextureParams& params, BakeStats* stats_out) {
  auto t0 = std::chrono::steady_clock::now();
  check_bake_inputs(dst, page_sizes);
  const double dist = params.ray_distance > 0 ? params.ray_distance : 4.0 * params.texel_size + 0.25;

  tbb::task_arena arena(tex::thread_count(params.threads));
  BakeStats stats;
  // The source's one BVH (built on the first bake of the run, shared afterwards).
  const RayCaster& caster = src.caster();
  stats.seconds_bvh = seconds_since(t0);
  const std::vector<Vec3> fnormal = face_normals(dst, arena);
  const BakeInputs in{dst, fnormal, src, caster, params, dist};
  std::vector<Image> pages(page_sizes.size());
  std::atomic<std::size_t> texels{0}, hits{0};
  tbb::enumerable_thread_specific<Scratch> scratch;
  double seconds_dilate = 0;
  for (std::size_t p = 0; p < pages.size(); ++p) {
    const int W = page_sizes[p][0], H = page_sizes[p][1];
    Image& img = pages[p];
    img.width = W;
    img.height = H;
    img.channels = 3;
    img.pixels.resize(std::size_t(W) * H * 3);
    std::vector<uint8_t> mask(std::size_t(W) * H, 0);
    const std::vector<std::vector<uint32_t>> band_faces = faces_by_band(dst, p, H, arena);
    arena.execute([&] {
      tbb::parallel_for(0, int(band_faces.size()), [&](int b) {
        const int row0 = b * kBand, row1 = std::min(H, row0 + kBand);
        bake_band(in, band_faces[std::size_t(b)], row0, row1, img, mask, scratch.local(), texels, hits);
      });
    });
    auto td = std::chrono::steady_clock::now();
    arena.execute([&] { stats.texels_dilated += tex::dilate(img, mask, params.gutter + 2); });
    seconds_dilate += seconds_since(td);
  }
  stats.seconds_dilate = seconds_dilate;
  stats.texels = texels;
  stats.texels_hit = hits;
  stats.rays = 2 * stats.texels;
  stats.seconds = seconds_since(t0);
  if (stats_out) *stats_out = stats;
  return pages;
}

TexturedMesh retexture(const TriangleSoup& destination, const Source& source, const TextureParams& params,
                       const std::vector<int32_t>* face_segment, const FaceAdjacency* adjacency) {
  if (destination.num_faces() == 0) throw UsageError("texture: the destination mesh has no faces");
  TexturedMesh out;
  auto t0 = std::chrono::steady_clock::now();
  std::vector<std::array<int, 2>> sizes;
  out.soup = make_atlas_uvs(destination, params, face_segment, &sizes, &out.charts, &out.charts_split,
                            &out.seconds_charts, &out.seconds_pack, adjacency);
  out.seconds_param = seconds_since(t0);
  out.pages = bake(out.soup, sizes, source, params, &out.bake);
  double total = 0;
  for (auto& s : sizes) total += double(s[0]) * s[1];
  out.atlas_fill = total > 0 ? double(out.bake.texels) / total : 0;
  const BakeStats& b = out.bake;
  log_verbose("texture: atlas " + std::to_string(out.charts) + " charts (" + std::to_string(out.charts_split) +
              " splits), " + std::to_string(sizes.size()) + " pages, fill " + std::to_string(out.atlas_fill) + ", " +
              std::to_string(out.seconds_param) + " s (charts " + std::to_string(out.seconds_charts) + " s, packing " +
              std::to_string(out.seconds_pack) + " s)");
  log_verbose("texture: bake " + std::to_string(b.texels) + " texels in " + std::to_string(b.seconds) + " s (" +
              std::to_string(b.seconds > 0 ? double(b.texels) / b.seconds * 1e-6 : 0.0) + " M texels/s; BVH " +
              std::to_string(b.seconds_bvh) + " s, dilation " + std::to_string(b.seconds_dilate) + " s), coverage " +
              std::to_string(b.coverage()));
  return out;
}

void write_textured_mesh(TexturedMesh& mesh, const std::string& dir, const std::string& stem,
                         const std::string& extras_json, const Vec3& offset) {
  namespace fs = std::filesystem;
  fs::create_directories(dir);
  if (mesh.pages.size() != mesh.soup.materials.size())
    throw UsageError("write_textured_mesh: pages and materials differ in number");
  // Pages are PNG-encoded in parallel (zlib dominates the write of a multi-page atlas); then the
  // OBJ (whose MTL refers to the PNGs) and the GLB (which embeds them) are written side by side.
  std::vector<std::string> paths(mesh.pages.size());
  for (std::size_t p = 0; p < mesh.pages.size(); ++p)
    paths[p] = (fs::absolute(fs::path(dir)) / (stem + "_atlas" + std::to_string(p) + ".png")).lexically_normal().string();
  for (std::size_t p = 0; p < mesh.pages.size(); ++p) {
    mesh.soup.materials[p].name = stem + "_atlas" + std::to_string(p);
    mesh.soup.materials[p].texture_path = paths[p];
    mesh.soup.materials[p].texture_data.reset();
  }
  tbb::parallel_for(std::size_t(0), mesh.pages.size(), [&](std::size_t p) { write_image(paths[p], mesh.pages[p]); });
  tbb::task_group writers;
  writers.run([&] { write_obj((fs::path(dir) / (stem + ".obj")).string(), mesh.soup); });
  write_glb((fs::path(dir) / (stem + ".glb")).string(), mesh.soup, extras_json, offset);
  writers.wait();
}

}  // namespace owt
