// report.html: the run's visual QA page (self-contained HTML, pictures as data: URIs).
#include <owt/error.hpp>
#include <owt/io.hpp>
#include <owt/output.hpp>
#include <owt/render.hpp>
#include <owt/report_html.hpp>
#include <owt/texture.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

namespace owt {

namespace {

using nlohmann::json;

std::string base64(const std::string& in) {
  static const char* tbl = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((in.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < in.size(); i += 3) {
    const unsigned v = unsigned(uint8_t(in[i])) << 16 | unsigned(uint8_t(in[i + 1])) << 8 | unsigned(uint8_t(in[i + 2]));
    for (int k = 3; k >= 0; --k) out.push_back(tbl[(v >> (6 * k)) & 63]);
  }
  if (i < in.size()) {
    unsigned v = unsigned(uint8_t(in[i])) << 16;
    if (i + 1 < in.size()) v |= unsigned(uint8_t(in[i + 1])) << 8;
    out.push_back(tbl[(v >> 18) & 63]);
    out.push_back(tbl[(v >> 12) & 63]);
    out.push_back(i + 1 < in.size() ? tbl[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

std::string esc(const std::string& s) {
  std::string o;
  for (char c : s) {
    switch (c) {
      case '&': o += "&amp;"; break;
      case '<': o += "&lt;"; break;
      case '>': o += "&gt;"; break;
      case '"': o += "&quot;"; break;
      case '\'': o += "&#39;"; break;
      default: o.push_back(c);
    }
  }
  return o;
}

std::string text_of(const json& v) {
  if (v.is_string()) return v.get<std::string>();
  if (v.is_null()) return "";
  return v.dump();
}

std::string num(const json& v, const char* fmt) {
  if (!v.is_number()) return "–";
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v.get<double>());
  return buf;
}

const json& field(const json& o, const char* k) {
  static const json none;
  return o.is_object() && o.contains(k) ? o[k] : none;
}

const char* kStyle = R"CSS(
body{font-family:system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;margin:0;background:#f4f5f7;color:#1d232b}
header{background:#1d3557;color:#fff;padding:16px 24px}header h1{margin:0;font-size:22px}
header p{margin:4px 0 0;opacity:.85;font-size:14px}
main{padding:16px 24px;max-width:1400px}
section{margin-bottom:24px}h2{font-size:18px;margin:0 0 8px}
table{border-collapse:collapse;background:#fff;font-size:13px}td,th{border:1px solid #d8dde3;padding:4px 8px;text-align:left}
th{background:#eef1f5}td.n{text-align:right;font-variant-numeric:tabular-nums}
.cards{display:flex;flex-wrap:wrap;gap:16px}
.card{background:#fff;border:1px solid #d8dde3;border-radius:6px;padding:12px;box-shadow:0 1px 2px rgba(0,0,0,.06)}
.card h3{margin:0 0 6px;font-size:16px}.badge{display:inline-block;padding:1px 8px;border-radius:10px;font-size:12px;color:#fff;margin-left:6px}
.ok{background:#2a9d8f}.partial{background:#6a8fc9}.fallback{background:#e9a23b}.failed{background:#c0392b}
.reason{font-size:13px;color:#6b3a00;margin:4px 0}
.views{display:grid;grid-template-columns:auto auto;gap:6px;margin-top:8px}
.views figure{margin:0}.views img{display:block;border:1px solid #d8dde3}
figcaption{font-size:12px;color:#56606b}
ul.warn{background:#fff8e6;border:1px solid #f0d9a0;padding:8px 8px 8px 28px;font-size:13px;margin:0}
.figs td:first-child{color:#56606b}
)CSS";

}  // namespace

std::vector<BuildingPictures> render_building_pictures(const Source& source, const json& buildings,
                                                       const std::function<std::string(int)>& model_path,
                                                       const PictureParams& params) {
  std::vector<BuildingPictures> out;
  if (!buildings.is_array()) return out;
  RenderParams rp;
  rp.threads = params.threads;
  for (const json& b : buildings) {
    if (!b.is_object() || !b.contains("id") || !b["id"].is_number_integer()) continue;
    const int id = b["id"].get<int>();
    const std::string path = model_path(id);
    std::error_code ec;
    if (path.empty() || !std::filesystem::exists(path, ec)) continue;
    std::vector<std::string> warnings;
    const std::string ext = std::filesystem::path(path).extension().string();
    TriangleSoup model = ext == ".glb" || ext == ".gltf" ? read_gltf(path, &warnings) : read_obj(path, &warnings);
    if (model.num_faces() == 0) continue;
    const std::vector<Image> model_textures = load_textures(model);
    const RayCaster model_caster(model);
    BuildingPictures pics;
    pics.id = id;
    const std::vector<Camera> cams = views_around(model.bbox(), params.views, params.width, params.height);
    for (std::size_t i = 0; i < cams.size(); ++i) {
      const double az = std::fmod(225.0 + 360.0 * double(i) / double(cams.size()), 360.0);
      static const char* names[] = {"east", "north-east", "north", "north-west", "west", "south-west", "south", "south-east"};
      pics.view_names.push_back(std::string("from the ") + names[int(std::lround(az / 45.0)) % 8]);
      pics.source_png.push_back(encode_png(render_view(source.caster(), source.soup(), source.textures(), cams[i], rp)));
      pics.model_png.push_back(encode_png(render_view(model_caster, model, model_textures, cams[i], rp)));
    }
    out.push_back(std::move(pics));
  }
  return out;
}

std::string report_html(const json& report, const std::vector<BuildingPictures>& pictures) {
  std::ostringstream h;
  const json& params = field(report, "parameters");
  const json& georef = field(report, "georeference");
  const json& buildings = field(report, "buildings");
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\n"
    << "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; img-src data:; style-src 'unsafe-inline'\">\n"
    << "<title>owtbuild run report</title>\n<style>" << kStyle << "</style></head><body>\n";
  h << "<header><h1>owtbuild run report</h1><p>input: " << esc(text_of(field(params, "input")));
  if (georef.is_object()) {
    h << " · SRS " << esc(text_of(field(georef, "srs")));
    const json& llh = field(georef, "origin_lat_lon_height");
    if (llh.is_array() && llh.size() == 3)
      h << " · origin " << num(llh[0], "%.7f") << "°, " << num(llh[1], "%.7f") << "°, " << num(llh[2], "%.2f") << " m";
  }
  h << " · total " << num(field(report, "total_seconds"), "%.1f") << " s · peak memory "
    << num(field(report, "peak_memory_mb"), "%.0f") << " MiB</p></header>\n<main>\n";

  // Summary of the buildings: every status by name, in a fixed order (ok, partial, fallback,
  // failed), then any other status the report carries, so no model is counted under another's name.
  std::vector<std::pair<std::string, std::size_t>> by_status = {{"ok", 0}, {"partial", 0}, {"fallback", 0}, {"failed", 0}};
  if (buildings.is_array())
    for (const json& b : buildings) {
      const std::string s = text_of(field(b, "status"));
      auto it = std::find_if(by_status.begin(), by_status.end(), [&](const auto& e) { return e.first == s; });
      if (it == by_status.end()) by_status.emplace_back(s.empty() ? "unknown" : s, 1);
      else ++it->second;
    }
  h << "<section id=\"summary\"><h2>Buildings</h2><p>" << (buildings.is_array() ? buildings.size() : 0) << (buildings.is_array() && buildings.size() == 1 ? " building: " : " buildings: ");
  for (std::size_t i = 0; i < by_status.size(); ++i)
    h << (i ? ", " : "") << by_status[i].second << " " << esc(by_status[i].first);
  h << ".</p>\n<div class=\"cards\">\n";
  if (buildings.is_array())
    for (const json& b : buildings) {
      const int id = field(b, "id").is_number_integer() ? field(b, "id").get<int>() : -1;
      const std::string status = text_of(field(b, "status"));
      const std::string cls = status == "ok" || status == "partial" || status == "fallback" ? status : "failed";
      h << "<div class=\"card building\" data-id=\"" << id << "\" data-status=\"" << esc(status) << "\"><h3>Building "
        << id << "<span class=\"badge " << cls << "\">" << esc(status) << "</span></h3>\n";
      const std::string reason = text_of(field(b, "reason"));
      if (!reason.empty()) h << "<p class=\"reason\">" << esc(reason) << "</p>\n";
      const json& d = field(b, "distance_to_remeshed");
      h << "<table class=\"figs\">"
        << "<tr><td>polygons</td><td class=\"n\">" << num(field(b, "polygons"), "%.0f") << "</td>"
        << "<td>triangles</td><td class=\"n\">" << num(field(b, "faces"), "%.0f") << "</td></tr>"
        << "<tr><td>volume</td><td class=\"n\">" << num(field(b, "volume_m3"), "%.1f") << " m³</td>"
        << "<td>texture coverage</td><td class=\"n\">"
        << (field(b, "texture_coverage").is_number() ? num(field(b, "texture_coverage").get<double>() * 100, "%.1f") + " %" : "–")
        << "</td></tr>"
        << "<tr><td>distance to remeshed rms</td><td class=\"n\">" << num(field(d, "rms"), "%.3f") << " m</td>"
        << "<td>p95 / max</td><td class=\"n\">" << num(field(d, "p95"), "%.3f") << " / " << num(field(d, "max"), "%.3f")
        << " m</td></tr>";
      const json& c = field(b, "distance_to_capture");
      if (c.is_object())
        h << "<tr><td>to the capture median</td><td class=\"n\">" << num(field(c, "median"), "%.3f") << " m</td>"
          << "<td>p90 / hidden</td><td class=\"n\">" << num(field(c, "p90"), "%.3f") << " m / "
          << (field(c, "hidden_share").is_number() ? num(field(c, "hidden_share").get<double>() * 100, "%.0f") + " %" : "–")
          << "</td></tr>";
      h << "<tr><td>walls moved to observed walls</td><td class=\"n\">" << num(field(b, "walls_moved"), "%.0f")
        << "</td><td></td><td></td></tr></table>\n";
      const BuildingPictures* pics = nullptr;
      for (const BuildingPictures& p : pictures)
        if (p.id == id) pics = &p;
      if (pics) {
        h << "<div class=\"views\">\n";
        for (std::size_t i = 0; i < pics->source_png.size() && i < pics->model_png.size(); ++i) {
          const std::string name = i < pics->view_names.size() ? pics->view_names[i] : "";
          h << "<figure><img class=\"view source\" alt=\"source " << esc(name) << "\" src=\"data:image/png;base64,"
            << base64(pics->source_png[i]) << "\"><figcaption>source, " << esc(name) << "</figcaption></figure>\n"
            << "<figure><img class=\"view model\" alt=\"model " << esc(name) << "\" src=\"data:image/png;base64,"
            << base64(pics->model_png[i]) << "\"><figcaption>model, " << esc(name) << "</figcaption></figure>\n";
        }
        h << "</div>\n";
      } else {
        h << "<p class=\"reason\">no model was written, so there is no picture</p>\n";
      }
      h << "</div>\n";
    }
  h << "</div></section>\n";

  // Stages and timings.
  const json& stages = field(report, "stages");
  std::vector<std::string> warnings;
  h << "<section id=\"stages\"><h2>Stages</h2><table><tr><th>stage</th><th>seconds</th><th>peak memory (MiB)</th><th>warnings</th></tr>\n";
  if (stages.is_array())
    for (const json& s : stages) {
      const json& w = field(s, "warnings");
      const std::size_t nw = w.is_array() ? w.size() : 0;
      if (w.is_array())
        for (const json& x : w) warnings.push_back(text_of(field(s, "name")) + ": " + text_of(x));
      h << "<tr><td>" << esc(text_of(field(s, "name"))) << "</td><td class=\"n\">" << num(field(s, "seconds"), "%.2f")
        << "</td><td class=\"n\">" << num(field(s, "peak_memory_mb"), "%.0f") << "</td><td class=\"n\">" << nw << "</td></tr>\n";
    }
  h << "</table></section>\n<section id=\"warnings\"><h2>Warnings</h2>\n";
  if (warnings.empty()) {
    h << "<p>none</p>\n";
  } else {
    h << "<ul class=\"warn\">\n";
    for (const std::string& w : warnings) h << "<li>" << esc(w) << "</li>\n";
    h << "</ul>\n";
  }
  h << "</section>\n<section id=\"parameters\"><h2>Parameters</h2><table>\n";
  // Nested parameter groups (remesh, segment, ...) as one row per leaf, "group.name".
  std::function<void(const json&, const std::string&)> rows = [&](const json& o, const std::string& prefix) {
    for (auto it = o.begin(); it != o.end(); ++it) {
      if (it.value().is_object()) rows(it.value(), prefix + it.key() + ".");
      else h << "<tr><td>" << esc(prefix + it.key()) << "</td><td>" << esc(text_of(it.value())) << "</td></tr>\n";
    }
  };
  if (params.is_object()) rows(params, "");
  h << "</table></section>\n</main></body></html>\n";
  return h.str();
}

void write_report_html(const std::string& path, const json& report, const std::vector<BuildingPictures>& pictures) {
  const std::string page = report_html(report, pictures);
  write_atomically(path, [&](const std::string& tmp) {
    std::ofstream o(tmp, std::ios::binary);
    o << page;
    if (!o) throw std::runtime_error(tmp + ": write failed");
  });
}

}  // namespace owt
