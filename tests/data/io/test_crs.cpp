// CRS records (data/io/crs.hpp): compound WKT1/WKT2 (horizontal + vertical),
// GeoTIFF keys with VerticalCSTypeGeoKey (EPSG vertical CRS, ellipsoid codes,
// user-defined 32767), geographic CRSs flagged, and the records surviving a
// LAS write of a cloud that has no LAS header (the fusion outputs).
#include <gtest/gtest.h>

#include <cstring>

#include "data/io/crs.hpp"
#include "data/io/las_io.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;

namespace {

LasVlr record(uint16_t id, const std::vector<uint8_t>& data) {
  LasVlr v;
  v.user_id = "LASF_Projection";
  v.record_id = id;
  v.data = data;
  return v;
}
LasVlr keys_record(const std::vector<uint16_t>& keys) {
  std::vector<uint8_t> d(keys.size() * 2);
  std::memcpy(d.data(), keys.data(), d.size());
  return record(34735, d);
}
LasVlr ascii_record(const std::string& s) { return record(34737, std::vector<uint8_t>(s.begin(), s.end())); }

PointCloud small_cloud() {
  PointCloud c;
  c.origin = {500000, 4800000, 0};
  for (int i = 0; i < 10; ++i) c.xyz.emplace_back(float(i), float(2 * i), 50.0f + float(i));
  return c;
}

}  // namespace

TEST(Crs, CompoundWkt1HasBothParts) {
  Crs c = las::crs_from_wkt(
      "COMPD_CS[\"RGF93 v1 / Lambert-93 + NGF-IGN69 height\",PROJCS[\"RGF93 v1 / Lambert-93\",GEOGCS[\"RGF93 v1\"],"
      "UNIT[\"metre\",1],AUTHORITY[\"EPSG\",\"2154\"]],VERT_CS[\"NGF-IGN69 height\",VERT_DATUM[\"NGF-IGN69\",2005],"
      "UNIT[\"metre\",1],AUTHORITY[\"EPSG\",\"5720\"]],AUTHORITY[\"EPSG\",\"5698\"]]");
  EXPECT_EQ(c.epsg, 2154);
  EXPECT_EQ(c.vertical_epsg, 5720);
  EXPECT_EQ(c.vertical_name, "NGF-IGN69 height");
  EXPECT_FALSE(c.ellipsoidal_heights);
  EXPECT_FALSE(c.geographic);
  EXPECT_EQ(describe(c), "RGF93 v1 / Lambert-93 + NGF-IGN69 height (EPSG:2154+5720)");
}

TEST(Crs, CompoundWkt2AndGeographic3d) {
  Crs c = las::crs_from_wkt(
      "COMPOUNDCRS[\"WGS 84 / UTM zone 31N + EGM96 height\",PROJCRS[\"WGS 84 / UTM zone 31N\",BASEGEOGCRS[\"WGS 84\"],"
      "CS[Cartesian,2],AXIS[\"easting\",east,LENGTHUNIT[\"metre\",1]],ID[\"EPSG\",32631]],"
      "VERTCRS[\"EGM96 height\",VDATUM[\"EGM96 geoid\"],CS[vertical,1],AXIS[\"gravity-related height (H)\",up,"
      "LENGTHUNIT[\"metre\",1]],ID[\"EPSG\",5773]]]");
  EXPECT_EQ(c.epsg, 32631);
  EXPECT_EQ(c.vertical_epsg, 5773);
  EXPECT_FALSE(c.ellipsoidal_heights);
  Crs g = las::crs_from_wkt(
      "GEOGCRS[\"WGS 84\",DATUM[\"World Geodetic System 1984\"],CS[ellipsoidal,3],AXIS[\"geodetic latitude (Lat)\",north],"
      "AXIS[\"geodetic longitude (Lon)\",east],AXIS[\"ellipsoidal height (h)\",up,LENGTHUNIT[\"metre\",1]],ID[\"EPSG\",4979]]");
  EXPECT_TRUE(g.geographic);
  EXPECT_TRUE(g.ellipsoidal_heights);
  EXPECT_EQ(g.epsg, 4979);
  Crs p = las::crs_from_wkt("PROJCS[\"WGS 84 / UTM zone 31N\",UNIT[\"metre\",1],AUTHORITY[\"EPSG\",\"32631\"]]");
  EXPECT_FALSE(p.has_vertical());
  EXPECT_EQ(describe(p), "WGS 84 / UTM zone 31N (EPSG:32631) + vertical datum unknown");
}

