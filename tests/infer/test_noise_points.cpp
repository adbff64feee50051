// Isolated points left out of the model's input (infer/noise_points.hpp).
#include <gtest/gtest.h>

#include <random>

#include "data/core/classes.hpp"
#include "data/core/error.hpp"
#include "infer/noise_points.hpp"
#include "infer/postprocess.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {
// Flat ground over side x side m at `density` pts/m^2 (metres).
PointCloud ground(double side, double density, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, float(side));
  std::normal_distribution<float> noise(0.f, 0.05f);
  PointCloud c;
  for (size_t i = 0; i < size_t(side * side * density); ++i) c.xyz.emplace_back(u(rng), u(rng), noise(rng));
  return c;
}
size_t count(const std::vector<uint8_t>& v) { return size_t(std::count(v.begin(), v.end(), 1)); }
}  // namespace

TEST(NoisePoints, StrayReturnsAboveAndBelowAreIsolatedAndGroundIsNot) {
  PointCloud c = ground(40, 10, 1);
  const size_t n_ground = c.size();
  // A single return 45 m up, a pair 30 m down (one pulse), a cluster of 5 birds 20 m up.
  c.xyz.emplace_back(10.f, 10.f, 45.f);
  c.xyz.emplace_back(25.f, 5.f, -30.f);
  c.xyz.emplace_back(25.3f, 5.2f, -30.4f);
  for (int k = 0; k < 5; ++k) c.xyz.emplace_back(30.f + 0.4f * k, 30.f, 20.f + 0.3f * k);
  NoiseConfig cfg;
  double r = 0;
  const std::vector<uint8_t> iso = isolated_points(c, cfg, &r);
  ASSERT_EQ(iso.size(), c.size());
  EXPECT_DOUBLE_EQ(r, 2.0);  // 10 pts/m^2: spacing 0.32 m, 4 spacings < min_radius
  EXPECT_EQ(count(std::vector<uint8_t>(iso.begin(), iso.begin() + long(n_ground))), 0u);
  EXPECT_EQ(count(iso), 8u);
  // Single points only: the pair and the flock stay.
  cfg.max_cluster = 1;
  EXPECT_EQ(count(isolated_points(c, cfg)), 1u);
}

TEST(NoisePoints, TheRadiusGrowsWithTheSpacingSoSparseGroundIsNotNoise) {
  PointCloud c = ground(200, 0.3, 2);
  c.xyz.emplace_back(100.f, 100.f, 60.f);
  NoiseConfig cfg;
  double r = 0;
  const std::vector<uint8_t> iso = isolated_points(c, cfg, &r);
  EXPECT_GT(r, 6.0);
  EXPECT_LT(r, 8.5);
  EXPECT_EQ(count(iso), 1u);
  EXPECT_EQ(iso.back(), 1);
}

TEST(NoisePoints, IsolatedPointsTakeTheirNearestPointsLabel) {
  PointCloud c;
  c.xyz = {{0, 0, 0}, {1, 0, 0}, {10, 0, 8}, {10, 1, 8}, {9, 0, 30}};
  PointLabels pl;
  pl.label = {kGround, kGround, kTree, kTree, kIgnore};
  pl.p_ground = {0.9f, 0.9f, 0.1f, 0.2f, 0.f};
  pl.p_building = {0.5f, 0.5f, 0.3f, 0.3f, 0.5f};
  label_isolated_from_nearest(c, {0, 0, 0, 0, 1}, pl);
  EXPECT_EQ(pl.label[4], kTree);
  EXPECT_FLOAT_EQ(pl.p_ground[4], 0.1f);
  EXPECT_EQ(pl.label[0], kGround);
}

TEST(NoisePoints, OptionsAreValidated) {
  NoiseConfig cfg;
  EXPECT_THROW(config::apply(cfg, YAML::Load("max_cluster: 0"), "bad.yaml"), Error);
  EXPECT_THROW(config::apply(cfg, YAML::Load("min_radius: -2"), "bad.yaml"), Error);
  EXPECT_THROW(config::apply(cfg, YAML::Load("radius: 2"), "bad.yaml"), Error);
}
