/// Faces near the outer boundary loop of a surface (see owt/outer_boundary.hpp).
#include <owt/outer_boundary.hpp>

#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

namespace owt {

namespace {

/// The vertices of the boundary loop whose XY box has the largest area.
std::vector<uint32_t> outer_loop(const TriangleSoup& soup) {
  const std::size_t nf = soup.triangles.size(), nv = soup.positions.size();
  // Directed edges by source vertex (counting sort): an edge u -> v is on the boundary when no
  // face has v -> u.
  std::vector<uint32_t> offset(nv + 1, 0), target(3 * nf);
  for (const auto& t : soup.triangles)
    for (int k = 0; k < 3; ++k)
      if (t[k] < nv) ++offset[t[k] + 1];
  for (std::size_t v = 0; v < nv; ++v) offset[v + 1] += offset[v];
  {
    std::vector<uint32_t> fill(offset.begin(), offset.end() - 1);
    for (const auto& t : soup.triangles)
      for (int k = 0; k < 3; ++k)
        if (t[k] < nv) target[fill[t[k]]++] = t[(k + 1) % 3];
  }
  std::vector<uint8_t> boundary(3 * nf, 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, nf, 1 << 14), [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t f = range.begin(); f != range.end(); ++f)
      for (int k = 0; k < 3; ++k) {
        const uint32_t u = soup.triangles[f][k], v = soup.triangles[f][(k + 1) % 3];
        if (u >= nv || v >= nv) continue;
        bool reverse = false;
        for (uint32_t i = offset[v]; i < offset[v + 1] && !reverse; ++i) reverse = target[i] == u;
        boundary[3 * f + std::size_t(k)] = !reverse;
      }
  });
  std::unordered_map<uint32_t, uint32_t> next;  // boundary edge u -> v
  for (std::size_t f = 0; f < nf; ++f)
    for (int k = 0; k < 3; ++k)
      if (boundary[3 * f + std::size_t(k)]) next[soup.triangles[f][k]] = soup.triangles[f][(k + 1) % 3];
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
  // Cells within one cell of a loop vertex: a vertex outside them is farther than `margin`
  // from the loop, one lookup decides that for almost every vertex.
  std::unordered_set<uint64_t> candidate;
  for (const auto& entry : grid) {
    const long long i = static_cast<int32_t>(entry.first >> 32), j = static_cast<int32_t>(entry.first & 0xffffffffu);
    for (long long di = -1; di <= 1; ++di)
      for (long long dj = -1; dj <= 1; ++dj) candidate.insert(key(i + di, j + dj));
  }
  // Per vertex (shared by the faces around it), in parallel.
  std::vector<uint8_t> vertex_near(soup.positions.size(), 0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, soup.positions.size(), 1 << 14),
                    [&](const tbb::blocked_range<std::size_t>& range) {
    for (std::size_t v = range.begin(); v != range.end(); ++v) {
      const Vec3& p = soup.positions[v];
      const long long ci = std::llround(std::floor(p.x / cell)), cj = std::llround(std::floor(p.y / cell));
      if (!candidate.count(key(ci, cj))) continue;
      for (long long di = -1; di <= 1 && !vertex_near[v]; ++di)
        for (long long dj = -1; dj <= 1 && !vertex_near[v]; ++dj) {
          const auto it = grid.find(key(ci + di, cj + dj));
          if (it == grid.end()) continue;
          for (uint32_t q : it->second)
            if (std::hypot(soup.positions[q].x - p.x, soup.positions[q].y - p.y) <= margin) {
              vertex_near[v] = 1;
              break;
            }
        }
    }
  });
  for (std::size_t f = 0; f < soup.triangles.size(); ++f) {
    const auto& t = soup.triangles[f];
    for (int k = 0; k < 3; ++k)
      if (t[k] < vertex_near.size() && vertex_near[t[k]]) { near[f] = 1; break; }
  }
  return near;
}

}  // namespace owt