TEST(Crs, GeoTiffVerticalKeys) {
  // GTModelType 1 (projected), ProjectedCSType 32631, VerticalCSType 5773, VerticalUnits 9001.
  Crs a = las::crs_from_vlrs({keys_record({1, 1, 0, 4, 1024, 0, 1, 1, 3072, 0, 1, 32631, 4096, 0, 1, 5773, 4099, 0, 1, 9001})}, 0);
  EXPECT_EQ(a.epsg, 32631);
  EXPECT_EQ(a.vertical_epsg, 5773);
  EXPECT_FALSE(a.user_defined);
  EXPECT_FALSE(a.geographic);
  // GeoTIFF 1.0 ellipsoid code 5030 (WGS 84 ellipsoid): heights above the ellipsoid.
  Crs b = las::crs_from_vlrs({keys_record({1, 1, 0, 2, 3072, 0, 1, 32631, 4096, 0, 1, 5030})}, 0);
  EXPECT_TRUE(b.ellipsoidal_heights);
  EXPECT_EQ(b.vertical_epsg, 0);
  EXPECT_EQ(describe_vertical(b), "ellipsoidal heights");
  // Geographic 2D (GTModelType 2, GeographicType 4326): degrees.
  Crs g = las::crs_from_vlrs({keys_record({1, 1, 0, 2, 1024, 0, 1, 2, 2048, 0, 1, 4326})}, 0);
  EXPECT_TRUE(g.geographic);
  EXPECT_EQ(g.epsg, 4326);
}

TEST(Crs, UserDefinedGeoTiffIsKeptAndNamed) {
  // ProjectedCSType 32767 (user-defined) with a citation, vertical 32767 with a citation.
  LasVlr k = keys_record({1, 1, 0, 4, 1024, 0, 1, 1, 3072, 0, 1, 32767, 3073, 34737, 11, 0, 4096, 0, 1, 32767});
  LasVlr k2 = keys_record({1, 1, 0, 5, 1024, 0, 1, 1, 3072, 0, 1, 32767, 3073, 34737, 11, 0, 4096, 0, 1, 32767, 4097, 34737,
                           8, 10});
  LasVlr a = ascii_record("Site grid|local z|");
  Crs c = las::crs_from_vlrs({k2, a}, 0);
  EXPECT_FALSE(c.empty()) << "a user-defined CRS is a CRS";
  EXPECT_TRUE(c.user_defined);
  EXPECT_EQ(c.epsg, 0);
  EXPECT_EQ(c.name, "Site grid");
  EXPECT_EQ(c.vertical_name, "local z");
  EXPECT_EQ(c.geotiff_keys, k2.data);
  EXPECT_NE(describe(c).find("user-defined"), std::string::npos) << describe(c);
  // No citation: still not "no CRS".
  Crs d = las::crs_from_vlrs({k}, 0);
  EXPECT_TRUE(d.user_defined);
  EXPECT_FALSE(d.empty());
}

TEST(Crs, WritersKeepCompoundWktAndGeoTiffKeys) {
  TempDir t;
  PointCloud c = small_cloud();
  c.crs = las::crs_from_wkt(
      "COMPD_CS[\"WGS 84 / UTM zone 31N + EGM96 height\",PROJCS[\"WGS 84 / UTM zone 31N\",UNIT[\"metre\",1],"
      "AUTHORITY[\"EPSG\",\"32631\"]],VERT_CS[\"EGM96 height\",UNIT[\"metre\",1],AUTHORITY[\"EPSG\",\"5773\"]]]");
  write_cloud(c, t.file("w.las"));
  PointCloud r = read_cloud(t.file("w.las"));
  EXPECT_EQ(r.crs.epsg, 32631);
  EXPECT_EQ(r.crs.vertical_epsg, 5773);
  // A user-defined GeoTIFF CRS on a cloud without LAS header (the fused outputs) keeps its keys.
  PointCloud u = small_cloud();
  u.crs = las::crs_from_vlrs({keys_record({1, 1, 0, 3, 1024, 0, 1, 1, 3072, 0, 1, 32767, 4096, 0, 1, 5773}),
                              record(34736, std::vector<uint8_t>(16, 1))},
                             0);
  ASSERT_TRUE(u.crs.user_defined);
  write_cloud(u, t.file("u.las"));
  PointCloud ru = read_cloud(t.file("u.las"));
  EXPECT_TRUE(ru.crs.user_defined);
  EXPECT_EQ(ru.crs.geotiff_keys, u.crs.geotiff_keys);
  EXPECT_EQ(ru.crs.geotiff_doubles, u.crs.geotiff_doubles);
  EXPECT_EQ(ru.crs.vertical_epsg, 5773);
  // Read from LAS and written again: the records come through las.vlrs unchanged.
  write_cloud(ru, t.file("u2.las"));
  EXPECT_EQ(read_cloud(t.file("u2.las")).crs.geotiff_keys, u.crs.geotiff_keys);
}
