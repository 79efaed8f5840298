/// Hand-made real-data references and the matching of a run's instances against them (see
/// include/owt/reference.hpp and docs/quality.md).
#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/json_text.hpp>
#include <owt/reference.hpp>

#include "lod/footprint.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>

namespace owt {
namespace fs = std::filesystem;

const char* to_string(ReferenceMatch m) {
  switch (m) {
    case ReferenceMatch::found: return "found";
    case ReferenceMatch::merged: return "merged";
    case ReferenceMatch::split: return "split";
    case ReferenceMatch::missed: return "missed";
  }
  return "missed";
}

namespace {

int64_t cell_key(int64_t ix, int64_t iy) { return (ix << 32) ^ (iy & 0xffffffffLL); }

/// Cells whose centre lies inside the ring, sorted.
std::vector<int64_t> ring_cells(const std::vector<std::array<double, 2>>& footprint, double cell) {
  if (footprint.size() < 3) return {};
  lod_detail::Ring2 r;
  for (const auto& p : footprint) r.push_back({p[0], p[1]});
  double x0 = r[0].x, x1 = x0, y0 = r[0].y, y1 = y0;
  for (const lod_detail::P2& p : r) {
    x0 = std::min(x0, p.x);
    x1 = std::max(x1, p.x);
    y0 = std::min(y0, p.y);
    y1 = std::max(y1, p.y);
  }
  std::vector<int64_t> out;
  for (int64_t iy = int64_t(std::floor(y0 / cell)); iy <= int64_t(std::floor(y1 / cell)); ++iy)
    for (int64_t ix = int64_t(std::floor(x0 / cell)); ix <= int64_t(std::floor(x1 / cell)); ++ix)
      if (lod_detail::point_in_ring(r, {(double(ix) + 0.5) * cell, (double(iy) + 0.5) * cell}))
        out.push_back(cell_key(ix, iy));
  std::sort(out.begin(), out.end());
  return out;
}

std::size_t common_cells(const std::vector<int64_t>& a, const std::vector<int64_t>& b) {
  std::size_t n = 0;
  for (std::size_t i = 0, j = 0; i < a.size() && j < b.size();) {
    if (a[i] < b[j]) ++i;
    else if (b[j] < a[i]) ++j;
    else { ++n; ++i; ++j; }
  }
  return n;
}

/// The string member `key` of a JSON object, or "" when it is absent or not a string.
std::string string_member(const nlohmann::json& obj, const char* key) {
  if (!obj.is_object() || !obj.contains(key) || !obj[key].is_string()) return {};
  return obj[key].get<std::string>();
}

double finite_number(const nlohmann::json& v, const std::string& file, const std::string& what) {
  if (!v.is_number() || !std::isfinite(v.get<double>())) throw InputError(file, what + ": coordinates must be finite numbers");
  return v.get<double>();
}

}  // namespace

std::vector<ReferenceBuilding> read_reference(const std::string& path) {
  const std::string text = read_file_bytes(path);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) throw InputError(path, "not a JSON object");
  if (string_member(j, "type") != "FeatureCollection" || !j.contains("features") || !j["features"].is_array())
    throw InputError(path, "not a GeoJSON FeatureCollection with a features array");
  if (j["features"].empty()) throw InputError(path, "the reference has no features");
  std::vector<ReferenceBuilding> out;
  std::set<std::string> ids;
  for (std::size_t k = 0; k < j["features"].size(); ++k) {
    const nlohmann::json& f = j["features"][k];
    const std::string where = "feature " + std::to_string(k);
    if (!f.is_object() || !f.contains("properties") || !f["properties"].is_object())
      throw InputError(path, where + " has no properties object");
    const nlohmann::json& pr = f["properties"];
    ReferenceBuilding b;
    if (!pr.contains("id") || !pr["id"].is_string() || pr["id"].get<std::string>().empty())
      throw InputError(path, where + " has no string property id");
    b.id = pr["id"].get<std::string>();
    if (!ids.insert(b.id).second) throw InputError(path, "two features have the id '" + b.id + "'");
    if (pr.contains("roof") && pr["roof"].is_string()) b.roof = pr["roof"].get<std::string>();
    if (pr.contains("whole")) {
      if (!pr["whole"].is_boolean()) throw InputError(path, "building " + b.id + ": whole must be true or false");
      b.whole = pr["whole"].get<bool>();
    }
    if (pr.contains("note") && pr["note"].is_string()) b.note = pr["note"].get<std::string>();
    const nlohmann::json* g = f.contains("geometry") ? &f["geometry"] : nullptr;
    if (!g || !g->is_object() || string_member(*g, "type") != "Polygon" || !g->contains("coordinates") ||
        !(*g)["coordinates"].is_array() || (*g)["coordinates"].empty() || !(*g)["coordinates"][0].is_array())
      throw InputError(path, "building " + b.id + " has no Polygon geometry");
    for (const nlohmann::json& p : (*g)["coordinates"][0]) {
      if (!p.is_array() || p.size() < 2) throw InputError(path, "building " + b.id + ": a position is not [x, y]");
      b.footprint.push_back({finite_number(p[0], path, "building " + b.id), finite_number(p[1], path, "building " + b.id)});
    }
    if (b.footprint.size() > 1 && b.footprint.front() == b.footprint.back()) b.footprint.pop_back();  // GeoJSON closes rings
    if (b.footprint.size() < 3) throw InputError(path, "building " + b.id + ": its footprint has fewer than 3 points");
    out.push_back(std::move(b));
  }
  return out;
}

