// Tests of the clean-and-crop step (data/crop.hpp, terraseg-crop).
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>

#include "data/geom/crop.hpp"
#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "data/test_io_util.hpp"
#include "test_support.hpp"

using namespace terraseg;
using terraseg::test::error_of;
using terraseg::test::make_cloud;
using terraseg::test::TempDir;

namespace {

void write_text(const std::string& path, const std::string& s) {
  std::ofstream f(path, std::ios::binary);
  f << s;
}

// Every column equal, point by point. World coordinates within 1e-4: files
// on a 1 mm grid re-read with another origin differ by float rounding only.
void expect_same_points(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) ASSERT_LT((a.world(i) - b.world(i)).cwiseAbs().maxCoeff(), 1e-4) << i;
  EXPECT_EQ(a.intensity, b.intensity);
  EXPECT_EQ(a.classification, b.classification);
  EXPECT_EQ(a.return_number, b.return_number);
  EXPECT_EQ(a.number_of_returns, b.number_of_returns);
  EXPECT_EQ(a.flags, b.flags);
  EXPECT_EQ(a.user_data, b.user_data);
  EXPECT_EQ(a.scan_angle, b.scan_angle);
  EXPECT_EQ(a.point_source_id, b.point_source_id);
  EXPECT_EQ(a.gps_time, b.gps_time);
  EXPECT_EQ(a.rgb, b.rgb);
  EXPECT_EQ(a.nir, b.nir);
  ASSERT_EQ(a.extra.size(), b.extra.size());
  for (size_t k = 0; k < a.extra.size(); ++k) {
    EXPECT_EQ(a.extra[k].name, b.extra[k].name);
    EXPECT_EQ(a.extra[k].values, b.extra[k].values);
  }
}

PointCloud sample_cloud(size_t n, uint32_t seed) {
  PointCloud c = make_cloud(n, seed, true, false, true);
  c.crs.epsg = 2154;
  c.crs.name = "RGF93 v1 / Lambert-93";
  ExtraDim& e = c.add_extra("quality", 9, "a float extra field");
  for (size_t i = 0; i < n; ++i) e.values[i] = static_cast<double>(i % 97) * 0.5;
  return c;
}

}  // namespace

TEST(Crop, ParseBbox) {
  BBox2 b = parse_bbox("1,2,3,4.5");
  EXPECT_EQ(b.xmin, 1);
  EXPECT_EQ(b.ymin, 2);
  EXPECT_EQ(b.xmax, 3);
  EXPECT_EQ(b.ymax, 4.5);
  b = parse_bbox("770500.25 6277500 770541 6277550");
  EXPECT_EQ(b.xmin, 770500.25);
  EXPECT_NE(error_of([] { parse_bbox("1,2,3"); }).find("4 numbers"), std::string::npos);
  EXPECT_NE(error_of([] { parse_bbox("1,2,x,4"); }).find("'x' is not a number"), std::string::npos);
  EXPECT_NE(error_of([] { parse_bbox("3,2,1,4"); }).find("xmin <= xmax"), std::string::npos);
  EXPECT_NE(error_of([] { parse_bbox("1,2,nan,4"); }), "");
}

TEST(Crop, PolygonTextWithHoleAndTwoParts) {
  // Outer 0..10 square, a hole 4..6, and a separate part 20..22.
  Polygon p = parse_polygon(
      "# outer\n0 0\n10,0\n10 10\n0 10\n0 0\n\n"
      "4 4\n6 4\n6 6\n4 6\n"
      "ring\n20;20\n22 20\n22 22\n",
      "poly.txt");
  ASSERT_EQ(p.rings.size(), 3u);
  EXPECT_EQ(p.rings[0].size(), 4u);  // explicit closing vertex dropped
  EXPECT_TRUE(p.contains(1, 1));
  EXPECT_TRUE(p.contains(9.9, 5));
  EXPECT_FALSE(p.contains(5, 5));  // in the hole
  EXPECT_FALSE(p.contains(11, 5));
  EXPECT_FALSE(p.contains(-0.1, 5));
  EXPECT_TRUE(p.contains(21.5, 20.5));   // inside the triangle
  EXPECT_FALSE(p.contains(20.5, 21.5));  // beyond its hypotenuse
}

