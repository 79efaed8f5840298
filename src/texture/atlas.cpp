/// Atlas construction: charts (charts.cpp) -> per chart the plane projection, or LSCM when that
/// distorts too much (lscm.cpp), normalised to metres, checked for flips / block stretch / page
/// size and split when needed (large charts before any solve) -> rotated to a small bounding
/// box -> packed (pack.cpp) -> per-corner UVs with face_material = page.
#include "core/hash.hpp"
#include "texture/texture_internal.hpp"

#include <owt/error.hpp>

#include <owt/log.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>

namespace owt {
namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

struct ChartUV {
  std::vector<uint32_t> faces;
  std::vector<std::array<double, 2>> uv;  ///< per corner, in texels relative to the chart's rectangle
  int w = 0, h = 0;                        ///< rectangle incl. gutters
  bool ok = false;
  int why = 0;  ///< 0 accepted, 1 flipped, 2 stretched, 3 larger than a page, 4 too many faces to solve
  bool solved = false;  ///< LSCM (true) or the plane projection (false)
};

/// Splits `faces` in two halves at the median of the face centroids along their main axis.
std::vector<std::vector<uint32_t>> split_chart(const TriangleSoup& mesh, const std::vector<uint32_t>& faces) {
  std::vector<Vec3> c(faces.size());
  Vec3 mean{0, 0, 0};
  for (std::size_t i = 0; i < faces.size(); ++i) {
    c[i] = (mesh.corner(faces[i], 0) + mesh.corner(faces[i], 1) + mesh.corner(faces[i], 2)) / 3.0;
    mean += c[i];
  }
  mean = mean / double(faces.size());
  // Main axis by power iteration on the covariance.
  double C[3][3] = {};
  for (auto& p : c) {
    Vec3 d = p - mean;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) C[a][b] += d[a] * d[b];
  }
  Vec3 ax{1, 0.7, 0.3};
  for (int it = 0; it < 30; ++it) {
    Vec3 n{C[0][0] * ax.x + C[0][1] * ax.y + C[0][2] * ax.z, C[1][0] * ax.x + C[1][1] * ax.y + C[1][2] * ax.z,
           C[2][0] * ax.x + C[2][1] * ax.y + C[2][2] * ax.z};
    if (norm(n) == 0) break;
    ax = normalized(n);
  }
  std::vector<std::pair<double, uint32_t>> key(faces.size());
  for (std::size_t i = 0; i < faces.size(); ++i) key[i] = {dot(c[i] - mean, ax), faces[i]};
  std::size_t half = key.size() / 2;
  std::nth_element(key.begin(), key.begin() + std::ptrdiff_t(half), key.end());
  std::vector<std::vector<uint32_t>> out(2);
  for (std::size_t i = 0; i < key.size(); ++i) out[i < half ? 0 : 1].push_back(key[i].second);
  return out;
}

/// Edge-connected pieces of a face set.
std::vector<std::vector<uint32_t>> connected_pieces(const std::vector<uint32_t>& faces,
                                                    const std::vector<std::array<int32_t, 3>>& adj,
                                                    std::vector<int32_t>& scratch) {
  for (std::size_t i = 0; i < faces.size(); ++i) scratch[faces[i]] = int32_t(i);
  std::vector<char> seen(faces.size(), 0);
  std::vector<std::vector<uint32_t>> out;
  std::vector<uint32_t> stack;
  for (std::size_t s = 0; s < faces.size(); ++s) {
    if (seen[s]) continue;
    out.emplace_back();
    seen[s] = 1;
    stack.assign(1, uint32_t(s));
    while (!stack.empty()) {
      uint32_t i = stack.back();
      stack.pop_back();
      out.back().push_back(faces[i]);
      for (int32_t g : adj[faces[i]]) {
        if (g < 0 || scratch[g] < 0) continue;
        uint32_t j = uint32_t(scratch[g]);
        if (j < faces.size() && faces[j] == uint32_t(g) && !seen[j]) {
          seen[j] = 1;
          stack.push_back(j);
        }
      }
    }
  }
  for (uint32_t f : faces) scratch[f] = -1;
  return out;
}

/// Acceptance check of a chart's UVs (per corner, metres-like units): mirrors them when the
/// chart came out clockwise and returns the scale that makes the UV area equal the 3D area, a
/// flipped flag and the area-weighted 95th percentile of the area stretch max(r, 1/r), r being
/// measured over blocks of `block` metres of the scaled UV plane (per face when block <= 0).
/// Blocks average out the voxel-scale normal noise of remeshed surfaces, which a per-face
/// stretch reads as distortion although the texel density at block scale is uniform.
struct UVCheck {
  double scale = 1;
  bool flipped = false;
  double p95 = 1;
};