std::vector<std::vector<int64_t>> instance_footprints(const TriangleSoup& surface, const std::vector<int32_t>& building,
                                                      double cell) {
  if (!(cell > 0)) throw UsageError("reference: cell must be > 0, got " + std::to_string(cell));
  if (building.size() != surface.num_faces())
    throw UsageError("reference: one building id per face expected");
  int n = 0;
  for (int32_t b : building) n = std::max(n, b + 1);
  std::vector<std::vector<int64_t>> cells(static_cast<std::size_t>(n));
  for (std::size_t f = 0; f < surface.num_faces(); ++f) {
    const int32_t b = building[f];
    if (b < 0) continue;
    const Vec3 a = surface.corner(f, 0), p = surface.corner(f, 1), c = surface.corner(f, 2);
    const double area2 = (p.x - a.x) * (c.y - a.y) - (p.y - a.y) * (c.x - a.x);
    if (!(std::abs(area2) > 0)) continue;  // a wall projects to a line
    const int64_t ix0 = int64_t(std::floor(std::min({a.x, p.x, c.x}) / cell));
    const int64_t ix1 = int64_t(std::floor(std::max({a.x, p.x, c.x}) / cell));
    const int64_t iy0 = int64_t(std::floor(std::min({a.y, p.y, c.y}) / cell));
    const int64_t iy1 = int64_t(std::floor(std::max({a.y, p.y, c.y}) / cell));
    for (int64_t iy = iy0; iy <= iy1; ++iy)
      for (int64_t ix = ix0; ix <= ix1; ++ix) {
        const double x = (double(ix) + 0.5) * cell, y = (double(iy) + 0.5) * cell;
        const double w0 = (p.x - x) * (c.y - y) - (p.y - y) * (c.x - x);
        const double w1 = (c.x - x) * (a.y - y) - (c.y - y) * (a.x - x);
        const double w2 = (a.x - x) * (p.y - y) - (a.y - y) * (p.x - x);
        const bool in = area2 > 0 ? (w0 >= 0 && w1 >= 0 && w2 >= 0) : (w0 <= 0 && w1 <= 0 && w2 <= 0);
        if (in) cells[std::size_t(b)].push_back(cell_key(ix, iy));
      }
  }
  for (auto& c : cells) {
    std::sort(c.begin(), c.end());
    c.erase(std::unique(c.begin(), c.end()), c.end());
  }
  return cells;
}

