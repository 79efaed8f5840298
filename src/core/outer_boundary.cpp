/// Faces near the outer boundary loop of a surface (see owt/outer_boundary.hpp).
#include <owt/outer_boundary.hpp>

#include "hash.hpp"

#include <cmath>
#include <unordered_map>
#include <unordered_set>

namespace owt {

namespace {

using hash_detail::edge_key;

/// The vertices of the boundary loop whose XY box has the largest area.
std::vector<uint32_t> outer_loop(const TriangleSoup& soup) {
  const std::size_t nf = soup.triangles.size();
  std::unordered_set<uint64_t> edges;
  edges.reserve(3 * nf);
  for (const auto& t : soup.triangles)
    for (int k = 0; k < 3; ++k) edges.insert(edge_key(t[k], t[(k + 1) % 3]));
  std::unordered_map<uint32_t, uint32_t> next;  // boundary edge u -> v
  for (const auto& t : soup.triangles)
    for (int k = 0; k < 3; ++k) {
      const uint32_t u = t[k], v = t[(k + 1) % 3];
      if (!edges.count(edge_key(v, u))) next[u] = v;
    }
  std::vector<uint32_t> best;
  double best_extent = -1;
  std::unordered_set<uint32_t> seen;
  for (const auto& [start, unused] : next) {
    if (seen.count(start)) continue;
    std::vector<uint32_t> loop;
    Box3 box;
    uint32_t v = start;
    for (std::size_t guard = 0; guard <= next.size() && !seen.count(v); ++guard) {
      seen.insert(v);
      loop.push_back(v);
      box.extend(soup.positions[v]);
      auto it = next.find(v);
      if (it == next.end()) break;
      v = it->second;
    }
    const double extent = box.empty() ? 0 : box.extent().x * box.extent().y;
    if (extent > best_extent) {
      best_extent = extent;
      best.swap(loop);
    }
  }
  return best;
}

}  // namespace

std::vector<uint8_t> faces_near_outer_boundary(const TriangleSoup& soup, double margin) {
  std::vector<uint8_t> near(soup.triangles.size(), 0);
  if (!(margin > 0)) return near;
  const std::vector<uint32_t> loop = outer_loop(soup);
  if (loop.empty()) return near;
  const double cell = margin;
  const auto key = [](long long i, long long j) { return (uint64_t(uint32_t(i)) << 32) | uint32_t(j); };
  std::unordered_map<uint64_t, std::vector<uint32_t>> grid;
  for (uint32_t v : loop)
    grid[key(std::llround(std::floor(soup.positions[v].x / cell)), std::llround(std::floor(soup.positions[v].y / cell)))]
        .push_back(v);
  for (std::size_t f = 0; f < soup.triangles.size(); ++f)
    for (int k = 0; k < 3 && !near[f]; ++k) {
      const Vec3 p = soup.corner(f, k);
      const long long ci = std::llround(std::floor(p.x / cell)), cj = std::llround(std::floor(p.y / cell));
      for (long long di = -1; di <= 1 && !near[f]; ++di)
        for (long long dj = -1; dj <= 1 && !near[f]; ++dj) {
          auto it = grid.find(key(ci + di, cj + dj));
          if (it == grid.end()) continue;
          for (uint32_t v : it->second)
            if (std::hypot(soup.positions[v].x - p.x, soup.positions[v].y - p.y) <= margin) {
              near[f] = 1;
              break;
            }
        }
    }
  return near;
}

}  // namespace owt
