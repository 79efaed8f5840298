/// Artist plane atlas: each major wall / roof plane of a building is rendered orthographically in
/// its own plane at a fixed texel size (rays along the plane normal into the textured source),
/// the rectangles packed into one RGBA image (alpha 0 outside the plane's non-ground faces),
/// described by planes.json.
#include "texture/texture_internal.hpp"

#include <owt/error.hpp>
#include <owt/output.hpp>

#include <nlohmann/json.hpp>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <map>

namespace owt {

std::vector<AtlasPlane> major_planes(const TriangleSoup& mesh, const std::vector<int32_t>& label,
                                     const std::vector<int32_t>& segment, const std::vector<uint32_t>* faces,
                                     const PlaneAtlasParams& params) {
  const std::size_t nf = mesh.num_faces();
  if (label.size() != nf || segment.size() != nf) throw UsageError("plane atlas: label/segment size differs from the face count");
  std::map<int32_t, AtlasPlane> by_seg;
  std::map<int32_t, Vec3> nsum, csum;
  auto visit = [&](std::size_t f) {
    if (f >= nf || label[f] != 1 || segment[f] < 0) return;
    Vec3 a = triangle_area_vector(mesh.corner(f, 0), mesh.corner(f, 1), mesh.corner(f, 2));
    double ar = 0.5 * norm(a);
    AtlasPlane& p = by_seg[segment[f]];
    p.id = segment[f];
    p.faces.push_back(uint32_t(f));
    p.area += ar;
    nsum[segment[f]] += a * 0.5;
    csum[segment[f]] += (mesh.corner(f, 0) + mesh.corner(f, 1) + mesh.corner(f, 2)) * (ar / 3.0);
  };
  if (faces)
    for (uint32_t f : *faces) visit(f);
  else
    for (std::size_t f = 0; f < nf; ++f) visit(f);
  std::vector<AtlasPlane> out;
  for (auto& [id, p] : by_seg) {
    if (p.area < params.min_area || !(p.area > 0)) continue;
    Vec3 n = normalized(nsum[id]);
    if (norm(n) == 0) continue;
    if (n.z < -params.roof_min_nz) continue;  // overhang soffits: neither wall nor roof
    Vec3 c = csum[id] / p.area;
    p.plane = {n.x, n.y, n.z, -dot(n, c)};
    p.type = n.z > params.roof_min_nz ? PlaneType::roof : PlaneType::wall;
    out.push_back(std::move(p));
  }
  return out;
}

namespace {

/// The plane's own frame: unit normal n, u horizontal in the plane, v = n × u (up the wall or
/// the roof slope), and the extent of the plane's non-ground faces along u and v.
struct Frame {
  Vec3 n, u, v;
  double u0, u1, v0, v1;
};

Frame plane_frame(const TriangleSoup& mesh, const std::vector<int32_t>& label, const AtlasPlane& plane) {
  Frame F;
  F.n = normalized(Vec3{plane.plane[0], plane.plane[1], plane.plane[2]});
  Vec3 h = cross(Vec3{0, 0, 1}, F.n);
  F.u = norm(h) > 1e-6 ? normalized(h) : Vec3{1, 0, 0};
  F.v = cross(F.n, F.u);  // up the wall / up the roof slope
  F.u0 = F.v0 = INFINITY;
  F.u1 = F.v1 = -INFINITY;
  for (uint32_t f : plane.faces) {
    if (f >= mesh.num_faces() || label[f] == 0) continue;
    for (int k = 0; k < 3; ++k) {
      Vec3 q = mesh.corner(f, k);
      F.u0 = std::min(F.u0, dot(q, F.u)), F.u1 = std::max(F.u1, dot(q, F.u));
      F.v0 = std::min(F.v0, dot(q, F.v)), F.v1 = std::max(F.v1, dot(q, F.v));
    }
  }
  return F;
}

/// The atlas entry of a plane placed at `placed` (rect size w x h before rotation): atlas axes,
/// not rotated, x along +u and y down the plane (-v) from the top-left corner; rotated, x along
/// +v and y along +u from the (u0, v0) corner; `g` texels of gutter of size `t` around it.
PlaneAtlasEntry atlas_entry(const AtlasPlane& plane, const Frame& F, const tex::PackedRect& placed,
                            const std::array<int, 2>& size, double t, int g) {
  PlaneAtlasEntry e;
  e.plane = plane;
  e.x = placed.x;
  e.y = placed.y;
  e.rotated = placed.rotated;
  e.w = e.rotated ? size[1] : size[0];
  e.h = e.rotated ? size[0] : size[1];
  double ul = F.u0 - g * t, vl = F.v0 - g * t, vt = F.v1 + g * t;
  double dpl = -plane.plane[3];
  Vec3 base = F.n * dpl;  // point of the plane nearest the origin
  Vec3 AX = e.rotated ? F.v : F.u, AY = e.rotated ? F.u : -F.v;
  Vec3 O = e.rotated ? base + F.u * ul + F.v * vl : base + F.u * ul + F.v * vt;
  // Remove the normal component of the u/v offsets (base lies on the plane; u, v span it).
  e.origin = {O.x, O.y, O.z};
  e.u = {AX.x, AX.y, AX.z};
  e.v = {AY.x, AY.y, AY.z};
  return e;
}

/// Renders entry `e` of plane `P` into `image` (RGBA, width W): every texel whose centre lies
/// in one of the plane's non-ground faces gets the source colour where a ray along the plane
/// normal (both ways, up to `dist`) hits the source, mid grey where none does; alpha 255.
void render_plane(const TriangleSoup& mesh, const std::vector<int32_t>& label, const AtlasPlane& P,
                  const PlaneAtlasEntry& e, const Source& src, const RayCaster& caster, double t, double dist,
                  Image& image) {
  const int W = image.width;
  Vec3 O{e.origin[0], e.origin[1], e.origin[2]}, AX{e.u[0], e.u[1], e.u[2]}, AY{e.v[0], e.v[1], e.v[2]};
  Vec3 n = normalized(Vec3{P.plane[0], P.plane[1], P.plane[2]});
  std::vector<uint8_t> inside(std::size_t(e.w) * e.h, 0);
  for (uint32_t f : P.faces) {
    if (f >= mesh.num_faces() || label[f] == 0) continue;  // never a ground face
    double X[3], Y[3];
    for (int k = 0; k < 3; ++k) {
      Vec3 q = mesh.corner(f, k) - O;
      X[k] = dot(q, AX) / t;
      Y[k] = dot(q, AY) / t;
    }
    double area = (X[1] - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (Y[1] - Y[0]);
    if (!(std::fabs(area) > 1e-12)) continue;
    int xa = std::max(0, int(std::floor(std::min({X[0], X[1], X[2]}))));
    int xb = std::min(e.w - 1, int(std::ceil(std::max({X[0], X[1], X[2]}))));
    int ya = std::max(0, int(std::floor(std::min({Y[0], Y[1], Y[2]}))));
    int yb = std::min(e.h - 1, int(std::ceil(std::max({Y[0], Y[1], Y[2]}))));
    for (int y = ya; y <= yb; ++y)
      for (int x = xa; x <= xb; ++x) {
        double px = x + 0.5, py = y + 0.5;
        double w1 = ((px - X[0]) * (Y[2] - Y[0]) - (X[2] - X[0]) * (py - Y[0])) / area;
        double w2 = ((X[1] - X[0]) * (py - Y[0]) - (px - X[0]) * (Y[1] - Y[0])) / area;
        if (w1 >= -1e-6 && w2 >= -1e-6 && 1 - w1 - w2 >= -1e-6) inside[std::size_t(y) * e.w + x] = 1;
      }
  }
  std::vector<Vec3> pts, nrm;
  std::vector<std::size_t> at;
  for (int y = 0; y < e.h; ++y)
    for (int x = 0; x < e.w; ++x)
      if (inside[std::size_t(y) * e.w + x]) {
        pts.push_back(O + AX * ((x + 0.5) * t) + AY * ((y + 0.5) * t));
        nrm.push_back(n);
        at.push_back(std::size_t(e.y + y) * W + std::size_t(e.x + x));
      }
  std::vector<RayHit> hit(pts.size());
  caster.nearest_both_ways(pts.data(), nrm.data(), pts.size(), dist, true, hit.data());
  for (std::size_t j = 0; j < pts.size(); ++j) {
    uint8_t* px = image.pixels.data() + 4 * at[j];
    std::array<float, 3> c{0.5f, 0.5f, 0.5f};
    if (hit[j].face >= 0)
      c = sample_texture(src.soup(), src.textures(), std::size_t(hit[j].face),
                         {1.0 - double(hit[j].b1) - double(hit[j].b2), double(hit[j].b1), double(hit[j].b2)});
    for (int k = 0; k < 3; ++k) px[k] = uint8_t(std::lround(std::clamp(c[k], 0.f, 1.f) * 255.f));
    px[3] = 255;
  }
}

}  // namespace

PlaneAtlas render_plane_atlas(const TriangleSoup& mesh, const std::vector<int32_t>& label,
                              const std::vector<AtlasPlane>& planes, const Source& src,
                              const PlaneAtlasParams& params) {
  if (!(params.texel_size > 0)) throw UsageError("plane atlas: texel size must be > 0");
  if (params.page_size < 16 || params.page_size > 32768) throw UsageError("plane atlas: bad page size");
  if (label.size() != mesh.num_faces()) throw UsageError("plane atlas: label size differs from the face count");
  const double t = params.texel_size;
  const int g = std::max(1, params.gutter);
  PlaneAtlas atlas;
  atlas.texel_size = t;
  // Each plane's frame and rectangle (with gutter), packed into one page.
  std::vector<Frame> fr(planes.size());
  std::vector<std::array<int, 2>> sizes(planes.size());
  for (std::size_t i = 0; i < planes.size(); ++i) {
    const Frame& F = fr[i] = plane_frame(mesh, label, planes[i]);
    if (!(F.u1 >= F.u0)) {
      sizes[i] = {0, 0};
      continue;
    }
    sizes[i] = {int(std::ceil((F.u1 - F.u0) / t)) + 2 * g, int(std::ceil((F.v1 - F.v0) / t)) + 2 * g};
  }
  std::vector<std::array<int, 2>> used;
  auto placed = tex::pack_rectangles(sizes, params.page_size, &used);
  int W = used.empty() ? 0 : std::max(4, (used[0][0] + 3) / 4 * 4);
  int H = used.empty() ? 0 : std::max(4, (used[0][1] + 3) / 4 * 4);
  atlas.image.width = W;
  atlas.image.height = H;
  atlas.image.channels = 4;
  atlas.image.pixels.assign(std::size_t(W) * H * 4, 0);
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < planes.size(); ++i) {
    if (placed[i].page != 0 || sizes[i][0] == 0) {
      atlas.skipped.push_back(planes[i].id);
      continue;
    }
    atlas.planes.push_back(atlas_entry(planes[i], fr[i], placed[i], sizes[i], t, g));
    keep.push_back(i);
  }
  const double dist = params.ray_distance > 0 ? params.ray_distance : 4.0 * t + 0.25;
  const RayCaster& caster = src.caster();
  tbb::task_arena arena(tex::thread_count(params.threads));
  arena.execute([&] {
    tbb::parallel_for(std::size_t(0), atlas.planes.size(), [&](std::size_t pi) {
      render_plane(mesh, label, planes[keep[pi]], atlas.planes[pi], src, caster, t, dist, atlas.image);
    });
  });
  return atlas;
}

std::string plane_atlas_json(const PlaneAtlas& atlas) {
  nlohmann::json j;
  j["format"] = "owtbuild-planes/1";
  j["texel_size"] = atlas.texel_size;
  j["width"] = atlas.image.width;
  j["height"] = atlas.image.height;
  j["texel_centre"] = "origin + (x - rect[0] + 0.5) * texel_size * u + (y - rect[1] + 0.5) * texel_size * v";
  nlohmann::json arr = nlohmann::json::array();
  for (const auto& e : atlas.planes) {
    arr.push_back({{"id", e.plane.id},
                   {"type", e.plane.type == PlaneType::roof ? "roof" : "wall"},
                   {"plane", e.plane.plane},
                   {"area", e.plane.area},
                   {"rect", {e.x, e.y, e.w, e.h}},
                   {"rotated", e.rotated},
                   {"texel_size", atlas.texel_size},
                   {"origin", e.origin},
                   {"u", e.u},
                   {"v", e.v}});
  }
  j["planes"] = arr;
  j["skipped"] = atlas.skipped;
  return j.dump(1);
}

void write_plane_atlas(const PlaneAtlas& atlas, const std::string& png_path, const std::string& json_path) {
  if (atlas.image.empty()) {
    Image one;
    one.width = one.height = 4;
    one.channels = 4;
    one.pixels.assign(64, 0);
    write_image(png_path, one);
  } else {
    write_image(png_path, atlas.image);
  }
  std::string text = plane_atlas_json(atlas);
  write_atomically(json_path, [&](const std::string& tmp) {
    std::ofstream o(tmp, std::ios::binary);
    o << text << "\n";
    if (!o) throw std::runtime_error(tmp + ": write failed");
  });
}

}  // namespace owt
