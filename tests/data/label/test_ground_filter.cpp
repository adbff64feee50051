#include <gtest/gtest.h>

#include <random>

#include "data/core/classes.hpp"
#include "data/label/ground_filter.hpp"
#include "data/io/io.hpp"
#include "data/geom/neighbors.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {
// Sloped, gently undulating terrain with two box buildings and a tree blob.
void scene(std::vector<Eigen::Vector3f>& pts, std::vector<uint8_t>& truth) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.f, 60.f), n(-0.03f, 0.03f), b(-1.f, 1.f);
  auto terrain = [](float x, float y) { return 0.08f * x + 0.5f * std::sin(y * 0.15f); };
  for (int i = 0; i < 9000; ++i) {
    float x = u(rng), y = u(rng);
    bool in_a = x > 10 && x < 22 && y > 10 && y < 25, in_b = x > 35 && x < 50 && y > 30 && y < 42;
    if (in_a || in_b) {
      pts.emplace_back(x, y, terrain(x, y) + (in_a ? 7.f : 10.f) + n(rng));
      truth.push_back(0);
    } else {
      pts.emplace_back(x, y, terrain(x, y) + n(rng));
      truth.push_back(1);
    }
  }
  for (int i = 0; i < 800; ++i) {  // tree crown 3..7 m above ground
    float x = 45 + 3 * b(rng), y = 10 + 3 * b(rng);
    pts.emplace_back(x, y, terrain(x, y) + 5 + 2 * b(rng));
    truth.push_back(0);
  }
}
}  // namespace

TEST(GroundFilter, CsfSeparatesTerrainFromObjects) {
  std::vector<Eigen::Vector3f> pts;
  std::vector<uint8_t> truth;
  scene(pts, truth);
  CsfConfig cfg;
  auto g = csf_ground(pts, cfg);
  GroundErrors e = ground_errors(truth, g);
  EXPECT_GT(e.ground, 7000u);
  EXPECT_LT(e.type1(), 3.0) << "ground rejected";
  EXPECT_LT(e.type2(), 3.0) << "objects accepted";
  EXPECT_LT(e.total(), 3.0);
  // Deterministic.
  EXPECT_EQ(g, csf_ground(pts, cfg));
}

TEST(GroundFilter, PmfSeparatesTerrainFromObjects) {
  std::vector<Eigen::Vector3f> pts;
  std::vector<uint8_t> truth;
  scene(pts, truth);
  auto g = pmf_ground(pts, PmfConfig());
  GroundErrors e = ground_errors(truth, g);
  EXPECT_LT(e.type1(), 3.0) << "ground rejected";
  EXPECT_LT(e.type2(), 3.0) << "objects accepted";
  GroundFilterConfig gc;
  EXPECT_EQ(gc.method, "pmf");
  EXPECT_EQ(ground_filter(pts, gc), g);
  gc.method = "csf";
  EXPECT_EQ(ground_filter(pts, gc), csf_ground(pts, gc.csf));
}

TEST(GroundFilter, ErrorDefinitions) {
  // 4 ground (1 rejected), 6 object (2 accepted): type I 25 %, type II 33.3 %, total 30 %.
  std::vector<uint8_t> t{1, 1, 1, 1, 0, 0, 0, 0, 0, 0}, p{1, 1, 1, 0, 1, 1, 0, 0, 0, 0};
  GroundErrors e = ground_errors(t, p);
  EXPECT_DOUBLE_EQ(e.type1(), 25.0);
  EXPECT_NEAR(e.type2(), 100.0 / 3.0, 1e-12);
  EXPECT_DOUBLE_EQ(e.total(), 30.0);
  EXPECT_THROW(ground_errors(t, std::vector<uint8_t>(3)), Error);
}

TEST(GroundFilter, IsprsSampleCrop) {
  TERRASEG_REQUIRE_REAL_DATA();
  PointCloud c = read_cloud(test::real_file("isprs/samp12.las"));
  // A 100 m x 100 m crop keeps the test short.
  Eigen::Vector3d lo, hi;
  c.bounds(lo, hi);
  std::vector<size_t> keep;
  for (size_t i = 0; i < c.size(); ++i) {
    Eigen::Vector3d w = c.world(i);
    if (w.x() < lo.x() + 100 && w.y() < lo.y() + 100) keep.push_back(i);
  }
  PointCloud crop = c.subset(keep);
  ASSERT_GT(crop.size(), 5000u);
  std::vector<uint8_t> truth(crop.size());
  for (size_t i = 0; i < crop.size(); ++i) truth[i] = crop.classification[i] == 2;
  // Whole-sample figures are in experiments/RESULTS.md; these bound a regression.
  GroundErrors e = ground_errors(truth, csf_ground(metric_points(crop), CsfConfig()));
  EXPECT_LT(e.total(), 15.0) << "CSF type I " << e.type1() << " type II " << e.type2();
  GroundErrors p = ground_errors(truth, pmf_ground(metric_points(crop), PmfConfig()));
  EXPECT_LT(p.total(), 10.0) << "PMF type I " << p.type1() << " type II " << p.type2();
}
