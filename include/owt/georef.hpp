#pragma once
/// Georeference of a production: its spatial reference system and the origin the local
/// coordinates are relative to. Conversions use GeographicLib (WGS84).
#include <owt/vec.hpp>

#include <string>

namespace owt {

struct Georef {
  /// "EPSG:326zz" / "EPSG:327zz" (WGS84 / UTM zone zz N/S), "ENU:lat,lon", or empty (unknown).
  std::string srs;
  Vec3 origin{0, 0, 0};  ///< SRSOrigin: in the SRS units (UTM easting, northing, height), or ENU offset
  bool known() const { return !srs.empty(); }
};

struct Geodetic {
  double lat_deg = 0, lon_deg = 0, height_m = 0;
};

/// Parses an SRS string; throws UsageError for an unsupported or malformed SRS.
/// Accepts EPSG:326zz/327zz (zz 1..60) and ENU:lat,lon.
void validate_srs(const std::string& srs);

/// EPSG code for CityJSON/glTF metadata: 326zz/327zz for UTM, 4979 (WGS84 3D) for ENU
/// (an ENU frame has no EPSG code of its own). Throws UsageError when unknown.
int epsg_code(const Georef& g);

/// Local production coordinates -> geodetic WGS84 latitude/longitude/ellipsoidal height.
Geodetic local_to_geodetic(const Georef& g, const Vec3& local);
/// Local production coordinates -> ECEF (WGS84), metres.
Vec3 local_to_ecef(const Georef& g, const Vec3& local);
/// Geodetic -> local production coordinates (inverse of local_to_geodetic).
Vec3 geodetic_to_local(const Georef& g, const Geodetic& geo);

}  // namespace owt
