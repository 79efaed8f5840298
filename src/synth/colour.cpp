/// Procedural true-colour functions of the synthetic inset ("owt-brick", "owt-roof-tiles",
/// "owt-membrane", "owt-ground", "owt-plain"): pure functions of a 3D point and their
/// parameters, serialised into truth.json so that any consumer can recompute the exact colour.
#include "synth/synth_internal.hpp"

#include <owt/error.hpp>
#include <owt/synth.hpp>

#include <algorithm>
#include <cmath>
#include <memory>

namespace owt::synth {

double Rng::normal() {
  double u1 = uniform(), u2 = uniform();
  if (u1 < 1e-300) u1 = 1e-300;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

double value_noise(uint64_t seed, double x, double y) {
  double fx = std::floor(x), fy = std::floor(y);
  int64_t ix = int64_t(fx), iy = int64_t(fy);
  double tx = x - fx, ty = y - fy;
  auto fade = [](double t) { return t * t * t * (t * (t * 6 - 15) + 10); };
  double sx = fade(tx), sy = fade(ty);
  double a = hash01(seed, ix, iy), b = hash01(seed, ix + 1, iy);
  double c = hash01(seed, ix, iy + 1), d = hash01(seed, ix + 1, iy + 1);
  double ab = a + (b - a) * sx, cd = c + (d - c) * sx;
  return ab + (cd - ab) * sy;
}

namespace {

using C3 = std::array<double, 3>;

C3 scale(const C3& c, double s) {
  return {std::clamp(c[0] * s, 0.0, 1.0), std::clamp(c[1] * s, 0.0, 1.0), std::clamp(c[2] * s, 0.0, 1.0)};
}

C3 brick_colour(const ColourFn& f, const Vec3& p) {
  Vec3 r = p - f.origin;
  double s = dot(r, f.u), t = dot(r, f.v);
  // Windows: one row per storey, columns at a fixed pitch, only where they fit the wall.
  if (f.floor_h > 0 && f.win_pitch > 0 && t >= 0) {
    double storey = std::floor(t / f.floor_h);
    double tf = t - storey * f.floor_h;
    double top_of_window = storey * f.floor_h + f.sill + f.win_h;
    if (tf >= f.sill && tf <= f.sill + f.win_h && top_of_window <= f.top - 0.3) {
      double sw = s - f.win_off;
      double col = std::floor(sw / f.win_pitch);
      double ws = sw - col * f.win_pitch;
      double right = f.win_off + col * f.win_pitch + f.win_w;
      if (col >= 0 && ws <= f.win_w && right <= f.length - 0.3) {
        const double frame = 0.08;
        double wt = tf - f.sill;
        if (ws < frame || ws > f.win_w - frame || wt < frame || wt > f.win_h - frame ||
            std::fabs(ws - 0.5 * f.win_w) < 0.5 * frame)
          return {0.86, 0.86, 0.84};  // white frame and mullion
        double g = 0.25 + 0.2 * (wt / f.win_h);
        return {g * 0.8, g * 0.95, g * 1.2};  // glass, brighter towards the top
      }
    }
  }
  double row = std::floor(t / f.block_h);
  double offset = (int64_t(row) & 1) ? 0.5 * f.block_w : 0.0;
  double col = std::floor((s + offset) / f.block_w);
  double bs = s + offset - col * f.block_w, bt = t - row * f.block_h;
  if (bs < f.joint || bt < f.joint) return f.color2;
  double var = 0.8 + 0.35 * hash01(f.seed, int64_t(row), int64_t(col));
  double grain = 0.95 + 0.1 * value_noise(f.seed ^ 0x77, s * 8, t * 8);
  return scale(f.color, var * grain);
}

C3 roof_tile_colour(const ColourFn& f, const Vec3& p) {
  Vec3 r = p - f.origin;
  double s = dot(r, f.u), t = dot(r, f.v);
  double row = std::floor(t / f.block_h);
  double offset = (int64_t(row) & 1) ? 0.5 * f.block_w : 0.0;
  double col = std::floor((s + offset) / f.block_w);
  double bs = (s + offset - col * f.block_w) / f.block_w, bt = (t - row * f.block_h) / f.block_h;
  double var = 0.85 + 0.25 * hash01(f.seed, int64_t(row), int64_t(col));
  double shade = bt < 0.18 ? 0.55 : (0.9 + 0.15 * bt);  // shadow under the course above
  if (bs < 0.06) shade *= 0.75;                         // joint between tiles
  return scale(f.color, var * shade);
}

C3 membrane_colour(const ColourFn& f, const Vec3& p) {
  Vec3 r = p - f.origin;
  double s = dot(r, f.u), t = dot(r, f.v);
  double k = s / f.strip;
  double fr = k - std::floor(k);
  double seam = (fr < 0.03 || fr > 0.97) ? 0.7 : 1.0;
  double m = 0.88 + 0.16 * value_noise(f.seed, s / 1.7, t / 1.7) + 0.08 * value_noise(f.seed ^ 0x99, s / 0.35, t / 0.35);
  return scale(f.color, seam * m);
}

C3 ground_colour(const ColourFn& f, const Vec3& p) {
  for (const auto& rd : f.roads) {
    double dx = rd[2], dy = rd[3];
    double n = std::hypot(dx, dy);
    if (n <= 0) continue;
    dx /= n;
    dy /= n;
    double rx = p.x - rd[0], ry = p.y - rd[1];
    double across = rx * -dy + ry * dx, along = rx * dx + ry * dy;
    double half = 0.5 * rd[4];
    double a = std::fabs(across);
    if (a <= half) {
      double along_m = along - 3.0 * std::floor(along / 3.0);
      if (a < 0.06 && along_m < 1.5) return {0.9, 0.9, 0.86};      // dashed centre line
      if (a > half - 0.35 && a < half - 0.22) return {0.88, 0.88, 0.85};  // edge line
      double g = 0.85 + 0.3 * value_noise(f.seed ^ 0x5a, p.x / 0.4, p.y / 0.4);
      return scale(f.color2, g);
    }
    if (a <= half + 0.6) {  // gravel shoulder
      double g = 0.8 + 0.4 * value_noise(f.seed ^ 0x33, p.x / 0.15, p.y / 0.15);
      return scale(C3{0.52, 0.48, 0.42}, g);
    }
  }
  double big = value_noise(f.seed, p.x / 3.0, p.y / 3.0);
  double mid = value_noise(f.seed ^ 0x1234, p.x / 0.7, p.y / 0.7);
  double fine = value_noise(f.seed ^ 0x4321, p.x / 0.18, p.y / 0.18);
  C3 c = f.color;
  double dry = 0.35 * big;  // drier, yellower patches
  c = {c[0] + dry * 0.35, c[1] + dry * 0.12, c[2] + dry * 0.02};
  return scale(c, 0.75 + 0.25 * mid + 0.2 * fine);
}

const char* kind_name(ColourFn::Kind k) {
  switch (k) {
    case ColourFn::brick: return "owt-brick";
    case ColourFn::roof_tiles: return "owt-roof-tiles";
    case ColourFn::membrane: return "owt-membrane";
    case ColourFn::ground: return "owt-ground";
    case ColourFn::plain: return "owt-plain";
  }
  return "owt-plain";
}

nlohmann::json vec_json(const Vec3& v) { return nlohmann::json::array({v.x, v.y, v.z}); }
Vec3 json_vec(const nlohmann::json& j) { return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()}; }

}  // namespace

std::array<double, 3> ColourFn::eval(const Vec3& p) const {
  switch (kind) {
    case brick: return brick_colour(*this, p);
    case roof_tiles: return roof_tile_colour(*this, p);
    case membrane: return membrane_colour(*this, p);
    case ground: return ground_colour(*this, p);
    case plain: return color;
  }
  return color;
}

nlohmann::json ColourFn::to_json() const {
  nlohmann::json pj;
  pj["seed"] = seed;
  pj["color"] = color;
  switch (kind) {
    case brick:
      pj["origin"] = vec_json(origin);
      pj["u"] = vec_json(u);
      pj["v"] = vec_json(v);
      pj["mortar"] = color2;
      pj["block_w"] = block_w;
      pj["block_h"] = block_h;
      pj["joint"] = joint;
      pj["floor_h"] = floor_h;
      pj["sill"] = sill;
      pj["win_w"] = win_w;
      pj["win_h"] = win_h;
      pj["win_pitch"] = win_pitch;
      pj["win_off"] = win_off;
      pj["top"] = top;
      pj["length"] = length;
      break;
    case roof_tiles:
      pj["origin"] = vec_json(origin);
      pj["u"] = vec_json(u);
      pj["v"] = vec_json(v);
      pj["tile_w"] = block_w;
      pj["tile_h"] = block_h;
      break;
    case membrane:
      pj["origin"] = vec_json(origin);
      pj["u"] = vec_json(u);
      pj["v"] = vec_json(v);
      pj["strip"] = strip;
      break;
    case ground: {
      pj["asphalt"] = color2;
      nlohmann::json rj = nlohmann::json::array();
      for (const auto& r : roads) rj.push_back(r);
      pj["roads"] = rj;
      break;
    }
    case plain: break;
  }
  return nlohmann::json{{"fn", kind_name(kind)}, {"params", pj}};
}

ColourFn ColourFn::from_json(const nlohmann::json& j) {
  ColourFn f;
  try {
    std::string fn = j.at("fn").get<std::string>();
    const auto& pj = j.at("params");
    if (fn == "owt-brick") f.kind = brick;
    else if (fn == "owt-roof-tiles") f.kind = roof_tiles;
    else if (fn == "owt-membrane") f.kind = membrane;
    else if (fn == "owt-ground") f.kind = ground;
    else if (fn == "owt-plain") f.kind = plain;
    else throw UsageError("unknown colour function '" + fn + "'");
    f.seed = pj.value("seed", uint64_t(0));
    f.color = pj.at("color").get<std::array<double, 3>>();
    if (f.kind == brick || f.kind == roof_tiles || f.kind == membrane) {
      f.origin = json_vec(pj.at("origin"));
      f.u = json_vec(pj.at("u"));
      f.v = json_vec(pj.at("v"));
    }
    if (f.kind == brick) {
      f.color2 = pj.at("mortar").get<std::array<double, 3>>();
      f.block_w = pj.at("block_w");
      f.block_h = pj.at("block_h");
      f.joint = pj.at("joint");
      f.floor_h = pj.at("floor_h");
      f.sill = pj.at("sill");
      f.win_w = pj.at("win_w");
      f.win_h = pj.at("win_h");
      f.win_pitch = pj.at("win_pitch");
      f.win_off = pj.at("win_off");
      f.top = pj.at("top");
      f.length = pj.at("length");
    } else if (f.kind == roof_tiles) {
      f.block_w = pj.at("tile_w");
      f.block_h = pj.at("tile_h");
    } else if (f.kind == membrane) {
      f.strip = pj.at("strip");
    } else if (f.kind == ground) {
      f.color2 = pj.at("asphalt").get<std::array<double, 3>>();
      for (const auto& r : pj.at("roads")) f.roads.push_back(r.get<std::array<double, 5>>());
    }
  } catch (const nlohmann::json::exception& e) {
    throw UsageError(std::string("bad colour function description: ") + e.what());
  }
  return f;
}

}  // namespace owt::synth

namespace owt {

std::array<float, 3> synth_true_colour(const nlohmann::json& colour, const Vec3& p) {
  auto c = synth::ColourFn::from_json(colour).eval(p);
  return {float(c[0]), float(c[1]), float(c[2])};
}

std::function<std::array<float, 3>(const Vec3&)> synth_colour_function(const nlohmann::json& colour) {
  auto f = std::make_shared<const synth::ColourFn>(synth::ColourFn::from_json(colour));
  return [f](const Vec3& p) {
    auto c = f->eval(p);
    return std::array<float, 3>{float(c[0]), float(c[1]), float(c[2])};
  };
}

}  // namespace owt
