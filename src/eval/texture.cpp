/// Texture measures of docs/quality.md: colour of a textured mesh (UVs + atlas) against the true
/// colour functions of a truth at the nearest true surface point; area-uniform stratified
/// deterministic samples, PSNR / MAE / coverage overall and per class of true surface.
#include <owt/error.hpp>
#include <owt/eval.hpp>
#include <owt/synth.hpp>
#include <owt/texture.hpp>

#include "measure/nearest.hpp"

#include <algorithm>
#include <cmath>
#include <map>

namespace owt {

namespace {

/// Adds one colour function; throws UsageError naming the surface when it cannot be evaluated.
uint32_t add_fn(ColouredSurface& cs, const nlohmann::json& colour, const std::string& cls, const std::string& where) {
  if (colour.is_null()) throw UsageError("texture not measurable: " + where + " has no colour function");
  try {
    cs.fns.push_back(synth_colour_function(colour));
  } catch (const UsageError& e) {
    const std::string fn = colour.is_object() && colour.contains("fn") && colour["fn"].is_string()
                               ? colour["fn"].get<std::string>() : std::string("?");
    throw UsageError("texture not measurable: " + where + " uses colour function '" + fn +
                     "', which this evaluator does not know (" + e.what() + ")");
  }
  cs.fn_class.push_back(cls);
  return uint32_t(cs.fns.size() - 1);
}

void add_face(ColouredSurface& cs, const TrueFace& f, int building) {
  const uint32_t fn = add_fn(cs, f.color, f.type, "building " + std::to_string(building) + " face " + std::to_string(f.id));
  const std::size_t n = triangulate_polygon(f.polygon, cs.soup);
  cs.face_fn.insert(cs.face_fn.end(), n, fn);
}


struct Acc {
  double se = 0, ae = 0;
  std::size_t samples = 0, scored = 0, covered = 0;
  void add(const Acc& o) {
    se += o.se;
    ae += o.ae;
    samples += o.samples;
    scored += o.scored;
    covered += o.covered;
  }
  TextureStats stats() const {
    TextureStats s;
    s.samples = samples;
    s.scored = scored;
    s.covered = covered;
    s.coverage = scored ? double(covered) / double(scored) : 0.0;
    if (covered) {
      const double mse = se / (3.0 * double(covered));
      s.mae = ae / (3.0 * double(covered));
      s.psnr = psnr_from_mse(mse);
    }
    return s;
  }
};

}  // namespace

ColouredSurface true_coloured_surface(const Truth& truth) {
  ColouredSurface cs;
  TriangleSoup terrain = load_true_terrain(truth);
  if (terrain.num_faces() > 0) {
    const uint32_t fn = add_fn(cs, truth.terrain_color, "ground", "the terrain");
    cs.soup = std::move(terrain);
    cs.face_fn.assign(cs.soup.num_faces(), fn);
  }
  for (const TrueBuilding& b : truth.buildings)
    for (const TrueFace& f : b.faces)
      if (f.type == "wall" || f.type == "roof") add_face(cs, f, b.id);
  if (cs.soup.num_faces() == 0) throw InputError(truth.dir, "the truth has neither terrain nor building walls/roofs");
  return cs;
}

ColouredSurface true_coloured_building(const TrueBuilding& building) {
  ColouredSurface cs;
  for (const TrueFace& f : building.faces) add_face(cs, f, building.id);
  return cs;
}

TextureQuality texture_quality(const TriangleSoup& textured, const std::vector<Image>& textures,
                               const ColouredSurface& truth, const TextureEvalParams& params) {
  if (!(params.samples_per_m2 > 0) || !std::isfinite(params.samples_per_m2))
    throw UsageError("texture: sample density must be a positive number");
  if (params.max_samples == 0) throw UsageError("texture: max_samples must be at least 1");
  if (!(params.max_distance > 0)) throw UsageError("texture: max_distance must be positive");
  if (truth.face_fn.size() != truth.soup.num_faces()) throw UsageError("texture: one colour function per true triangle");
  TextureQuality q;
  const std::size_t nf = textured.num_faces();
  std::vector<double> cdf(nf);
  double total = 0;
  std::size_t last = 0;
  for (std::size_t f = 0; f < nf; ++f) {
    const double a = triangle_area(textured.corner(f, 0), textured.corner(f, 1), textured.corner(f, 2));
    if (std::isfinite(a) && a > 0) {
      total += a;
      last = f;
    }
    cdf[f] = total;
  }
  if (!(total > 0) || truth.soup.num_faces() == 0) return q;
  const double want = std::ceil(total * params.samples_per_m2);
  const std::size_t n = want < double(params.max_samples) ? std::max<std::size_t>(1, std::size_t(want)) : params.max_samples;

  const measure_detail::NearestTriangle nearest(truth.soup);
  const std::size_t nclass = truth.fns.size();
  // Per sample: class index and squared / absolute error, written in parallel, summed in order.
  struct S {
    int32_t fn = -1;  // -1: not scored
    bool covered = false;
    float se = 0, ae = 0;
  };
  std::vector<S> out(n);
  measure_detail::parallel_for_index(n, params.threads, [&](std::size_t b, std::size_t e) {
    for (std::size_t i = b; i < e; ++i) {
      const double u = (double(i) + measure_detail::unit_random(params.seed, i, 0)) / double(n) * total;
      std::size_t f = std::size_t(std::upper_bound(cdf.begin(), cdf.end(), u) - cdf.begin());
      if (f >= nf) f = last;
      const double s = std::sqrt(measure_detail::unit_random(params.seed, i, 1)), r2 = measure_detail::unit_random(params.seed, i, 2);
      const std::array<double, 3> bc{1 - s, s * (1 - r2), s * r2};
      const Vec3 p = textured.corner(f, 0) * bc[0] + textured.corner(f, 1) * bc[1] + textured.corner(f, 2) * bc[2];
      const auto hit = nearest.nearest(p);
      if (!(hit.distance <= params.max_distance)) continue;
      S& r = out[i];
      r.fn = int32_t(truth.face_fn[hit.face]);
      const int32_t m = textured.material_of(f);
      if (!textured.has_uvs() || m < 0 || std::size_t(m) >= textures.size() || textures[std::size_t(m)].empty()) continue;
      const auto c = sample_texture(textured, textures, f, bc);
      bool bg = true;
      for (int k = 0; k < 3; ++k) bg = bg && std::lround(c[k] * 255.0f) == params.background[k];
      if (bg) continue;
      r.covered = true;
      const auto t = truth.fns[std::size_t(r.fn)](hit.point);
      for (int k = 0; k < 3; ++k) {
        const double d = 255.0 * (double(c[k]) - double(t[k]));
        r.se += float(d * d);
        r.ae += float(std::fabs(d));
      }
    }
  });
  std::map<std::string, Acc> by_class;
  Acc all;
  std::vector<Acc> per_fn(nclass);
  for (const S& r : out) {
    ++all.samples;
    if (r.fn < 0) continue;
    Acc& a = per_fn[std::size_t(r.fn)];
    ++a.scored;
    ++a.samples;
    if (!r.covered) continue;
    ++a.covered;
    a.se += r.se;
    a.ae += r.ae;
  }
  for (std::size_t k = 0; k < nclass; ++k) {
    const Acc& a = per_fn[k];
    by_class[truth.fn_class[k]].add(a);
    if (truth.fn_class[k] == "floor") continue;  // never seen: reported per class only
    const std::size_t samples = all.samples;
    all.add(a);
    all.samples = samples;  // all.samples counts every sample, scored or not
  }
  q.all = all.stats();
  for (const auto& [name, a] : by_class) q.classes.emplace_back(name, a.stats());
  return q;
}

}  // namespace owt