UVCheck check_uvs(const std::vector<double>& a3, double s3, std::vector<std::array<double, 2>>& uv, double block) {
  UVCheck out;
  const std::size_t n = a3.size();
  std::vector<double> auv(n);
  double suv = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const auto &A = uv[3 * i], &B = uv[3 * i + 1], &C = uv[3 * i + 2];
    auv[i] = 0.5 * ((B[0] - A[0]) * (C[1] - A[1]) - (C[0] - A[0]) * (B[1] - A[1]));
    suv += auv[i];
  }
  if (suv < 0) {  // mirrored: flip u
    for (auto& q : uv) q[0] = -q[0];
    for (auto& a : auv) a = -a;
    suv = -suv;
  }
  out.scale = (suv > 0 && s3 > 0) ? std::sqrt(s3 / suv) : 1.0;
  const double s2 = out.scale * out.scale;
  const double tiny = 1e-12 * (s3 / double(n) + 1e-300);
  for (std::size_t i = 0; i < n; ++i)
    if (a3[i] > tiny && auv[i] <= 0) {
      out.flipped = true;
      return out;
    }
  // (stretch, 3D area) per face or per block.
  std::vector<std::pair<double, double>> stretch;
  if (block > 0) {
    const double inv = 1.0 / (block / out.scale);  // block side in unscaled UV units
    std::vector<std::pair<uint64_t, uint32_t>> key(n);
    for (std::size_t i = 0; i < n; ++i) {
      double cu = (uv[3 * i][0] + uv[3 * i + 1][0] + uv[3 * i + 2][0]) / 3.0;
      double cv = (uv[3 * i][1] + uv[3 * i + 1][1] + uv[3 * i + 2][1]) / 3.0;
      auto q = [&](double x) { return uint32_t(uint64_t(int64_t(std::floor(x * inv)) + (int64_t(1) << 31))); };
      key[i] = {hash_detail::pack_pair(q(cu), q(cv)), uint32_t(i)};
    }
    std::sort(key.begin(), key.end());
    for (std::size_t i = 0; i < n;) {
      std::size_t j = i;
      double sa3 = 0, sauv = 0;
      for (; j < n && key[j].first == key[i].first; ++j) sa3 += a3[key[j].second], sauv += auv[key[j].second];
      if (sa3 > tiny) {
        double r = sauv * s2 / sa3;
        stretch.push_back({r > 0 ? std::max(r, 1.0 / r) : 1e30, sa3});
      }
      i = j;
    }
  } else {
    stretch.reserve(n);
    for (std::size_t i = 0; i < n; ++i) {
      if (a3[i] <= tiny) continue;
      double r = auv[i] * s2 / a3[i];
      stretch.push_back({std::max(r, 1.0 / r), a3[i]});
    }
  }
  if (!stretch.empty()) {
    std::sort(stretch.begin(), stretch.end());
    double acc = 0;
    out.p95 = stretch.back().first;
    for (auto& st : stretch) {
      acc += st.second;
      if (acc >= 0.95 * s3) {
        out.p95 = st.first;
        break;
      }
    }
  }
  return out;
}

