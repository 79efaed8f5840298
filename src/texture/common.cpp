/// Texture module helpers: texture decoding and bilinear sampling, gutter dilation, exact vertex
/// welding, and the texture quality score (PSNR / MAE / coverage).
#include "texture/texture_internal.hpp"

#include <owt/error.hpp>
#include <owt/image.hpp>
#include <owt/limits.hpp>

#include <random>

#include <tbb/blocked_range.h>
#include <tbb/info.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <random>
#include <unordered_map>

namespace owt {
namespace tex {

int thread_count(int threads) {
  if (threads > 0) return threads;
  return std::max(1, tbb::info::default_concurrency());
}

std::array<float, 3> sample_bilinear(const Image& img, float u, float v) {
  if (img.empty() || img.width <= 0 || img.height <= 0) return {0.5f, 0.5f, 0.5f};
  if (!std::isfinite(u) || !std::isfinite(v)) return {0.5f, 0.5f, 0.5f};
  float x = u * float(img.width) - 0.5f, y = (1.0f - v) * float(img.height) - 0.5f;
  x = std::clamp(x, 0.0f, float(img.width - 1));
  y = std::clamp(y, 0.0f, float(img.height - 1));
  int x0 = int(x), y0 = int(y);
  int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
  float fx = x - float(x0), fy = y - float(y0);
  const uint8_t* a = img.at(x0, y0);
  const uint8_t* b = img.at(x1, y0);
  const uint8_t* c = img.at(x0, y1);
  const uint8_t* d = img.at(x1, y1);
  std::array<float, 3> out{};
  for (int k = 0; k < 3; ++k) {
    int ch = img.channels >= 3 ? k : 0;
    float top = float(a[ch]) + (float(b[ch]) - float(a[ch])) * fx;
    float bot = float(c[ch]) + (float(d[ch]) - float(c[ch])) * fx;
    out[k] = (top + (bot - top) * fy) * (1.0f / 255.0f);
  }
  return out;
}

std::size_t dilate(Image& img, std::vector<uint8_t>& mask, int passes) {
  const int W = img.width, H = img.height, C = img.channels;
  if (W <= 0 || H <= 0) return 0;
  passes = std::clamp(passes, 0, 250);
  // mask: 0 empty, 1 filled on entry, p + 2 filled by pass p. Pass p reads only texels with mask
  // in [1, p + 1] and writes only texels with mask 0 (each its own), so the rows of one pass run
  // in parallel and the result equals the serial Jacobi passes. Rows without a filled texel in
  // their 3-row neighbourhood, and full rows, are skipped.
  std::vector<uint8_t> has(std::size_t(H), 0), full(std::size_t(H), 0);
  tbb::parallel_for(tbb::blocked_range<int>(0, H, 16), [&](const tbb::blocked_range<int>& r) {
    for (int y = r.begin(); y != r.end(); ++y) {
      const uint8_t* m = mask.data() + std::size_t(y) * W;
      int n = 0;
      for (int x = 0; x < W; ++x) n += m[x] != 0;
      has[std::size_t(y)] = n > 0;
      full[std::size_t(y)] = n == W;
    }
  });
  std::atomic<std::size_t> filled{0};
  std::vector<uint8_t> has_next(std::size_t(H), 0);
  for (int pass = 0; pass < passes; ++pass) {
    const uint8_t top = uint8_t(pass + 1), mine = uint8_t(pass + 2);
    std::atomic<std::size_t> pass_filled{0};
    tbb::parallel_for(tbb::blocked_range<int>(0, H, 8), [&](const tbb::blocked_range<int>& r) {
      std::size_t local = 0;
      std::vector<uint8_t> near;
      for (int y = r.begin(); y != r.end(); ++y) {
        has_next[std::size_t(y)] = has[std::size_t(y)];
        if (full[std::size_t(y)]) continue;
        if (!(has[std::size_t(y)] || (y > 0 && has[std::size_t(y - 1)]) || (y + 1 < H && has[std::size_t(y + 1)]))) continue;
        uint8_t* m = mask.data() + std::size_t(y) * W;
        // near[x + 1] != 0: some texel of column x in rows y-1..y+1 is set (a cheap filter; the
        // exact test below also excludes texels filled in this pass).
        // Built only for rows with many empty texels (sparse pages); mostly filled rows skip it.
        int empty = 0;
        for (int x = 0; x < W; ++x) empty += m[x] == 0;
        near.assign(std::size_t(W) + 2, empty > W / 4 ? 0 : 1);
        for (int dy = -1; dy <= 1 && empty > W / 4; ++dy) {
          if (y + dy < 0 || y + dy >= H) continue;
          const uint8_t* mr = mask.data() + std::size_t(y + dy) * W;
          for (int x = 0; x < W; ++x) near[std::size_t(x) + 1] |= mr[x];
        }
        int row_new = 0, row_full = 1;
        for (int x = 0; x < W; ++x) {
          if (m[x] != 0) continue;
          if (!(near[std::size_t(x)] | near[std::size_t(x) + 1] | near[std::size_t(x) + 2])) {
            row_full = 0;
            continue;
          }
          int sum[4] = {0, 0, 0, 0}, n = 0;
          for (int dy = -1; dy <= 1; ++dy) {
            int ny = y + dy;
            if (ny < 0 || ny >= H) continue;
            const uint8_t* mr = mask.data() + std::size_t(ny) * W;
            for (int dx = -1; dx <= 1; ++dx) {
              int nx = x + dx;
              if (nx < 0 || nx >= W || mr[nx] == 0 || mr[nx] > top) continue;
              const uint8_t* q = img.at(nx, ny);
              for (int c = 0; c < C; ++c) sum[c] += q[c];
              ++n;
            }
          }
          if (!n) {
            row_full = 0;
            continue;
          }
          uint8_t* q = img.at(x, y);
          for (int c = 0; c < C; ++c) q[c] = uint8_t((sum[c] + n / 2) / n);
          m[x] = mine;
          ++row_new;
        }
        if (row_new) has_next[std::size_t(y)] = 1;
        if (row_full) full[std::size_t(y)] = 1;
        local += std::size_t(row_new);
      }
      pass_filled += local;
    });
    has.swap(has_next);
    filled += pass_filled;
    if (pass_filled == 0) break;
  }
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, mask.size(), 1 << 16), [&](const tbb::blocked_range<std::size_t>& r) {
    for (std::size_t i = r.begin(); i != r.end(); ++i)
      if (mask[i] > 1) mask[i] = 1;
  });
  return filled;
}

