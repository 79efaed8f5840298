/// Texture module helpers: texture decoding and bilinear sampling, gutter dilation, exact vertex
/// welding, face adjacency, and the texture quality score (PSNR / MAE / coverage).
#include "texture/texture_internal.hpp"

#include <owt/error.hpp>
#include <owt/eval.hpp>

#include <tbb/info.h>

#include <algorithm>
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
  std::size_t filled = 0;
  std::vector<int> frontier, next;
  // Candidates: empty texels next to a filled one.
  auto is_candidate = [&](int x, int y) {
    if (mask[std::size_t(y) * W + x]) return false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        int nx = x + dx, ny = y + dy;
        if (nx >= 0 && ny >= 0 && nx < W && ny < H && mask[std::size_t(ny) * W + nx]) return true;
      }
    return false;
  };
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      if (is_candidate(x, y)) frontier.push_back(y * W + x);
  for (int pass = 0; pass < passes && !frontier.empty(); ++pass) {
    std::vector<std::array<int, 4>> value(frontier.size());
    for (std::size_t i = 0; i < frontier.size(); ++i) {
      int x = frontier[i] % W, y = frontier[i] / W;
      int sum[4] = {0, 0, 0, 0}, n = 0;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= W || ny >= H || !mask[std::size_t(ny) * W + nx]) continue;
          const uint8_t* p = img.at(nx, ny);
          for (int c = 0; c < C; ++c) sum[c] += p[c];
          ++n;
        }
      for (int c = 0; c < C; ++c) value[i][c] = n ? (sum[c] + n / 2) / n : 0;
    }
    for (std::size_t i = 0; i < frontier.size(); ++i) {
      int x = frontier[i] % W, y = frontier[i] / W;
      uint8_t* p = img.at(x, y);
      for (int c = 0; c < C; ++c) p[c] = uint8_t(value[i][c]);
      mask[std::size_t(y) * W + x] = 1;
    }
    filled += frontier.size();
    next.clear();
    for (int idx : frontier) {
      int x = idx % W, y = idx / W;
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= W || ny >= H || mask[std::size_t(ny) * W + nx]) continue;
          mask[std::size_t(ny) * W + nx] = 2;  // queued (not filled)
          next.push_back(ny * W + nx);
        }
    }
    for (int idx : next) mask[std::size_t(idx)] = 0;
    frontier.swap(next);
  }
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

std::vector<std::array<int32_t, 3>> face_adjacency(const TriangleSoup& soup, const std::vector<uint32_t>& weld) {
  const std::size_t nf = soup.num_faces();
  std::vector<std::array<int32_t, 3>> adj(nf, {-1, -1, -1});
  // (edge key, face*3+k) sorted; runs of exactly two make an adjacency.
  std::vector<std::pair<uint64_t, uint32_t>> edges;
  edges.reserve(3 * nf);
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k) {
      uint32_t a = weld[soup.triangles[f][k]], b = weld[soup.triangles[f][(k + 1) % 3]];
      if (a == b) continue;
      uint64_t key = (uint64_t(std::min(a, b)) << 32) | std::max(a, b);
      edges.push_back({key, uint32_t(3 * f + k)});
    }
  std::sort(edges.begin(), edges.end());
  for (std::size_t i = 0; i < edges.size();) {
    std::size_t j = i;
    while (j < edges.size() && edges[j].first == edges[i].first) ++j;
    if (j - i == 2) {
      uint32_t c0 = edges[i].second, c1 = edges[i + 1].second;
      if (c0 / 3 != c1 / 3) {
        adj[c0 / 3][c0 % 3] = int32_t(c1 / 3);
        adj[c1 / 3][c1 % 3] = int32_t(c0 / 3);
      }
    }
    i = j;
  }
  return adj;
}

}  // namespace tex

std::vector<Image> load_textures(const TriangleSoup& soup) {
  std::vector<Image> out;
  out.reserve(soup.materials.size());
  for (const Material& m : soup.materials) out.push_back(m.textured() ? load_material_texture(m) : Image{});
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
    score.psnr = mse > 0 ? 10.0 * std::log10(255.0 * 255.0 / mse) : 99.0;
  }
  return score;
}

}  // namespace owt
