#include <gtest/gtest.h>

#include <fstream>
#include <random>

#include "data/label/annotate.hpp"
#include "data/io/io.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {
// Flat ground (code 2), a 10 x 10 x 8 m box house (6) with walls, a low
// annex under the roof's reach (6), and three trees (5): random crowns.
// Colour: ground brown, house grey, trees green with blue 30.
PointCloud scene(bool colour, double units = 1.0) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(-1.f, 1.f), jit(-0.02f, 0.02f);
  PointCloud c;
  auto add = [&](float x, float y, float z, uint8_t cls, std::array<uint16_t, 3> rgb) {
    c.xyz.emplace_back(x, y, z);
    c.classification.push_back(cls);
    if (colour) c.rgb.push_back(rgb);
  };
  for (float x = 0; x < 40; x += 0.4f)
    for (float y = 0; y < 40; y += 0.4f) {
      bool under_house = x > 5 && x < 15 && y > 5 && y < 15;
      if (!under_house) add(x, y, jit(rng), 2, {140, 100, 70});
    }
  for (float x = 5; x <= 15; x += 0.3f)
    for (float y = 5; y <= 15; y += 0.3f) add(x, y, 8.f + jit(rng), 6, {120, 120, 120});
  for (float t = 0; t <= 10; t += 0.3f)
    for (float z = 0.3f; z < 8; z += 0.3f) {
      add(5 + t, 5, z, 6, {110, 110, 110});
      add(5 + t, 15, z, 6, {110, 110, 110});
      add(5, 5 + t, z, 6, {110, 110, 110});
      add(15, 5 + t, z, 6, {110, 110, 110});
    }
  for (float x = 15.3f; x < 17; x += 0.3f)  // low annex roof 2 m from the wall
    for (float y = 8; y < 12; y += 0.3f) add(x, y, 3.f, 6, {120, 120, 120});
  const float trees[3][2] = {{30, 30}, {30, 8}, {8, 30}};
  for (auto& t : trees)
    for (int i = 0; i < 2500; ++i) {
      float dx = 3 * u(rng), dy = 3 * u(rng), dz = 3 * u(rng);
      if (dx * dx + dy * dy + dz * dz > 9) continue;
      add(t[0] + dx, t[1] + dy, 6 + dz, 5, {40, 110, 30});
    }
  if (units != 1.0) {
    for (auto& p : c.xyz) p /= float(units);
    c.crs.horizontal_units = c.crs.vertical_units = LinearUnit::foot_international;
  }
  return c;
}

size_t count_if_cls(const AnnotateResult& r, const PointCloud& c, int truth_code, uint8_t cls) {
  size_t n = 0;
  for (size_t i = 0; i < c.size(); ++i) n += c.classification[i] == truth_code && r.cls[i] == cls;
  return n;
}
size_t count_code(const PointCloud& c, int code) {
  size_t n = 0;
  for (auto v : c.classification) n += v == code;
  return n;
}
}  // namespace

TEST(Annotate, ColouredSceneWithPublishedDefaults) {
  PointCloud c = scene(true);
  AnnotateConfig cfg;
  cfg.ground.source = "classification";
  AnnotateResult r = annotate(c, cfg);
  EXPECT_EQ(count_if_cls(r, c, 2, kGround), count_code(c, 2));
  // Every house point (roof, walls, annex) ends up building, every tree point tree.
  EXPECT_EQ(count_if_cls(r, c, 6, kBuilding), count_code(c, 6));
  EXPECT_EQ(count_if_cls(r, c, 5, kTree), count_code(c, 5));
  // The blue step ran and removed exactly the tree points (blue 30 < 60).
  const StepReport* blue = nullptr;
  for (const auto& s : r.report)
    if (s.name.rfind("2 blue", 0) == 0) blue = &s;
  ASSERT_NE(blue, nullptr);
  EXPECT_FALSE(blue->skipped);
  EXPECT_EQ(blue->removed, count_code(c, 5));
  // Explain codes: roof points 7, walls below roof 8, trees 2.
  size_t roof = 0, grown = 0;
  for (size_t i = 0; i < c.size(); ++i) {
    if (c.classification[i] == 5) EXPECT_EQ(r.step[i], kStepBlue);
    roof += r.step[i] == kStepRoof;
    grown += r.step[i] == kStepGrown;
  }
  EXPECT_GT(roof, 1000u);
  EXPECT_GT(grown, 1000u);  // walls and the annex
}