/// Parameterisation and acceptance checks of one chart: the orthographic projection onto the
/// chart's mean plane first (exact for planar charts, no solve); when it distorts too much,
/// LSCM, unless the chart has more than max_chart_faces faces (then it is split before any
/// solve). Then texel units, rotation to a small rectangle, gutters.
void parameterize(const TriangleSoup& mesh, const std::vector<uint32_t>& weld, const TextureParams& p, ChartUV& c) {
  const std::size_t n = c.faces.size();
  std::vector<double> a3(n);
  double s3 = 0;
  for (std::size_t i = 0; i < n; ++i) {
    a3[i] = triangle_area(mesh.corner(c.faces[i], 0), mesh.corner(c.faces[i], 1), mesh.corner(c.faces[i], 2));
    s3 += a3[i];
  }
  // A chart whose area alone exceeds a page cannot fit: split it without flattening it.
  if (n > 1 && s3 / (p.texel_size * p.texel_size) > double(p.page_size) * double(p.page_size)) {
    c.ok = false;
    c.why = 3;
    return;
  }
  const double block = p.stretch_block * p.texel_size;
  auto accepted = [&](const UVCheck& ck) { return !ck.flipped && ck.p95 <= 1.0 + p.max_stretch; };
  c.uv = tex::project_chart(mesh, weld, c.faces);
  UVCheck ck = check_uvs(a3, s3, c.uv, block);
  c.solved = false;
  if (n > 1 && !accepted(ck)) {
    if (p.max_chart_faces > 0 && n > std::size_t(p.max_chart_faces)) {
      c.ok = false;
      c.why = 4;
      return;
    }
    c.uv = tex::lscm_chart(mesh, weld, c.faces);
    ck = check_uvs(a3, s3, c.uv, block);
    c.solved = true;
  }
  const bool flipped = ck.flipped, too_stretched = !flipped && ck.p95 > 1.0 + p.max_stretch;
  const double scale = ck.scale;
  // Texel units, rotated to the smallest bounding rectangle (5° steps).
  const double k = scale / p.texel_size;
  for (auto& q : c.uv) q = {q[0] * k, q[1] * k};
  double best_area = INFINITY, best_ang = 0;
  for (int step = 0; step < 18; ++step) {
    double ang = step * M_PI / 36.0, ca = std::cos(ang), sa = std::sin(ang);
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (auto& q : c.uv) {
      double x = ca * q[0] - sa * q[1], y = sa * q[0] + ca * q[1];
      x0 = std::min(x0, x), x1 = std::max(x1, x), y0 = std::min(y0, y), y1 = std::max(y1, y);
    }
    double area = (x1 - x0 + 1) * (y1 - y0 + 1);
    if (area < best_area) best_area = area, best_ang = ang;
  }
  double ca = std::cos(best_ang), sa = std::sin(best_ang);
  double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
  for (auto& q : c.uv) {
    q = {ca * q[0] - sa * q[1], sa * q[0] + ca * q[1]};
    x0 = std::min(x0, q[0]), x1 = std::max(x1, q[0]), y0 = std::min(y0, q[1]), y1 = std::max(y1, q[1]);
  }
  const double g = p.gutter + 0.5;
  for (auto& q : c.uv) q = {q[0] - x0 + g, q[1] - y0 + g};
  c.w = int(std::ceil(x1 - x0)) + 1 + 2 * p.gutter;
  c.h = int(std::ceil(y1 - y0)) + 1 + 2 * p.gutter;
  bool too_big = std::max(c.w, c.h) > p.page_size;
  c.ok = n <= 1 || !(flipped || too_stretched || too_big);
  c.why = c.ok ? 0 : flipped ? 1 : too_stretched ? 2 : 3;
}

}  // namespace

