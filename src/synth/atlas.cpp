/// Texture atlas of one tile: one chart per surface present in the tile (the ground projected
/// on XY, each building face in its own plane frame, one small chart for defect faces), shelf
/// packed; every texel is rendered from the true colour function at the 3D point it maps to.
/// Charts and UVs come from the NOISY vertex positions projected into the surface's plane (as a
/// photogrammetry texture is projected onto the reconstructed mesh): the colour at a point of a
/// noisy face is the true colour of the surface point beneath it along the plane normal. (UVs
/// from the clean positions would misregister the texture by the vertex noise within the plane,
/// 1-2 cm, which on sharp patterns caps any bake at about 23 dB.)
#include "synth/synth_internal.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace owt::synth {
namespace {

struct Chart {
  int surface = 0;
  const BFace* face = nullptr;  // building face, or nullptr (ground / defect)
  double x0 = INFINITY, y0 = INFINITY, x1 = -INFINITY, y1 = -INFINITY;  // metres in chart frame
  int w = 0, h = 0, X = 0, Y = 0;                                        // texels
};

const int kPad = 2;

P2 chart_coords(const Chart& c, const Vec3& p) {
  if (c.face) return {dot(p - c.face->origin, c.face->u), dot(p - c.face->origin, c.face->v)};
  return {p.x, p.y};
}

/// Shelf packing; returns false when it does not fit into max x max.
bool pack(std::vector<Chart>& charts, double texel, int max, int& W, int& H) {
  for (auto& c : charts) {
    if (c.surface < 0) {
      c.w = c.h = 8;
      continue;
    }
    c.w = int(std::ceil((c.x1 - c.x0) / texel)) + 2 * kPad + 1;
    c.h = int(std::ceil((c.y1 - c.y0) / texel)) + 2 * kPad + 1;
  }
  std::vector<std::size_t> order(charts.size());
  for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return charts[a].h > charts[b].h; });
  int x = 0, y = 0, shelf = 0;
  W = 0;
  for (std::size_t i : order) {
    Chart& c = charts[i];
    if (c.w > max) return false;
    if (x + c.w > max) {
      y += shelf;
      x = 0;
      shelf = 0;
    }
    c.X = x;
    c.Y = y;
    x += c.w;
    shelf = std::max(shelf, c.h);
    W = std::max(W, x);
  }
  H = y + shelf;
  W = (W + 3) / 4 * 4;
  H = (H + 3) / 4 * 4;
  return H <= max;
}

uint8_t to8(double c) { return uint8_t(std::lround(std::clamp(c, 0.0, 1.0) * 255.0)); }

}  // namespace

TileTexture texture_tile(const Scene& sc, const TileMesh& tm) {
  std::map<int, std::size_t> index;
  std::vector<Chart> charts;
  std::vector<std::size_t> face_chart(tm.tris.size());
  for (std::size_t f = 0; f < tm.tris.size(); ++f) {
    int s = tm.surface[f] < 0 ? -1 : tm.surface[f];
    auto it = index.find(s);
    if (it == index.end()) {
      Chart c;
      c.surface = s;
      if (s >= 1000) c.face = &sc.buildings[s / 1000 - 1].faces[s % 1000];
      it = index.emplace(s, charts.size()).first;
      charts.push_back(c);
    }
    Chart& c = charts[it->second];
    face_chart[f] = it->second;
    for (uint32_t v : tm.tris[f]) {
      P2 m = chart_coords(c, tm.pos[v]);
      c.x0 = std::min(c.x0, m[0]);
      c.y0 = std::min(c.y0, m[1]);
      c.x1 = std::max(c.x1, m[0]);
      c.y1 = std::max(c.y1, m[1]);
    }
  }
  TileTexture tt;
  double texel = sc.preset.texel;
  int W = 0, H = 0;
  for (int guard = 0; guard < 60 && !pack(charts, texel, sc.preset.atlas_max, W, H); ++guard) texel *= 1.08;
  tt.texel = texel;
  Image& img = tt.atlas;
  img.width = std::max(W, 4);
  img.height = std::max(H, 4);
  img.channels = 3;
  img.pixels.assign(std::size_t(img.width) * img.height * 3, 0);
  for (const Chart& c : charts) {
    const ColourFn* fn = surface_colour(sc, c.surface);
    for (int py = c.Y; py < std::min(c.Y + c.h, img.height); ++py)
      for (int px = c.X; px < std::min(c.X + c.w, img.width); ++px) {
        std::array<double, 3> col{0.8, 0.8, 0.82};
        if (fn) {
          double mx = c.x0 + (px + 0.5 - c.X - kPad) * texel, my = c.y0 + (py + 0.5 - c.Y - kPad) * texel;
          // owt-ground depends on x and y only, so the ground texel needs no height
          Vec3 p = c.face ? c.face->origin + c.face->u * mx + c.face->v * my : Vec3{mx, my, 0.0};
          col = fn->eval(p);
        }
        uint8_t* q = img.at(px, py);
        q[0] = to8(col[0]);
        q[1] = to8(col[1]);
        q[2] = to8(col[2]);
      }
  }
  tt.corner_uvs.resize(tm.tris.size() * 3);
  for (std::size_t f = 0; f < tm.tris.size(); ++f) {
    const Chart& c = charts[face_chart[f]];
    for (int k = 0; k < 3; ++k) {
      double px, py;
      if (c.surface < 0) {
        px = c.X + 2 + 4.0 * (k == 1) ;
        py = c.Y + 2 + 4.0 * (k == 2);
      } else {
        P2 m = chart_coords(c, tm.pos[tm.tris[f][k]]);
        px = c.X + kPad + (m[0] - c.x0) / texel;
        py = c.Y + kPad + (m[1] - c.y0) / texel;
      }
      tt.corner_uvs[f * 3 + k] = {float(px / img.width), float(1.0 - py / img.height)};
    }
  }
  return tt;
}

}  // namespace owt::synth