// Photogrammetric colours (issue 17): a red-tile roof (blue 50) and walls, and crowns blurred
// towards grey (blue 70), the roof's west half in shadow (all channels scaled).
PointCloud mesh_coloured_scene() {
  PointCloud c = scene(true);
  for (size_t i = 0; i < c.size(); ++i) {
    if (c.classification[i] == 6) c.rgb[i] = {170, 88, 50};
    if (c.classification[i] == 5) c.rgb[i] = {90, 110, 70};
    if (c.classification[i] != 2 && c.xyz[i].x() < 10)
      for (auto& v : c.rgb[i]) v = uint16_t(v * 0.6);
  }
  return c;
}

TEST(Annotate, ExcessGreenRuleSeparatesRedRoofsFromGreyCrowns) {
  PointCloud c = mesh_coloured_scene();
  AnnotateConfig cfg;
  cfg.ground.source = "classification";
  // The published blue < 60 removes the roof and keeps the crowns: few house points are building.
  AnnotateResult blue = annotate(c, cfg);
  EXPECT_LT(count_if_cls(blue, c, 6, kBuilding), count_code(c, 6) / 2);
  cfg.blue.rule = "excess_green";
  AnnotateResult r = annotate(c, cfg);
  EXPECT_EQ(count_if_cls(r, c, 6, kBuilding), count_code(c, 6));
  EXPECT_EQ(count_if_cls(r, c, 5, kTree), count_code(c, 5));
  bool seen = false;
  for (const auto& s : r.report)
    if (s.name == "2 blue step: excess green > 0.10") {
      seen = true;
      EXPECT_EQ(s.removed, count_code(c, 5));
    }
  EXPECT_TRUE(seen);
}

TEST(Annotate, SixteenBitColourIsScaled) {
  PointCloud c = scene(true);
  for (auto& v : c.rgb)
    for (auto& x : v) x = uint16_t(x * 257);
  AnnotateConfig cfg;
  cfg.ground.source = "classification";
  AnnotateResult r = annotate(c, cfg);
  EXPECT_EQ(count_if_cls(r, c, 5, kTree), count_code(c, 5));
  EXPECT_EQ(count_if_cls(r, c, 6, kBuilding), count_code(c, 6));
}

TEST(Annotate, BlueSkippedWithoutColourOrAllZero) {
  for (int variant = 0; variant < 2; ++variant) {
    PointCloud c = scene(variant == 1);
    if (variant == 1)
      for (auto& v : c.rgb) v = {0, 0, 0};
    AnnotateConfig cfg;
    cfg.ground.source = "classification";
    AnnotateResult r = annotate(c, cfg);
    bool found = false;
    for (const auto& s : r.report)
      if (s.name.rfind("2 blue", 0) == 0) {
        found = true;
        EXPECT_TRUE(s.skipped);
        EXPECT_NE(s.note.find(variant == 0 ? "no RGB" : "all zero"), std::string::npos) << s.note;
        EXPECT_EQ(s.removed, 0u);
      }
    EXPECT_TRUE(found);
    for (size_t i = 0; i < c.size(); ++i) EXPECT_NE(r.step[i], kStepBlue);
    // The house is still found.
    EXPECT_GT(count_if_cls(r, c, 6, kBuilding), count_code(c, 6) * 9 / 10);
  }
}