ReferenceComparison compare_with_reference(const std::vector<ReferenceBuilding>& reference,
                                           const std::vector<std::vector<int64_t>>& instance_cells,
                                           const ReferenceMatchParams& params) {
  const auto share = [](double v, const char* field) {
    if (!(v > 0 && v <= 1)) throw UsageError(std::string("reference: ") + field + " must be in (0, 1], got " + std::to_string(v));
  };
  if (!(params.cell > 0)) throw UsageError("reference: cell must be > 0, got " + std::to_string(params.cell));
  share(params.found_share, "found_share");
  share(params.touch_share, "touch_share");
  share(params.inside_share, "inside_share");
  const double cell_area = params.cell * params.cell;
  const std::size_t nr = reference.size(), ni = instance_cells.size();
  std::vector<std::vector<int64_t>> ref_cells(nr);
  std::vector<int64_t> all_ref;
  for (std::size_t r = 0; r < nr; ++r) {
    ref_cells[r] = ring_cells(reference[r].footprint, params.cell);
    all_ref.insert(all_ref.end(), ref_cells[r].begin(), ref_cells[r].end());
  }
  std::sort(all_ref.begin(), all_ref.end());
  all_ref.erase(std::unique(all_ref.begin(), all_ref.end()), all_ref.end());

  // shares[r][i]: the share of reference building r that instance i covers.
  std::vector<std::vector<double>> shares(nr, std::vector<double>(ni, 0.0));
  for (std::size_t r = 0; r < nr; ++r)
    for (std::size_t i = 0; i < ni; ++i)
      if (!ref_cells[r].empty())
        shares[r][i] = double(common_cells(ref_cells[r], instance_cells[i])) / double(ref_cells[r].size());

  ReferenceComparison out;
  for (std::size_t r = 0; r < nr; ++r) {
    ReferenceBuildingMatch m;
    m.area = double(ref_cells[r].size()) * cell_area;
    int best = -1;
    double touched = 0;
    for (std::size_t i = 0; i < ni; ++i) {
      if (best < 0 || shares[r][i] > shares[r][std::size_t(best)]) best = int(i);
      if (shares[r][i] >= params.touch_share) {
        m.instances.push_back(int(i));
        touched += shares[r][i];
      }
    }
    m.best_share = best >= 0 ? shares[r][std::size_t(best)] : 0.0;
    if (best >= 0 && m.best_share >= params.found_share) {
      m.instance = best;
      bool covers_another = false;
      for (std::size_t o = 0; o < nr; ++o)
        if (o != r && shares[o][std::size_t(best)] >= params.found_share) covers_another = true;
      m.match = covers_another ? ReferenceMatch::merged : ReferenceMatch::found;
    } else if (m.instances.size() >= 2 && touched >= params.found_share) {
      m.match = ReferenceMatch::split;
    } else {
      m.match = ReferenceMatch::missed;
    }
    out.buildings.push_back(std::move(m));
  }
  for (std::size_t i = 0; i < ni; ++i) {
    InstanceMatch im;
    im.instance = int(i);
    im.area = double(instance_cells[i].size()) * cell_area;
    im.inside_share =
        instance_cells[i].empty() ? 0.0 : double(common_cells(instance_cells[i], all_ref)) / double(instance_cells[i].size());
    im.in_reference = im.inside_share >= params.inside_share;
    out.instances.push_back(im);
  }
  return out;
}

