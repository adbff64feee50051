// Issue 18: a geographic CRS (degrees) is refused, with one line naming the
// file, by every binary that assumes metres (terraseg-fuse: tests/fusion).
#include <gtest/gtest.h>

#include <filesystem>

#include "data/io/crs.hpp"
#include "data/io/io.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::test;

namespace {

// A small cloud in WGS 84 longitude/latitude, classified ground.
std::string geographic_file(const TempDir& t) {
  PointCloud c;
  c.origin = {3.87, 43.61, 0};
  for (int i = 0; i < 400; ++i) c.xyz.emplace_back(float(i % 20) * 1e-5f, float(i / 20) * 1e-5f, 30.0f);
  c.classification.assign(c.size(), 2);
  c.crs = las::crs_from_wkt(
      "GEOGCS[\"WGS 84\",DATUM[\"WGS_1984\",SPHEROID[\"WGS 84\",6378137,298.257223563]],UNIT[\"degree\",0.0174532925199433],"
      "AUTHORITY[\"EPSG\",\"4326\"]]");
  WriteOptions o;
  o.las_scale = 1e-7;
  write_cloud(c, t.file("lonlat.las"), o);
  return t.file("lonlat.las");
}

void expect_refused(const RunResult& r, const std::string& file, const std::string& out) {
  EXPECT_NE(r.exit_code, 0) << r.out;
  EXPECT_NE(r.err.find(file + ": the CRS WGS 84 (EPSG:4326) [geographic, degrees]"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("works in metres"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out)) << out;
}

}  // namespace

TEST(Geographic, CrsIsFlaggedOnRead) {
  TempDir t;
  const PointCloud c = read_cloud(geographic_file(t));
  EXPECT_TRUE(c.crs.geographic);
  EXPECT_EQ(c.crs.epsg, 4326);
}

TEST(Geographic, AnnotatePrepareInferRefuseDegrees) {
  TempDir t;
  const std::string f = geographic_file(t);
  expect_refused(run_binary("terraseg-annotate", {"--input", f, "--output", t.file("a.las"), "-q"}), f, t.file("a.las"));
  expect_refused(run_binary("terraseg-prepare", {f, "--output", t.file("p.h5"), "-q"}), f, t.file("p.h5"));
  expect_refused(run_binary("terraseg-infer", {"--input", f, "--output", t.file("i.las"), "-q"}), f, t.file("i.las"));
}
