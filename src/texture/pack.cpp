/// Atlas packing: skyline bottom-left packer with 90° rotations over several pages.
/// Rectangles are placed largest side first; each goes to the first page where some skyline
/// position fits it, choosing the position (and orientation) with the lowest top, then the
/// smallest x. A new page is opened when none fits.
#include "texture/texture_internal.hpp"

#include <algorithm>
#include <numeric>

namespace owt::tex {
namespace {

struct Skyline {
  struct Node {
    int x, y, w;
  };
  int W, H;
  std::vector<Node> nodes;
  int used_w = 0, used_h = 0;
  explicit Skyline(int size) : W(size), H(size), nodes{{0, 0, size}} {}

  /// Lowest y at which a rectangle of width w starting at node i fits, or -1.
  int fit(std::size_t i, int w, int h) const {
    int x = nodes[i].x;
    if (x + w > W) return -1;
    int y = 0, left = w;
    for (std::size_t j = i; left > 0; ++j) {
      if (j >= nodes.size()) return -1;
      y = std::max(y, nodes[j].y);
      if (y + h > H) return -1;
      left -= nodes[j].w;
    }
    return y;
  }

  bool find(int w, int h, int& bx, int& by, std::size_t& bi) const {
    int best_top = H + 1, best_x = W + 1;
    bool ok = false;
    for (std::size_t i = 0; i < nodes.size(); ++i) {
      int y = fit(i, w, h);
      if (y < 0) continue;
      if (y + h < best_top || (y + h == best_top && nodes[i].x < best_x)) {
        best_top = y + h;
        best_x = nodes[i].x;
        bx = nodes[i].x;
        by = y;
        bi = i;
        ok = true;
      }
    }
    return ok;
  }

  void place(std::size_t i, int x, int y, int w, int h) {
    Node n{x, y + h, w};
    nodes.insert(nodes.begin() + std::ptrdiff_t(i), n);
    // Shrink / remove the nodes now under the new one.
    for (std::size_t j = i + 1; j < nodes.size();) {
      int end_prev = nodes[j - 1].x + nodes[j - 1].w;
      if (nodes[j].x >= end_prev) break;
      int shrink = end_prev - nodes[j].x;
      nodes[j].x += shrink;
      nodes[j].w -= shrink;
      if (nodes[j].w <= 0) {
        nodes.erase(nodes.begin() + std::ptrdiff_t(j));
      } else {
        break;
      }
    }
    // Merge equal heights.
    for (std::size_t j = 0; j + 1 < nodes.size();) {
      if (nodes[j].y == nodes[j + 1].y) {
        nodes[j].w += nodes[j + 1].w;
        nodes.erase(nodes.begin() + std::ptrdiff_t(j + 1));
      } else {
        ++j;
      }
    }
    used_w = std::max(used_w, x + w);
    used_h = std::max(used_h, y + h);
  }
};

}  // namespace

std::vector<PackedRect> pack_rectangles(const std::vector<std::array<int, 2>>& sizes, int page_size,
                                        std::vector<std::array<int, 2>>* used_extent) {
  std::vector<PackedRect> out(sizes.size());
  std::vector<std::size_t> order(sizes.size());
  std::iota(order.begin(), order.end(), std::size_t(0));
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    int ma = std::max(sizes[a][0], sizes[a][1]), mb = std::max(sizes[b][0], sizes[b][1]);
    if (ma != mb) return ma > mb;
    return std::min(sizes[a][0], sizes[a][1]) > std::min(sizes[b][0], sizes[b][1]);
  });
  std::vector<Skyline> pages;
  for (std::size_t r : order) {
    int w = sizes[r][0], h = sizes[r][1];
    if (std::min(w, h) <= 0 || std::max(w, h) > page_size) continue;  // page -1
    bool placed = false;
    for (std::size_t p = 0; p <= pages.size() && !placed; ++p) {
      if (p == pages.size()) pages.emplace_back(page_size);
      Skyline& sk = pages[p];
      int bx = 0, by = 0, rx = 0, ry = 0;
      std::size_t bi = 0, ri = 0;
      bool a = sk.find(w, h, bx, by, bi);
      bool b = w != h && sk.find(h, w, rx, ry, ri);
      if (!a && !b) continue;
      bool rot = b && (!a || ry + w < by + h || (ry + w == by + h && rx < bx));
      if (rot)
        sk.place(ri, rx, ry, h, w);
      else
        sk.place(bi, bx, by, w, h);
      out[r] = {int(p), rot ? rx : bx, rot ? ry : by, rot};
      placed = true;
    }
  }
  if (used_extent) {
    used_extent->clear();
    for (auto& sk : pages) used_extent->push_back({sk.used_w, sk.used_h});
  }
  return out;
}

}  // namespace owt::tex