TEST(Crop, PolygonGeoJsonForms) {
  const std::string ring = "[[0,0],[10,0],[10,10],[0,10],[0,0]]";
  const std::string hole = "[[4,4],[6,4],[6,6],[4,6],[4,4]]";
  std::vector<std::string> docs = {
      "{\"type\":\"Polygon\",\"coordinates\":[" + ring + "," + hole + "]}",
      "{\"type\":\"Feature\",\"properties\":{\"name\":\"aoi \\\"1\\\"\"},\"geometry\":{\"type\":\"Polygon\","
      "\"coordinates\":[" + ring + "," + hole + "]}}",
      "{\"type\":\"FeatureCollection\",\"crs\":{\"type\":\"name\",\"properties\":{\"name\":\"EPSG:2154\"}},"
      "\"features\":[{\"type\":\"Feature\",\"geometry\":{\"type\":\"MultiPolygon\",\"coordinates\":[[" + ring + "," +
          hole + "]]}}]}",
      "[" + ring + "," + hole + "]",
  };
  for (const auto& d : docs) {
    Polygon p = parse_polygon(d, "aoi.geojson");
    ASSERT_EQ(p.rings.size(), 2u) << d;
    EXPECT_TRUE(p.contains(1, 1)) << d;
    EXPECT_FALSE(p.contains(5, 5)) << d;
    EXPECT_FALSE(p.contains(12, 5)) << d;
  }
  Polygon p3 = parse_polygon("[[0,0,1.5],[1e1,0,2],[10,10,3]]", "z.json");  // one ring with z
  EXPECT_TRUE(p3.contains(8, 1));
  EXPECT_FALSE(p3.contains(1, 8));
}