std::vector<uint32_t> weld_exact(const TriangleSoup& soup, std::size_t* count) {
  struct H {
    std::size_t operator()(const Vec3& p) const {
      uint64_t a, b, c;
      std::memcpy(&a, &p.x, 8);
      std::memcpy(&b, &p.y, 8);
      std::memcpy(&c, &p.z, 8);
      return std::size_t(a * 0x9E3779B97F4A7C15ull ^ (b + 0x632BE59BD9B4E019ull) * 0xC2B2AE3D27D4EB4Full ^ c * 0x165667B19E3779F9ull);
    }
  };
  std::unordered_map<Vec3, uint32_t, H> ids;
  ids.reserve(soup.num_vertices());
  std::vector<uint32_t> weld(soup.num_vertices());
  for (std::size_t i = 0; i < soup.num_vertices(); ++i) {
    Vec3 p = soup.positions[i];
    if (p.x == 0) p.x = 0;  // -0 == 0
    if (p.y == 0) p.y = 0;
    if (p.z == 0) p.z = 0;
    auto it = ids.emplace(p, uint32_t(ids.size())).first;
    weld[i] = it->second;
  }
  if (count) *count = ids.size();
  return weld;
}

}  // namespace tex

std::vector<Image> load_textures(const TriangleSoup& soup) {
  // Only the materials some face uses are decoded: a crop (a site tile) keeps the material list
  // of the whole input, and decoding every texture of a site would make each tile pay for all.
  std::vector<char> used(soup.materials.size(), soup.has_materials() ? 0 : 1);
  if (soup.has_materials())
    for (std::size_t f = 0; f < soup.num_faces(); ++f) {
      const int32_t m = soup.material_of(f);
      if (m >= 0 && std::size_t(m) < used.size()) used[std::size_t(m)] = 1;
    }
  // All textures together must fit half the memory budget; checked from the headers before any
  // is decoded. The error names the texture that crosses the limit.
  double total = 0;
  std::size_t count = 0;
  for (std::size_t i = 0; i < soup.materials.size(); ++i) {
    const Material& m = soup.materials[i];
    if (!m.textured() || !used[i]) continue;
    total += material_texture_decode_bytes(m);
    ++count;
    if (total > 0.5 * memory_budget_bytes())
      throw InputError(m.texture_path, "with this texture the first " + std::to_string(count) + " source textures need " +
                                           format_bytes(total) + " decoded, more than half the memory budget of " +
                                           format_bytes(memory_budget_bytes()) + " (--max-memory)");
  }
  std::vector<Image> out;
  out.reserve(soup.materials.size());
  for (std::size_t i = 0; i < soup.materials.size(); ++i) {
    const Material& m = soup.materials[i];
    out.push_back(m.textured() && used[i] ? load_material_texture(m) : Image{});
  }
  return out;
}

