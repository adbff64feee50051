// Step 0 of the post-processing (classical ground on sparse tiles) and the
// density-adapted voxel size.
#include <gtest/gtest.h>

#include <random>

#include "data/core/classes.hpp"
#include "infer/density_adapt.hpp"
#include "infer/ground_hybrid.hpp"
#include "infer/postprocess.hpp"

using namespace terraseg;

namespace {

// A 60 x 60 m sloped ground at `density` pts/m^2 with a 12 x 12 x 8 m box building in the middle.
// truth_ground[i] = 1 for ground points.
PointCloud scene(double density, std::vector<uint8_t>& truth_ground) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(0.f, 60.f);
  PointCloud c;
  const size_t n = size_t(density * 3600);
  for (size_t i = 0; i < n; ++i) {
    const float x = u(rng), y = u(rng);
    const bool roof = x > 24 && x < 36 && y > 24 && y < 36;
    const float ground_z = 0.1f * x;
    c.xyz.emplace_back(x, y, roof ? ground_z + 8.f : ground_z);
    truth_ground.push_back(roof ? 0 : 1);
  }
  return c;
}

// Model output that gets the ground wrong: every point non-ground, P(ground) 0.3, building.
PointLabels all_non_ground(size_t n) {
  PointLabels pl;
  pl.label.assign(n, kBuilding);
  pl.p_ground.assign(n, 0.3f);
  pl.p_building.assign(n, 0.8f);
  return pl;
}

// The step is off by default (infer.yaml); these tests switch it on.
GroundHybridConfig enabled_config() {
  GroundHybridConfig cfg;
  cfg.enabled = true;
  return cfg;
}

}  // namespace

TEST(GroundHybrid, OffByDefault) {
  std::vector<uint8_t> truth;
  PointCloud c = scene(1.0, truth);
  PointLabels pl = all_non_ground(c.size());
  EXPECT_FALSE(ground_hybrid(c, pl, GroundHybridConfig(), nullptr, nullptr));
  for (uint8_t l : pl.label) EXPECT_EQ(l, kBuilding);
}

TEST(GroundHybrid, SparseTileTakesTheFilterGround) {
  std::vector<uint8_t> truth;
  PointCloud c = scene(1.0, truth);
  PointLabels pl = all_non_ground(c.size());
  uint64_t changed = 0;
  ASSERT_TRUE(ground_hybrid(c, pl, enabled_config(), nullptr, &changed));
  size_t right = 0;
  for (size_t i = 0; i < c.size(); ++i) right += (pl.label[i] == kGround) == bool(truth[i]);
  EXPECT_GT(double(right) / c.size(), 0.97);
  EXPECT_GT(changed, c.size() / 2);
  // The roof keeps S's decision.
  for (size_t i = 0; i < c.size(); ++i)
    if (!truth[i]) EXPECT_EQ(pl.label[i], kBuilding);
}

TEST(GroundHybrid, DenseTileIsLeftAlone) {
  std::vector<uint8_t> truth;
  PointCloud c = scene(6.0, truth);  // above max_density 5
  PointLabels pl = all_non_ground(c.size());
  uint64_t changed = 1;
  EXPECT_FALSE(ground_hybrid(c, pl, enabled_config(), nullptr, &changed));
  EXPECT_EQ(changed, 0u);
  for (auto l : pl.label) EXPECT_EQ(l, kBuilding);
}