namespace {

/// Median of the finite values (NaN when there are none).
double median(std::vector<double> v) {
  v.erase(std::remove_if(v.begin(), v.end(), [](double x) { return !std::isfinite(x); }), v.end());
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace

nlohmann::json evaluate_against_reference(const std::string& run_dir, const std::string& reference_path,
                                          const ReferenceMatchParams& params) {
  const std::vector<ReferenceBuilding> all_reference = read_reference(reference_path);
  const fs::path dir(run_dir);
  const std::string seg_path = (dir / "segmented.ply").string();
  const std::string report_path = (dir / "report.json").string();
  std::error_code ec;
  if (!fs::is_regular_file(seg_path, ec)) throw InputError(run_dir, "no segmented.ply (expected a run output folder)");
  std::vector<std::string> warnings;
  const PlyMesh ply = read_ply(seg_path, &warnings);
  const std::vector<int32_t>* building = nullptr;
  for (const auto& [name, values] : ply.face_int_properties)
    if (name == "building") building = &values;
  if (!building) throw InputError(seg_path, "no int face property 'building' (expected a segmented PLY)");
  // Only the reference buildings whose footprint centre lies in the run's extent are judged
  // (a run over an AOI of the capture).
  const Box3 box = ply.soup.bbox();
  std::vector<ReferenceBuilding> judged;
  std::vector<std::string> outside;
  for (const ReferenceBuilding& rb : all_reference) {
    double cx = 0, cy = 0;
    for (const auto& p : rb.footprint) {
      cx += p[0] / double(rb.footprint.size());
      cy += p[1] / double(rb.footprint.size());
    }
    if (cx >= box.min.x && cx <= box.max.x && cy >= box.min.y && cy <= box.max.y) judged.push_back(rb);
    else outside.push_back(rb.id);
  }
  const std::vector<ReferenceBuilding>& reference = judged;
  const ReferenceComparison cmp =
      compare_with_reference(reference, instance_footprints(ply.soup, *building, params.cell), params);

  // The models of the run, by instance id.
  std::map<int, nlohmann::json> models;
  if (fs::is_regular_file(report_path, ec)) {
    const nlohmann::json rep = nlohmann::json::parse(read_file_bytes(report_path), nullptr, false);
    if (rep.is_discarded() || !rep.is_object()) throw InputError(report_path, "not a JSON object");
    if (rep.contains("buildings") && rep["buildings"].is_array())
      for (const nlohmann::json& b : rep["buildings"])
        if (b.is_object() && b.contains("id") && b["id"].is_number_integer()) models[b["id"].get<int>()] = b;
  }

  nlohmann::json list = nlohmann::json::array();
  std::map<std::string, int> counts_all, counts_whole;
  int whole = 0, whole_ok = 0, cut = 0, cut_partial = 0;
  std::vector<double> rms_to, rms_from, p95_to, median_to, p90_to, median_own, p90_own;
  for (std::size_t r = 0; r < reference.size(); ++r) {
    const ReferenceBuilding& rb = reference[r];
    const ReferenceBuildingMatch& m = cmp.buildings[r];
    nlohmann::json jb = {{"id", rb.id},
                         {"roof", rb.roof},
                         {"whole", rb.whole},
                         {"match", to_string(m.match)},
                         {"area_m2", m.area},
                         {"best_share", m.best_share},
                         {"instances", m.instances}};
    ++counts_all[to_string(m.match)];
    if (rb.whole) {
      ++whole;
      ++counts_whole[to_string(m.match)];
    } else {
      ++cut;
    }
    if (m.instance >= 0) {
      jb["instance"] = m.instance;
      auto it = models.find(m.instance);
      if (it != models.end()) {
        const nlohmann::json& mo = it->second;
        const std::string status = string_member(mo, "status");
        jb["status"] = status;
        jb["method"] = string_member(mo, "method");
        // Model -> source: to every remeshed face near the model (walls the segmentation gave
        // to the ground count as captured); model -> own faces: to the faces labelled as it.
        if (mo.contains("distance_to_capture")) jb["model_to_source"] = mo["distance_to_capture"];
        if (mo.contains("distance_to_remeshed")) jb["model_to_own_faces"] = mo["distance_to_remeshed"];
        if (mo.contains("distance_from_remeshed")) jb["source_to_model"] = mo["distance_from_remeshed"];
        if (m.match == ReferenceMatch::found && rb.whole && status == "ok") {
          ++whole_ok;
          const auto get = [&](const char* key, const char* stat) {
            return mo.contains(key) && mo[key].contains(stat) && mo[key][stat].is_number() ? mo[key][stat].get<double>() : NAN;
          };
          rms_to.push_back(get("distance_to_capture", "rms"));
          rms_from.push_back(get("distance_from_remeshed", "rms"));
          p95_to.push_back(get("distance_to_capture", "p95"));
          median_to.push_back(get("distance_to_capture", "median"));
          p90_to.push_back(get("distance_to_capture", "p90"));
          median_own.push_back(get("distance_to_remeshed", "median"));
          p90_own.push_back(get("distance_to_remeshed", "p90"));
        }
        if (m.match == ReferenceMatch::found && !rb.whole && status == "partial") ++cut_partial;
      }
    }
    if (!rb.note.empty()) jb["note"] = rb.note;
    list.push_back(std::move(jb));
  }
  nlohmann::json inst = nlohmann::json::array();
  std::vector<int> not_in_reference;
  for (const InstanceMatch& im : cmp.instances) {
    if (im.area <= 0) continue;  // an id without faces
    inst.push_back({{"instance", im.instance}, {"area_m2", im.area}, {"inside_share", im.inside_share},
                    {"in_reference", im.in_reference}});
    if (!im.in_reference) not_in_reference.push_back(im.instance);
  }
  const double ok_share = whole > 0 ? double(whole_ok) / double(whole) : NAN;
  const double med_to = median(rms_to), med_p95 = median(p95_to);
  const double med_median = median(median_to), med_p90 = median(p90_to);
  nlohmann::json summary = {
      {"reference_buildings", reference.size()},
      {"outside_the_run", outside},
      {"whole", whole},
      {"cut_by_capture_edge", cut},
      {"whole_by_match", counts_whole},
      {"all_by_match", counts_all},
      {"whole_found_ok", whole_ok},
      {"whole_ok_share", json_number(ok_share)},
      {"cut_found_partial", cut_partial},
      {"median_model_to_source_rms", json_number(med_to)},
      {"median_source_to_model_rms", json_number(median(rms_from))},
      {"median_model_to_source_p95", json_number(med_p95)},
      {"median_model_to_source_median", json_number(med_median)},
      {"median_model_to_source_p90", json_number(med_p90)},
      {"median_model_to_own_faces_median", json_number(median(median_own))},
      {"median_model_to_own_faces_p90", json_number(median(p90_own))},
      {"instances_not_in_reference", not_in_reference},
      {"targets",
       {{"whole_ok_share_at_least_0.9", std::isfinite(ok_share) && ok_share >= 0.9},
        {"model_to_source_median_at_most_0.15", std::isfinite(med_median) && med_median <= 0.15},
        {"model_to_source_p90_at_most_0.5", std::isfinite(med_p90) && med_p90 <= 0.5},
        {"no_instance_outside_the_reference", not_in_reference.empty()}}}};
  return {{"what", "reference"},
          {"reference", fs::absolute(reference_path).lexically_normal().string()},
          {"result", fs::absolute(run_dir).lexically_normal().string()},
          {"summary", summary},
          {"buildings", list},
          {"instances", inst},
          {"warnings", warnings}};
}

}  // namespace owt