TEST(Annotate, FeetGiveTheSameLabelsAsMetres) {
  AnnotateConfig cfg;
  cfg.ground.source = "classification";
  PointCloud m = scene(true), f = scene(true, 0.3048);
  AnnotateResult rm = annotate(m, cfg), rf = annotate(f, cfg);
  size_t differ = 0;
  for (size_t i = 0; i < m.size(); ++i) differ += rm.cls[i] != rf.cls[i];
  EXPECT_LE(differ, m.size() / 1000) << "float rounding may move a few boundary points";
}

TEST(Annotate, DensityScaledThreshold) {
  // 1 point per m^2 over occupied cells, reference 3 -> 60 * 1/3 = 20.
  std::vector<Eigen::Vector3f> grid;
  for (int x = 0; x < 50; ++x)
    for (int y = 0; y < 50; ++y) grid.emplace_back(x + 0.5f, y + 0.5f, 0.f);
  EXPECT_NEAR(measure_density(grid, 5.0), 1.0, 1e-9);
  PointCloud c;
  c.xyz = grid;
  c.classification.assign(grid.size(), 1);
  AnnotateConfig cfg;
  cfg.ground.source = "classification";
  cfg.density.scale_with_density = true;
  cfg.density.reference_density = 3.0;
  AnnotateResult r = annotate(c, cfg);
  bool seen = false;
  for (const auto& s : r.report)
    if (s.name.rfind("4 ", 0) == 0) {
      seen = true;
      EXPECT_NE(s.name.find("< 20 neighbours"), std::string::npos) << s.name;
    }
  EXPECT_TRUE(seen);
}

TEST(Annotate, ExcludedCodesKeepTheirCode) {
  PointCloud c = scene(true);
  c.classification[0] = 7;  // noise
  AnnotateConfig cfg;
  cfg.ground.source = "classification";
  AnnotateResult r = annotate(c, cfg);
  EXPECT_EQ(r.step[0], kStepExcluded);
  PointCloud out = c;
  apply_annotation(out, r, cfg.classes, true);
  EXPECT_EQ(out.classification[0], 7);
  ASSERT_NE(out.find_extra("annotate_step"), nullptr);
  EXPECT_EQ(out.find_extra("annotate_step")->values[0], double(kStepExcluded));
  for (size_t i = 1; i < out.size(); ++i) {
    int want = r.cls[i] == kGround ? 2 : r.cls[i] == kBuilding ? 6 : 5;
    ASSERT_EQ(out.classification[i], want);
  }
}

TEST(Annotate, GroundFromFilterWithoutClassification) {
  PointCloud c = scene(true);
  std::vector<uint8_t> truth = c.classification;
  c.classification.clear();
  AnnotateConfig cfg;  // source = filter
  AnnotateResult r = annotate(c, cfg);
  size_t ok = 0, n = 0;
  for (size_t i = 0; i < c.size(); ++i)
    if (truth[i] == 2) {
      ++n;
      ok += r.cls[i] == kGround;
    }
  EXPECT_GT(ok, n * 95 / 100);
  cfg.ground.source = "classification";
  EXPECT_THROW(annotate(c, cfg), Error);
}

// --- the binary -----------------------------------------------------------