TEST(GroundHybrid, ConfidentModelGroundAndVetoes) {
  std::vector<uint8_t> truth;
  PointCloud c = scene(1.0, truth);
  PointLabels pl = all_non_ground(c.size());
  // A roof point that G calls ground with P 0.99 stays ground (p_keep 0.95) ...
  size_t roof = 0;
  while (truth[roof]) ++roof;
  pl.label[roof] = kGround;
  pl.p_ground[roof] = 0.99f;
  // ... and a ground point with P(ground) 0.01 is vetoed when p_reject is 0.02.
  size_t gnd = 0;
  while (!truth[gnd]) ++gnd;
  pl.p_ground[gnd] = 0.01f;
  GroundHybridConfig cfg = enabled_config();
  cfg.p_reject = 0.02;
  ASSERT_TRUE(ground_hybrid(c, pl, cfg, nullptr, nullptr));
  EXPECT_EQ(pl.label[roof], kGround);
  EXPECT_EQ(pl.label[gnd], kBuilding);
}

TEST(GroundHybrid, WholeCloudRasterMatchesTheFilter) {
  std::vector<uint8_t> truth;
  PointCloud c = scene(1.0, truth);
  c.origin = Eigen::Vector3d(1000, 2000, 50);  // world = origin + xyz
  PmfConfig pcfg;
  const std::vector<uint8_t> direct = pmf_ground(c.xyz, pcfg);
  Eigen::Vector3d bmin(1e30, 1e30, 1e30);
  Eigen::Vector3d bmax = -bmin;
  for (size_t i = 0; i < c.size(); ++i) {
    bmin = bmin.cwiseMin(c.world(i));
    bmax = bmax.cwiseMax(c.world(i));
  }
  PmfRaster r(bmin.x(), bmin.y(), pcfg.cell_size, bmax.x(), bmax.y());
  for (size_t i = 0; i < c.size(); ++i) r.add(c.world(i).x(), c.world(i).y(), c.world(i).z());
  r.to_thresholds(pcfg);
  size_t same = 0;
  for (size_t i = 0; i < c.size(); ++i) same += uint8_t(r.ground(c.world(i).x(), c.world(i).y(), c.world(i).z())) == direct[i];
  EXPECT_GE(double(same) / c.size(), 0.999);
  // Through the step: the whole-cloud raster gives the filter's ground.
  PointLabels pl = all_non_ground(c.size());
  GroundHybridConfig cfg = enabled_config();
  cfg.p_keep = 1.0;
  ASSERT_TRUE(ground_hybrid(c, pl, cfg, &r, nullptr));
  for (size_t i = 0; i < c.size(); ++i)
    EXPECT_EQ(pl.label[i] == kGround, bool(r.ground(c.world(i).x(), c.world(i).y(), c.world(i).z())));
}

TEST(GroundHybrid, OccupiedCellDensity) {
  PointCloud c;
  for (int i = 0; i < 50; ++i) c.xyz.emplace_back(1.f, 1.f, 0.f);    // one 5 m cell
  for (int i = 0; i < 50; ++i) c.xyz.emplace_back(101.f, 1.f, 0.f);  // another, far away
  EXPECT_DOUBLE_EQ(occupied_cell_density(c, 5.0), 100.0 / 50.0);
  EXPECT_EQ(occupied_cell_density(PointCloud(), 5.0), 0.0);
}

TEST(DensityAdapt, ScaleFollowsTheDensity) {
  DensityAdaptConfig cfg;
  cfg.enabled = true;
  EXPECT_EQ(voxel_scale_for(30.0, cfg), 1.0);                  // dense: the checkpoint's grid
  EXPECT_EQ(voxel_scale_for(cfg.reference_density, cfg), 1.0);
  EXPECT_EQ(voxel_scale_for(1.5, cfg), 1.0);                   // sqrt(2/1.5) = 1.15 < 1.5
  EXPECT_EQ(voxel_scale_for(0.3, cfg), 2.5);                   // sqrt(6.67) = 2.58 -> 2.5
  EXPECT_EQ(voxel_scale_for(0.01, cfg), cfg.max_scale);        // clamped
  cfg.scale = 3.0;
  EXPECT_EQ(voxel_scale_for(30.0, cfg), 3.0);                  // fixed
  cfg.enabled = false;
  EXPECT_EQ(voxel_scale_for(0.3, cfg), 1.0);
}