TEST(Crop, BadPolygonFilesGiveOneLineErrors) {
  TempDir t;
  struct Case {
    std::string text, expect;
  };
  std::vector<Case> cases = {
      {"", "empty"},
      {"   \n\n", "empty"},
      {"0 0\n1 1\n", "at least 3"},
      {"0 0\n1 x\n2 2\n", "line 2"},
      {"0 0 0 0\n1 1\n2 2\n", "line 1"},
      {"{\"type\":\"Polygon\",\"coordinates\":[[[0,0],[1,0]]", "invalid JSON"},
      {"{\"type\":\"LineString\",\"coordinates\":[[0,0],[1,0],[1,1]]}", "not a Polygon"},
      {"{\"type\":\"Polygon\",\"coordinates\":[[[0,0],[1,\"a\"],[1,1]]]}", "[x, y]"},
      {"{\"type\":\"Feature\",\"properties\":{}}", "no polygon ring"},
  };
  for (size_t k = 0; k < cases.size(); ++k) {
    std::string path = t.file("p" + std::to_string(k) + ".txt");
    write_text(path, cases[k].text);
    std::string e = error_of([&] { read_polygon(path); });
    EXPECT_NE(e.find(path), std::string::npos) << e;
    EXPECT_NE(e.find(cases[k].expect), std::string::npos) << "case " << k << ": " << e;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
  EXPECT_NE(error_of([&] { read_polygon(t.file("missing.txt")); }).find("cannot open"), std::string::npos);
}

TEST(Crop, BboxAndPolygonMatchBruteForce) {
  PointCloud c = sample_cloud(20000, 7);
  CropConfig cfg;
  cfg.bbox = {770400.0, 6277450.0, 770700.25, 6277800.0};
  CropStats st;
  PointCloud out = crop_cloud(c, cfg, &st);
  std::vector<size_t> keep;
  for (size_t i = 0; i < c.size(); ++i) {
    Eigen::Vector3d w = c.world(i);
    if (w.x() >= 770400.0 && w.x() <= 770700.25 && w.y() >= 6277450.0 && w.y() <= 6277800.0) keep.push_back(i);
  }
  ASSERT_GT(keep.size(), 1000u);
  ASSERT_LT(keep.size(), c.size());
  expect_same_points(out, c.subset(keep));
  EXPECT_EQ(st.input, c.size());
  EXPECT_EQ(st.after_bbox, keep.size());
  EXPECT_EQ(st.output, keep.size());

  // Polygon: a diamond centred on the origin of the cloud, radius 300 m (L1).
  TempDir t;
  write_text(t.file("d.txt"), "770200 6277550\n770500 6277250\n770800 6277550\n770500 6277850\n");
  CropConfig pc;
  pc.polygon = t.file("d.txt");
  out = crop_cloud(c, pc, &st);
  keep.clear();
  for (size_t i = 0; i < c.size(); ++i) {
    Eigen::Vector3d w = c.world(i);
    if (std::abs(w.x() - 770500) + std::abs(w.y() - 6277550) < 300) keep.push_back(i);
  }
  ASSERT_GT(keep.size(), 1000u);
  expect_same_points(out, c.subset(keep));
  EXPECT_EQ(st.after_polygon, keep.size());
}

TEST(Crop, HalvesAreComplementaryAndSplitAtTheMedian) {
  PointCloud c = sample_cloud(10001, 3);
  for (const char* pair : {"x", "y"}) {
    CropConfig lo, hi;
    lo.half = std::string(pair) == "x" ? "west" : "south";
    hi.half = std::string(pair) == "x" ? "east" : "north";
    CropStats sl, sh;
    PointCloud a = crop_cloud(c, lo, &sl), b = crop_cloud(c, hi, &sh);
    EXPECT_EQ(a.size() + b.size(), c.size());
    EXPECT_EQ(sl.split_value, sh.split_value);
    EXPECT_EQ(sl.axis, pair[0]);
    const int ax = sl.axis == 'x' ? 0 : 1;
    // No ties in random floats: the low half has floor(n/2) points.
    EXPECT_EQ(a.size(), c.size() / 2);
    for (size_t i = 0; i < a.size(); ++i) EXPECT_LT(a.world(i)[ax], sl.split_value);
    for (size_t i = 0; i < b.size(); ++i) EXPECT_GE(b.world(i)[ax], sl.split_value);
    // Order kept: gps_time increases with the input index in make_cloud.
    EXPECT_TRUE(std::is_sorted(a.gps_time.begin(), a.gps_time.end()));
    EXPECT_TRUE(std::is_sorted(b.gps_time.begin(), b.gps_time.end()));
  }
  // A percentile: p80 puts 80 % south, the rest north, same split value.
  {
    CropConfig s80, n80;
    s80.half = "south";
    n80.half = "north";
    s80.split_at = n80.split_at = "p80";
    CropStats ss, sn;
    PointCloud a = crop_cloud(c, s80, &ss), b = crop_cloud(c, n80, &sn);
    EXPECT_EQ(a.size(), static_cast<size_t>(std::floor(c.size() * 0.8)));
    EXPECT_EQ(a.size() + b.size(), c.size());
    EXPECT_EQ(ss.split_value, sn.split_value);
    for (size_t i = 0; i < b.size(); ++i) EXPECT_GE(b.world(i).y(), ss.split_value);
  }
  double v, q;
  EXPECT_TRUE(parse_split_at("median", &v, &q));
  EXPECT_EQ(q, 0.5);
  EXPECT_TRUE(parse_split_at("p12.5", &v, &q));
  EXPECT_EQ(q, 0.125);
  EXPECT_TRUE(parse_split_at("-3.5", &v, &q));
  EXPECT_EQ(v, -3.5);
  EXPECT_EQ(q, -1);
  for (const char* bad : {"p0", "p100", "px", "", "1e", "mid"}) EXPECT_FALSE(parse_split_at(bad, &v, &q)) << bad;
  // A given split coordinate.
  CropConfig w;
  w.half = "west";
  w.split_at = "770400";
  CropStats st;
  PointCloud a = crop_cloud(c, w, &st);
  size_t expect = 0;
  for (size_t i = 0; i < c.size(); ++i) expect += c.world(i).x() < 770400 ? 1 : 0;
  EXPECT_EQ(a.size(), expect);
  EXPECT_EQ(st.split_value, 770400.0);
  // The median is taken after the bbox.
  CropConfig bw;
  bw.bbox = {770000, 6277000, 770300, 6278100};
  bw.half = "east";
  PointCloud e = crop_cloud(c, bw, &st);
  EXPECT_EQ(e.size(), st.after_bbox - st.after_bbox / 2);
  EXPECT_GT(st.split_value, 770000);
  EXPECT_LT(st.split_value, 770300);
}

TEST(Crop, DropClasses) {
  PointCloud c = sample_cloud(5000, 11);
  CropConfig cfg;
  cfg.drop_classes = {9, 64};
  PointCloud out = crop_cloud(c, cfg);
  size_t expect = 0;
  for (uint8_t k : c.classification) expect += (k != 9 && k != 64) ? 1 : 0;
  EXPECT_EQ(out.size(), expect);
  for (uint8_t k : out.classification) EXPECT_TRUE(k != 9 && k != 64);
}

TEST(Crop, StreamedFileKeepsEveryFieldAndCrs) {
  TempDir t;
  PointCloud c = sample_cloud(12345, 5);
  write_cloud(c, t.file("in.las"));
  PointCloud in = read_cloud(t.file("in.las"));
  for (bool outliers : {false, true}) {
    CropConfig cfg;
    cfg.bbox = {770100, 6277100, 770950, 6278000};
    cfg.half = "east";
    cfg.chunk_points = 1000;  // many chunks, two passes
    cfg.remove_outliers = outliers;
    std::string out = t.file(outliers ? "o.las" : "e.las");
    CropStats st = crop_file(t.file("in.las"), out, cfg);
    CropStats sm;
    PointCloud mem = crop_cloud(in, cfg, &sm);
    PointCloud got = read_cloud(out);
    EXPECT_EQ(st.output, got.size());
    EXPECT_EQ(st.split_value, sm.split_value);
    expect_same_points(got, mem);
    EXPECT_EQ(got.crs.epsg, in.crs.epsg);
    EXPECT_EQ(got.crs.wkt, in.crs.wkt);
    ASSERT_TRUE(got.las.valid);
    EXPECT_EQ(got.las.point_format, in.las.point_format);
    EXPECT_EQ(got.las.scale, in.las.scale);
    ASSERT_NE(got.find_extra("quality"), nullptr);
  }
  // PLY out of the same crop: same points and fields.
  CropConfig cfg;
  cfg.half = "west";
  crop_file(t.file("in.las"), t.file("w.ply"), cfg);
  expect_same_points(read_cloud(t.file("w.ply")), crop_cloud(in, cfg));
}

TEST(Crop, NothingLeftIsAnErrorAndWritesNothing) {
  TempDir t;
  write_cloud(sample_cloud(2000, 1), t.file("in.las"));
  for (bool outliers : {false, true})
    for (const char* half : {"", "west"}) {
      CropConfig cfg;
      cfg.bbox = {0, 0, 10, 10};
      cfg.half = half;
      cfg.remove_outliers = outliers;
      std::string e = error_of([&] { crop_file(t.file("in.las"), t.file("out.las"), cfg); });
      EXPECT_NE(e.find("no point left"), std::string::npos) << e;
      EXPECT_NE(e.find(t.file("in.las")), std::string::npos) << e;
      EXPECT_FALSE(std::filesystem::exists(t.file("out.las")));
    }
  size_t files = 0;
  for (auto& p : std::filesystem::directory_iterator(t.path())) files += p.is_regular_file() ? 1 : 0;
  EXPECT_EQ(files, 1u);  // no temporary left behind
}

TEST(Crop, ConfigChecks) {
  auto load = [](const std::string& yaml) {
    CropConfig c;
    config::apply(c, YAML::Load(yaml), "crop.yaml");
    return c;
  };
  EXPECT_NE(error_of([&] { load("bbox: [1, 2, 3]"); }).find("bbox"), std::string::npos);
  EXPECT_NE(error_of([&] { load("bbox: [3, 2, 1, 4]"); }).find("xmin <= xmax"), std::string::npos);
  EXPECT_NE(error_of([&] { load("half: left"); }).find("half"), std::string::npos);
  EXPECT_NE(error_of([&] { load("split_at: middle"); }).find("split_at"), std::string::npos);
  EXPECT_NE(error_of([&] { load("split_at: p100"); }).find("split_at"), std::string::npos);
  EXPECT_NE(error_of([&] { load("outliers: {statistical: {k: 0}}"); }).find("outliers.statistical.k"),
            std::string::npos);
  EXPECT_NE(error_of([&] { load("outliers: {radius: {radius: -1}}"); }).find("outliers.radius.radius"),
            std::string::npos);
  EXPECT_NE(error_of([&] { load("colour: 1"); }).find("colour"), std::string::npos);
  EXPECT_NE(error_of([&] { load("remove_outliers: maybe"); }).find("true or false"), std::string::npos);
  CropConfig ok = load("bbox: [0, 0, 1, 1]\nhalf: east\nsplit_at: \"12.5\"\ndrop_classes: [7, 18]");
  EXPECT_EQ(ok.half, "east");
  // The shipped default YAML mirrors the struct and loads.
  CropConfig d = config::load<CropConfig>(terraseg::test::source_dir() + "/configs/crop.yaml");
  EXPECT_EQ(config::to_yaml(d), config::to_yaml(CropConfig()));
}

TEST(CropCli, BadInputsGiveOneLineAndNonZeroExit) {
  TempDir t;
  write_cloud(sample_cloud(3000, 2), t.file("in.las"));
  auto r = terraseg::test::run_binary("terraseg-crop",
                                      {"--input", t.file("in.las"), "--output", t.file("o.las"), "--bbox", "1,2,3"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("--bbox"), std::string::npos) << r.err;
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  r = terraseg::test::run_binary("terraseg-crop",
                                 {"--input", t.file("missing.las"), "--output", t.file("o.las"), "--half", "west"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("missing.las"), std::string::npos) << r.err;
  r = terraseg::test::run_binary("terraseg-crop",
                                 {"--input", t.file("in.las"), "--output", t.file("o.las"), "--half", "up"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("half"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(t.file("o.las")));
  r = terraseg::test::run_binary("terraseg-crop", {"--input", t.file("in.las"), "--output", t.file("o.las"),
                                                   "--half", "west", "--report", t.file("r.json"), "-q"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_EQ(read_cloud(t.file("o.las")).size(), 1500u);
  std::string j = terraseg::test::slurp_file(t.file("r.json"));
  EXPECT_NE(j.find("\"output_points\": 1500"), std::string::npos) << j;
  EXPECT_NE(j.find("\"split_axis\": \"x\""), std::string::npos) << j;
}

TEST(CropReal, SparseHalvesByX) {
  TERRASEG_REQUIRE_REAL_DATA();
  std::string f = terraseg::test::real_file("sparse/semis_2021_0382_6565.las");
  PointCloud c = read_cloud(f);
  CropConfig w, e;
  w.half = "west";
  e.half = "east";
  CropStats sw, se;
  PointCloud a = crop_cloud(c, w, &sw), b = crop_cloud(c, e, &se);
  EXPECT_EQ(a.size() + b.size(), 218731u);
  EXPECT_EQ(sw.split_value, se.split_value);
  Eigen::Vector3d amin, amax, bmin, bmax;
  a.bounds(amin, amax);
  b.bounds(bmin, bmax);
  EXPECT_LT(amax.x(), bmin.x());
  // Near-equal halves (ties at the median go east).
  EXPECT_NEAR(static_cast<double>(a.size()), 218731 / 2.0, 200);
  EXPECT_EQ(a.crs.epsg, c.crs.epsg);
  EXPECT_NE(c.crs.epsg, 0);
  // Both halves keep all three classes.
  for (const PointCloud* h : {&a, &b}) {
    size_t g = 0, bl = 0, tr = 0;
    for (uint8_t k : h->classification) {
      g += k == 2;
      bl += k == 6;
      tr += (k >= 3 && k <= 5);
    }
    EXPECT_GT(g, 10000u);
    EXPECT_GT(bl, 5000u);
    EXPECT_GT(tr, 5000u);
  }
}

TEST(CropReal, FileCropCarriesCrsAndRecords) {
  TERRASEG_REQUIRE_REAL_DATA();
  TempDir t;
  std::string f = terraseg::test::real_file("montpellier/77050_627755.las");
  PointCloud in = read_cloud(f);
  CropConfig cfg;
  cfg.bbox = {770510, 6277510, 770530, 6277540};
  CropStats st = crop_file(f, t.file("c.las"), cfg);
  PointCloud got = read_cloud(t.file("c.las"));
  EXPECT_EQ(got.size(), st.output);
  EXPECT_EQ(got.crs.epsg, 2154);
  EXPECT_EQ(got.crs.wkt, in.crs.wkt);
  EXPECT_EQ(got.las.point_format, 8);
  EXPECT_EQ(got.las.vlrs.size(), in.las.vlrs.size());
  expect_same_points(got, crop_cloud(in, cfg));
  Eigen::Vector3d lo, hi;
  got.bounds(lo, hi);
  EXPECT_GE(lo.x(), 770510 - 1e-6);
  EXPECT_LE(hi.y(), 6277540 + 1e-6);
}
