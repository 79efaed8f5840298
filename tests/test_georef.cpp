// Georeference conversions against independent known values.
#include <owt/error.hpp>
#include <owt/georef.hpp>

#include <gtest/gtest.h>

using namespace owt;

TEST(Georef, UtmNorthKnownPoint) {
  // UTM zone 33N central meridian (15 E) at the equator: easting 500000, northing 0.
  Georef g{"EPSG:32633", {500000, 0, 0}};
  Geodetic geo = local_to_geodetic(g, {0, 0, 12.5});
  EXPECT_NEAR(geo.lat_deg, 0.0, 1e-9);
  EXPECT_NEAR(geo.lon_deg, 15.0, 1e-9);
  EXPECT_DOUBLE_EQ(geo.height_m, 12.5);
  // 1 degree of latitude north along the central meridian is about 110574 m (WGS84 meridian arc * k0).
  Geodetic up = local_to_geodetic(g, {0, 110574.389 * 0.9996, 0});
  EXPECT_NEAR(up.lat_deg, 1.0, 1e-4);
}

TEST(Georef, UtmSouthAndRoundTrip) {
  Georef g{"EPSG:32755", {333000, 6250000, 40}};  // Sydney area
  Geodetic geo = local_to_geodetic(g, {10, -20, 3});
  EXPECT_LT(geo.lat_deg, -30);
  EXPECT_GT(geo.lon_deg, 144);
  Vec3 back = geodetic_to_local(g, geo);
  EXPECT_NEAR(back.x, 10, 1e-6);
  EXPECT_NEAR(back.y, -20, 1e-6);
  EXPECT_NEAR(back.z, 3, 1e-9);
  EXPECT_EQ(epsg_code(g), 32755);
}

TEST(Georef, EnuFrameOriginIsTheTangentPoint) {
  Georef g{"ENU:60.1699,24.9384", {0, 0, 0}};
  Geodetic geo = local_to_geodetic(g, {0, 0, 0});
  EXPECT_NEAR(geo.lat_deg, 60.1699, 1e-12);
  EXPECT_NEAR(geo.lon_deg, 24.9384, 1e-12);
  EXPECT_NEAR(geo.height_m, 0, 1e-6);
  // 100 m east, 100 m up: ECEF distance from the origin is sqrt(2)*100.
  Vec3 e0 = local_to_ecef(g, {0, 0, 0}), e1 = local_to_ecef(g, {100, 0, 100});
  EXPECT_NEAR(norm(e1 - e0), std::sqrt(2.0) * 100, 1e-6);
  Vec3 back = geodetic_to_local(g, local_to_geodetic(g, {123.4, -56.7, 8.9}));
  EXPECT_NEAR(back.x, 123.4, 1e-6);
  EXPECT_NEAR(back.y, -56.7, 1e-6);
  EXPECT_NEAR(back.z, 8.9, 1e-6);
}

TEST(Georef, EcefOfUtmPointHasEarthRadius) {
  Georef g{"EPSG:32616", {597400, 3447800, 0}};
  double r = norm(local_to_ecef(g, {0, 0, 0}));
  EXPECT_GT(r, 6356752.0);  // between polar and equatorial radius
  EXPECT_LT(r, 6378137.0);
}

TEST(Georef, RejectsUnsupportedSrs) {
  EXPECT_THROW(validate_srs("EPSG:4326"), UsageError);
  EXPECT_THROW(validate_srs("EPSG:32661"), UsageError);
  EXPECT_THROW(validate_srs("ENU:95,10"), UsageError);
  EXPECT_THROW(validate_srs("ENU:abc"), UsageError);
  EXPECT_THROW(validate_srs("WGS84"), UsageError);
  EXPECT_NO_THROW(validate_srs("EPSG:32601"));
  EXPECT_NO_THROW(validate_srs("EPSG:32760"));
}