std::array<float, 3> sample_texture(const TriangleSoup& soup, const std::vector<Image>& textures, std::size_t face,
                                    const std::array<double, 3>& b) {
  int32_t m = soup.material_of(face);
  if (m < 0 || std::size_t(m) >= soup.materials.size()) return {0.5f, 0.5f, 0.5f};
  const Material& mat = soup.materials[std::size_t(m)];
  if (!soup.has_uvs() || std::size_t(m) >= textures.size() || textures[std::size_t(m)].empty())
    return mat.diffuse;
  const Vec2f* t = &soup.corner_uvs[3 * face];
  float u = float(b[0] * t[0].u + b[1] * t[1].u + b[2] * t[2].u);
  float v = float(b[0] * t[0].v + b[1] * t[1].v + b[2] * t[2].v);
  return tex::sample_bilinear(textures[std::size_t(m)], u, v);
}

double psnr_from_mse(double mse) {
  return mse > 0 ? std::min(99.0, 10.0 * std::log10(255.0 * 255.0 / mse)) : 99.0;
}

TextureScore texture_score(const TriangleSoup& textured, const std::vector<Image>& textures,
                           const std::function<std::array<float, 3>(const Vec3&, std::size_t)>& truth,
                           std::size_t count, uint64_t seed, std::array<uint8_t, 3> background) {
  TextureScore score;
  const std::size_t nf = textured.num_faces();
  if (nf == 0 || count == 0) return score;
  std::vector<double> cum(nf);
  double total = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    total += triangle_area(textured.corner(f, 0), textured.corner(f, 1), textured.corner(f, 2));
    cum[f] = total;
  }
  if (!(total > 0)) return score;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> U(0.0, 1.0);
  double se = 0, ae = 0;
  std::size_t covered = 0;
  for (std::size_t i = 0; i < count; ++i) {
    std::size_t f = std::size_t(std::lower_bound(cum.begin(), cum.end(), U(rng) * total) - cum.begin());
    if (f >= nf) f = nf - 1;
    double r1 = std::sqrt(U(rng)), r2 = U(rng);
    std::array<double, 3> b{1 - r1, r1 * (1 - r2), r1 * r2};
    Vec3 p = textured.corner(f, 0) * b[0] + textured.corner(f, 1) * b[1] + textured.corner(f, 2) * b[2];
    auto c = sample_texture(textured, textures, f, b);
    bool bg = true;
    for (int k = 0; k < 3; ++k) bg = bg && std::lround(c[k] * 255.0f) == background[k];
    ++score.samples;
    if (bg) continue;
    ++covered;
    auto t = truth(p, f);
    for (int k = 0; k < 3; ++k) {
      double d = 255.0 * (double(c[k]) - double(t[k]));
      se += d * d;
      ae += std::fabs(d);
    }
  }
  score.coverage = double(covered) / double(score.samples);
  if (covered) {
    double mse = se / (3.0 * double(covered));
    score.mae = ae / (3.0 * double(covered));
    score.psnr = psnr_from_mse(mse);
  }
  return score;
}

}  // namespace owt