TEST(AnnotateCli, ExplainWritesFieldAndCounts) {
  test::TempDir d;
  PointCloud c = scene(true);
  write_cloud(c, d.file("in.las"));
  auto r = test::run_binary("terraseg-annotate", {"--input", d.file("in.las"), "--output", d.file("out.las"),
                                                  "--ground-from-classification", "--explain", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| 2 blue < 60 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("annotate_step codes"), std::string::npos);
  PointCloud o = read_cloud(d.file("out.las"));
  ASSERT_EQ(o.size(), c.size());
  ASSERT_NE(o.find_extra("annotate_step"), nullptr);
  ASSERT_NE(o.find_extra("annotate_removed"), nullptr);
  size_t tree_ok = 0;
  for (size_t i = 0; i < c.size(); ++i) tree_ok += c.classification[i] == 5 && o.classification[i] == 5;
  EXPECT_EQ(tree_ok, count_code(c, 5));
}

// configs/annotate-mesh.yaml is a partial config (the colour rule for photogrammetric meshes):
// it loads over the defaults and the binary runs the excess green rule with it.
TEST(AnnotateCli, MeshConfigRunsTheExcessGreenRule) {
  test::TempDir d;
  PointCloud c = mesh_coloured_scene();
  write_cloud(c, d.file("in.las"));
  auto r = test::run_binary("terraseg-annotate",
                            {"--input", d.file("in.las"), "--output", d.file("out.las"), "--config",
                             test::source_dir() + "/configs/annotate-mesh.yaml", "--ground-from-classification",
                             "--explain", "--quiet"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("| 2 blue step: excess green > 0.10 |"), std::string::npos) << r.out;
  PointCloud o = read_cloud(d.file("out.las"));
  size_t ok = 0;
  for (size_t i = 0; i < c.size(); ++i) ok += o.classification[i] == c.classification[i];
  EXPECT_EQ(ok, c.size());
  r = test::run_binary("terraseg-annotate", {"--input", d.file("in.las"), "--output", d.file("o2.las"), "--set",
                                             "blue.rule=green"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("blue.rule"), std::string::npos) << r.err;
}

TEST(AnnotateCli, BadConfigsGiveClearErrors) {
  test::TempDir d;
  write_cloud(scene(false), d.file("in.las"));
  auto run_cfg = [&](const std::string& yaml) {
    std::ofstream(d.file("c.yaml")) << yaml;
    return test::run_binary("terraseg-annotate",
                            {"--input", d.file("in.las"), "--output", d.file("out.las"), "--config", d.file("c.yaml")});
  };
  auto r = run_cfg("density:\n  radius: -3\n");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("density.radius"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("must be > 0"), std::string::npos) << r.err;
  r = run_cfg("shape:\n  max_verticallity: 0.4\n");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("unknown option 'shape.max_verticallity'"), std::string::npos) << r.err;
  r = run_cfg("components:\n  min_points: lots\n");
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("components.min_points"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("integer"), std::string::npos) << r.err;
  r = test::run_binary("terraseg-annotate", {"--input", d.file("in.las"), "--output", d.file("o2.las"), "--set",
                                             "grow.radius=0"});
  EXPECT_NE(r.exit_code, 0);
  EXPECT_NE(r.err.find("grow.radius"), std::string::npos) << r.err;
  // One line, and no output file left behind.
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
  EXPECT_FALSE(std::ifstream(d.file("out.las")).good());
  EXPECT_FALSE(std::ifstream(d.file("o2.las")).good());
}

TEST(AnnotateReal, MontpellierCropRuns) {
  TERRASEG_REQUIRE_REAL_DATA();
  PointCloud c = read_cloud(test::real_file("montpellier/77050_627755.las"));
  std::vector<size_t> keep;
  for (size_t i = 0; i < c.size(); i += 3) keep.push_back(i);  // a third of the points
  PointCloud s = c.subset(keep);
  AnnotateConfig cfg;
  cfg.ground.source = "classification";
  AnnotateResult r = annotate(s, cfg);
  // No usable colour in these files: the blue step must be reported skipped.
  bool skipped = false;
  for (const auto& x : r.report)
    if (x.name.rfind("2 blue", 0) == 0) skipped = x.skipped;
  EXPECT_TRUE(skipped);
  size_t b = 0, ok = 0;
  for (size_t i = 0; i < s.size(); ++i)
    if (s.classification[i] == 6) {
      ++b;
      ok += r.cls[i] == kBuilding;
    }
  EXPECT_GT(ok, b * 8 / 10) << "most building points are found";
}