TriangleSoup make_atlas_uvs(const TriangleSoup& mesh, const TextureParams& params, const std::vector<int32_t>* face_segment,
                            std::vector<std::array<int, 2>>* page_sizes, std::size_t* charts_out,
                            std::size_t* splits_out, double* seconds_charts, double* seconds_pack,
                            const FaceAdjacency* adjacency) {
  if (!(params.texel_size > 0) || !std::isfinite(params.texel_size)) throw UsageError("texture: texel size must be > 0");
  if (params.page_size < 64 || params.page_size > 32768) throw UsageError("texture: page size must be in [64, 32768]");
  if (params.gutter < 1 || params.gutter > 64) throw UsageError("texture: gutter must be in [1, 64] texels");
  if (!(params.max_stretch > 0)) throw UsageError("texture: max stretch must be > 0");
  if (!(params.stretch_block >= 0) || !std::isfinite(params.stretch_block))
    throw UsageError("texture: stretch block must be >= 0 texels");
  if (params.max_chart_faces < 0) throw UsageError("texture: max chart faces must be >= 0");
  const std::size_t nf = mesh.num_faces();
  for (const Tri& t : mesh.triangles)
    for (uint32_t v : t)
      if (v >= mesh.num_vertices()) throw UsageError("texture: destination has an out-of-range vertex index");

  auto t_charts = std::chrono::steady_clock::now();
  const std::vector<uint32_t> weld = tex::weld_exact(mesh, nullptr);
  FaceAdjacency built;
  if (!adjacency) built = face_adjacency(mesh, &weld, params.threads);
  const FaceAdjacency& adj = adjacency ? *adjacency : built;
  std::vector<int32_t> chart = tex::make_charts(mesh, weld, adj, params, face_segment);
  if (seconds_charts) *seconds_charts = seconds_since(t_charts);
  log_verbose("texture: " + std::to_string(nf) + " faces, charts in " + std::to_string(seconds_since(t_charts)) + " s");
  int32_t nchart = 0;
  for (int32_t c : chart) nchart = std::max(nchart, c + 1);
  std::vector<ChartUV> pending(static_cast<std::size_t>(nchart)), done;
  for (std::size_t f = 0; f < nf; ++f) pending[std::size_t(chart[f])].faces.push_back(uint32_t(f));
  std::size_t splits = 0;
  std::vector<int32_t> scratch(nf, -1);
  tbb::task_arena arena(tex::thread_count(params.threads));
  for (int round = 0; !pending.empty(); ++round) {
    auto t_round = std::chrono::steady_clock::now();
    Progress progress("texture: charts, round " + std::to_string(round + 1), pending.size());
    arena.execute([&] {
      tbb::parallel_for(std::size_t(0), pending.size(), [&](std::size_t i) {
        parameterize(mesh, weld, params, pending[i]);
        progress.advance();
      });
    });
    progress.done();
    {
      std::size_t mx = 0, nok = 0, tot = 0, solved = 0, why[5] = {0, 0, 0, 0, 0};
      for (auto& c : pending)
        mx = std::max(mx, c.faces.size()), nok += c.ok, tot += c.faces.size(), ++why[c.why], solved += c.solved;
      log_verbose("texture: round " + std::to_string(round + 1) + ": " + std::to_string(pending.size()) + " charts (" +
                  std::to_string(tot) + " faces, largest " + std::to_string(mx) + "), " + std::to_string(solved) +
                  " by LSCM, accepted " + std::to_string(nok) + "; split: " + std::to_string(why[1]) + " flipped, " +
                  std::to_string(why[2]) + " stretched, " + std::to_string(why[3]) + " larger than a page, " +
                  std::to_string(why[4]) + " too large to solve; " + std::to_string(seconds_since(t_round)) + " s");
    }
    std::vector<ChartUV> next;
    for (auto& c : pending) {
      if (c.ok || round >= 24) {
        if (std::max(c.w, c.h) > params.page_size)
          throw UsageError("texture: a triangle is larger than a page at this texel size (use a larger --texel or --page-size)");
        done.push_back(std::move(c));
        continue;
      }
      ++splits;
      for (auto& half : split_chart(mesh, c.faces))
        for (auto& piece : connected_pieces(half, adj, scratch)) {
          ChartUV n;
          n.faces = std::move(piece);
          next.push_back(std::move(n));
        }
    }
    pending.swap(next);
  }

  auto t_pack = std::chrono::steady_clock::now();
  std::vector<std::array<int, 2>> sizes(done.size());
  for (std::size_t i = 0; i < done.size(); ++i) sizes[i] = {done[i].w, done[i].h};
  std::vector<std::array<int, 2>> used;
  auto placed = tex::pack_rectangles(sizes, params.page_size, &used);
  if (seconds_pack) *seconds_pack = seconds_since(t_pack);
  std::vector<std::array<int, 2>> pages(used.size());
  for (std::size_t p = 0; p < used.size(); ++p) {
    if (params.crop_pages)
      pages[p] = {std::max(4, (used[p][0] + 3) / 4 * 4), std::max(4, (used[p][1] + 3) / 4 * 4)};
    else
      pages[p] = {params.page_size, params.page_size};
  }

  TriangleSoup out;
  out.positions = mesh.positions;
  out.triangles = mesh.triangles;
  out.corner_uvs.assign(3 * nf, Vec2f{0, 0});
  out.face_material.assign(nf, 0);
  for (std::size_t i = 0; i < done.size(); ++i) {
    const ChartUV& c = done[i];
    const tex::PackedRect& r = placed[i];
    if (r.page < 0) throw UsageError("texture: a chart does not fit a page");
    const double W = pages[std::size_t(r.page)][0], H = pages[std::size_t(r.page)][1];
    for (std::size_t j = 0; j < c.faces.size(); ++j) {
      uint32_t f = c.faces[j];
      out.face_material[f] = r.page;
      for (int k = 0; k < 3; ++k) {
        const auto& q = c.uv[3 * j + k];
        // Y runs down the image and v up: the reflections keep UV triangles counter-clockwise.
        double X = r.rotated ? r.x + q[1] : r.x + q[0];
        double Y = r.rotated ? r.y + q[0] : r.y + (c.h - q[1]);
        out.corner_uvs[3 * f + k] = {float(X / W), float(1.0 - Y / H)};
      }
    }
  }
  for (std::size_t p = 0; p < pages.size(); ++p) {
    Material m;
    m.name = "atlas" + std::to_string(p);
    out.materials.push_back(m);
  }
  if (page_sizes) *page_sizes = pages;
  if (charts_out) *charts_out = done.size();
  if (splits_out) *splits_out = splits;
  return out;
}

}  // namespace owt
