// Georeference conversions (GeographicLib): UTM (EPSG:326zz/327zz) and ENU:lat,lon frames.
#include <owt/error.hpp>
#include <owt/georef.hpp>

#include <GeographicLib/Geocentric.hpp>
#include <GeographicLib/LocalCartesian.hpp>
#include <GeographicLib/UTMUPS.hpp>

#include <cstdlib>
#include <string>

namespace owt {

namespace {
struct ParsedSrs {
  enum Kind { utm, enu } kind;
  int zone = 0;
  bool north = true;
  double lat0 = 0, lon0 = 0;
};

ParsedSrs parse_srs(const std::string& srs) {
  ParsedSrs p{};
  if (srs.rfind("EPSG:", 0) == 0) {
    const std::string code = srs.substr(5);
    char* end = nullptr;
    long c = std::strtol(code.c_str(), &end, 10);
    if (code.empty() || *end != '\0') throw UsageError("malformed SRS '" + srs + "'");
    if (c > 32600 && c <= 32660) { p.kind = ParsedSrs::utm; p.zone = int(c - 32600); p.north = true; return p; }
    if (c > 32700 && c <= 32760) { p.kind = ParsedSrs::utm; p.zone = int(c - 32700); p.north = false; return p; }
    throw UsageError("unsupported SRS '" + srs + "' (supported: EPSG:326zz, EPSG:327zz, ENU:lat,lon)");
  }
  if (srs.rfind("ENU:", 0) == 0) {
    const std::string rest = srs.substr(4);
    const auto comma = rest.find(',');
    if (comma == std::string::npos) throw UsageError("malformed SRS '" + srs + "' (expected ENU:lat,lon)");
    char* e1 = nullptr;
    char* e2 = nullptr;
    const std::string a = rest.substr(0, comma), b = rest.substr(comma + 1);
    p.lat0 = std::strtod(a.c_str(), &e1);
    p.lon0 = std::strtod(b.c_str(), &e2);
    if (a.empty() || b.empty() || *e1 != '\0' || *e2 != '\0' || !(p.lat0 >= -90 && p.lat0 <= 90) ||
        !(p.lon0 >= -180 && p.lon0 <= 180))
      throw UsageError("malformed SRS '" + srs + "' (expected ENU:lat,lon in degrees)");
    p.kind = ParsedSrs::enu;
    return p;
  }
  throw UsageError("unsupported SRS '" + srs + "' (supported: EPSG:326zz, EPSG:327zz, ENU:lat,lon)");
}
}  // namespace

void validate_srs(const std::string& srs) { parse_srs(srs); }

int epsg_code(const Georef& g) {
  if (!g.known()) throw UsageError("no SRS known for this input");
  ParsedSrs p = parse_srs(g.srs);
  if (p.kind == ParsedSrs::utm) return (p.north ? 32600 : 32700) + p.zone;
  return 4979;
}

Geodetic local_to_geodetic(const Georef& g, const Vec3& local) {
  ParsedSrs p = parse_srs(g.srs);
  const Vec3 s = g.origin + local;
  Geodetic out;
  if (p.kind == ParsedSrs::utm) {
    GeographicLib::UTMUPS::Reverse(p.zone, p.north, s.x, s.y, out.lat_deg, out.lon_deg);
    out.height_m = s.z;
  } else {
    // ENU frame tangent at (lat0, lon0, 0); SRSOrigin is an offset in that frame.
    GeographicLib::LocalCartesian lc(p.lat0, p.lon0, 0.0, GeographicLib::Geocentric::WGS84());
    lc.Reverse(s.x, s.y, s.z, out.lat_deg, out.lon_deg, out.height_m);
  }
  return out;
}

Vec3 local_to_ecef(const Georef& g, const Vec3& local) {
  Geodetic geo = local_to_geodetic(g, local);
  Vec3 e;
  GeographicLib::Geocentric::WGS84().Forward(geo.lat_deg, geo.lon_deg, geo.height_m, e.x, e.y, e.z);
  return e;
}

Vec3 geodetic_to_local(const Georef& g, const Geodetic& geo) {
  ParsedSrs p = parse_srs(g.srs);
  Vec3 s;
  if (p.kind == ParsedSrs::utm) {
    int zone = 0;
    bool north = true;
    // Force the production's zone so points near a zone edge stay in the same frame.
    GeographicLib::UTMUPS::Forward(geo.lat_deg, geo.lon_deg, zone, north, s.x, s.y, p.zone);
    if (north != p.north) s.y += north ? -10000000.0 : 10000000.0;
    s.z = geo.height_m;
  } else {
    GeographicLib::LocalCartesian lc(p.lat0, p.lon0, 0.0, GeographicLib::Geocentric::WGS84());
    lc.Forward(geo.lat_deg, geo.lon_deg, geo.height_m, s.x, s.y, s.z);
  }
  return s - g.origin;
}

}  // namespace owt
