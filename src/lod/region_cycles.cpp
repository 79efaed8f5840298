/// Repair of region cycles that lost a neighbour to a mesh gap (see region_cycles.hpp).
#include "lod/region_cycles.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

namespace owt::lod_detail {
namespace {

using Key = std::array<int, 3>;

Key sorted_key(int a, int b, int c) {
  Key k{a, b, c};
  std::sort(k.begin(), k.end());
  return k;
}

bool degenerate(const std::function<Vec3(int)>& normal, int s, int a, int b, double min_sine) {
  if (s == a || a == b || s == b) return true;
  return std::abs(dot(normal(s), cross(normal(a), normal(b)))) < min_sine;
}

}  // namespace

int insert_lost_neighbours(std::vector<RegionCycle>& cycles, const std::function<Vec3(int)>& normal,
                           double min_sine) {
  // Every non-degenerate corner the cycles saw, with how many cycles saw it.
  std::map<Key, int> seen;
  for (const RegionCycle& cy : cycles) {
    const std::size_t n = cy.labels.size();
    for (std::size_t i = 0; i < n; ++i) {
      const int a = cy.labels[(i + n - 1) % n], b = cy.labels[i];
      if (!degenerate(normal, cy.region, a, b, min_sine)) ++seen[sorted_key(cy.region, a, b)];
    }
  }
  const auto count = [&](int s, int a, int b) {
    auto it = seen.find(sorted_key(s, a, b));
    return it == seen.end() ? 0 : it->second;
  };
  // Candidate regions: every region that appears anywhere.
  std::vector<int> regions;
  for (const RegionCycle& cy : cycles) {
    regions.push_back(cy.region);
    regions.insert(regions.end(), cy.labels.begin(), cy.labels.end());
  }
  std::sort(regions.begin(), regions.end());
  regions.erase(std::unique(regions.begin(), regions.end()), regions.end());

  int inserted = 0;
  for (RegionCycle& cy : cycles) {
    if (cy.inferred.size() != cy.labels.size()) cy.inferred.assign(cy.labels.size(), 0);
    if (cy.labels.size() < 2) continue;
    // A region meets each corner once: the corners this cycle already has are not what it lost.
    std::vector<Key> own;
    for (std::size_t i = 0; i < cy.labels.size(); ++i) {
      const std::size_t n = cy.labels.size();
      own.push_back(sorted_key(cy.region, cy.labels[(i + n - 1) % n], cy.labels[i]));
    }
    const auto is_own = [&](int a, int b) {
      return std::find(own.begin(), own.end(), sorted_key(cy.region, a, b)) != own.end();
    };
    for (std::size_t i = 0; i < cy.labels.size(); ++i) {
      const std::size_t n = cy.labels.size();
      const int a = cy.labels[(i + n - 1) % n], b = cy.labels[i];
      if (!degenerate(normal, cy.region, a, b, min_sine)) continue;
      int best = 0, best_c = 0;
      bool found = false;
      for (int c : regions) {
        if (c == cy.region || c == a || c == b) continue;
        if (degenerate(normal, cy.region, a, c, min_sine) || degenerate(normal, cy.region, c, b, min_sine)) continue;
        if (is_own(a, c) || is_own(c, b)) continue;
        const int ca = count(cy.region, a, c), cb = count(cy.region, c, b);
        if (ca == 0 || cb == 0) continue;
        if (!found || ca + cb > best) {
          best = ca + cb;
          best_c = c;
          found = true;
        }
      }
      if (!found) continue;
      // Run i (label b) now begins at the inserted run's end; both new corners take their
      // positions from the cycles that saw them.
      cy.labels.insert(cy.labels.begin() + std::ptrdiff_t(i), best_c);
      cy.starts.insert(cy.starts.begin() + std::ptrdiff_t(i), cy.starts[i]);
      cy.inferred.insert(cy.inferred.begin() + std::ptrdiff_t(i), 1);
      cy.inferred[i + 1] = 1;
      ++inserted;
      ++i;  // the corner (c, b) is non-degenerate by construction
    }
  }
  return inserted;
}

}  // namespace owt::lod_detail
