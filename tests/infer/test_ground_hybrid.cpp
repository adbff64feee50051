// Step 0 of the post-processing (classical ground on sparse tiles) and the
// density-adapted voxel size.
#include <gtest/gtest.h>

#include <fstream>
#include <iterator>
#include <random>

#include "data/core/classes.hpp"
#include "data/io/io.hpp"
#include "infer/density_adapt.hpp"
#include "infer/ground_hybrid.hpp"
#include "infer/postprocess.hpp"
#include "infer/runner.hpp"
#include "model/hierarchy.hpp"
#include "test_support.hpp"
#include "tiny_model.hpp"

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

// The step as these tests were written for: on, p_keep 0.95, no veto.
GroundHybridConfig enabled_config() {
  GroundHybridConfig cfg;
  cfg.enabled = true;
  cfg.p_keep = 0.95;
  cfg.p_reject = 0.0;
  return cfg;
}

}  // namespace

TEST(GroundHybrid, OnByDefaultAndOffWhenDisabled) {
  std::vector<uint8_t> truth;
  PointCloud c = scene(1.0, truth);
  PointLabels pl = all_non_ground(c.size());
  GroundHybridConfig off;
  off.enabled = false;
  EXPECT_FALSE(ground_hybrid(c, pl, off, nullptr, nullptr));
  for (uint8_t l : pl.label) EXPECT_EQ(l, kBuilding);
  EXPECT_TRUE(ground_hybrid(c, pl, GroundHybridConfig(), nullptr, nullptr));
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
  PointCloud c = scene(6.0, truth);  // above max_density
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
  cfg.p_keep = 0.95;
  cfg.p_reject = 0.02;
  cfg.veto_max_rejected = 1.0;  // the veto on every tile (G rejects all of this tile's filter ground)
  ASSERT_TRUE(ground_hybrid(c, pl, cfg, nullptr, nullptr));
  EXPECT_EQ(pl.label[roof], kGround);
  EXPECT_EQ(pl.label[gnd], kBuilding);
}

TEST(GroundHybrid, VetoOnlyWhereTheModelAgreesWithTheFilter) {
  std::vector<uint8_t> truth;
  PointCloud c = scene(1.0, truth);
  GroundHybridConfig cfg = enabled_config();
  cfg.p_reject = 0.02;
  cfg.veto_max_rejected = 0.3;
  size_t gnd = 0;
  while (!truth[gnd]) ++gnd;
  // G fails here (all non-ground): its confident non-ground does not veto the filter's ground.
  PointLabels fail = all_non_ground(c.size());
  fail.p_ground[gnd] = 0.01f;
  std::vector<uint8_t> pmf = pmf_ground(c.xyz, cfg.pmf);
  EXPECT_NEAR(rejected_fraction(fail, pmf), 1.0, 1e-9);
  ASSERT_TRUE(ground_hybrid(c, fail, cfg, nullptr, nullptr));
  EXPECT_EQ(fail.label[gnd], kGround);
  // G agrees with the truth except at that point: the veto applies there.
  PointLabels agree = all_non_ground(c.size());
  for (size_t i = 0; i < c.size(); ++i)
    if (truth[i]) {
      agree.label[i] = kGround;
      agree.p_ground[i] = 0.8f;
    }
  agree.label[gnd] = kBuilding;
  agree.p_ground[gnd] = 0.01f;
  ASSERT_TRUE(pmf[gnd]);
  EXPECT_LT(rejected_fraction(agree, pmf), 0.3);
  ASSERT_TRUE(ground_hybrid(c, agree, cfg, nullptr, nullptr));
  EXPECT_EQ(agree.label[gnd], kBuilding);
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

TEST(GroundHybrid, TooSparseTileIsLeftToTheModel) {
  std::vector<uint8_t> truth;
  PointCloud c = scene(0.5, truth);  // below min_density 0.7
  GroundHybridConfig cfg = enabled_config();
  ASSERT_GT(cfg.min_density, 0.5);
  PointLabels pl = all_non_ground(c.size());
  uint64_t changed = 1;
  EXPECT_FALSE(ground_hybrid(c, pl, cfg, nullptr, &changed));
  EXPECT_EQ(changed, 0u);
  for (auto l : pl.label) EXPECT_EQ(l, kBuilding);
  cfg.min_density = 0.4;
  EXPECT_TRUE(ground_hybrid(c, pl, cfg, nullptr, &changed));
  EXPECT_GT(changed, c.size() / 2);
  // With the whole cloud's raster the file's density was checked by the runner: the tile's is not.
  cfg.min_density = 0.7;
  PmfRaster r(0, 0, cfg.pmf.cell_size, 60, 60);
  for (const auto& p : c.xyz) r.add(p.x(), p.y(), p.z());
  r.to_thresholds(cfg.pmf);
  PointLabels pw = all_non_ground(c.size());
  EXPECT_TRUE(ground_hybrid(c, pw, cfg, &r, nullptr));
}

TEST(GroundHybrid, StreamedRasterMeasuresTheFileDensity) {
  std::vector<uint8_t> truth;
  PointCloud c = scene(1.0, truth);
  for (int i = 0; i < 400; ++i) c.xyz.emplace_back(200.f + 0.01f * i, 5.f, 0.f);  // one far 5 m cell, 400 points
  test::TempDir dir;
  write_cloud(c, dir.file("in.las"));
  auto reader = open_reader(dir.file("in.las"));
  const CloudHeader& h = reader->header();
  const GroundHybridConfig cfg;
  const WholeCloudPmf w = stream_pmf_raster(*reader, h.min, h.max, 1.0, 1.0, cfg, 1000);
  // 3,600 + 400 points over the 144 cells of the scene and the far one.
  EXPECT_NEAR(w.density, occupied_cell_density(c, 5.0), 0.01);  // LAS rounding may move a border point
  EXPECT_NEAR(w.density, 4000.0 / (145 * 25.0), 0.02);
  // The reader was rewound, and the raster is the filter's decision on the same points.
  PointCloud back;
  ASSERT_EQ(reader->read(back, c.size() + 1), c.size());
  const std::vector<uint8_t> direct = pmf_ground(c.xyz, cfg.pmf);
  size_t same = 0;
  for (size_t i = 0; i < back.size(); ++i) {
    const Eigen::Vector3d p = back.world(i);
    same += uint8_t(w.raster.ground(p.x(), p.y(), p.z())) == direct[i];
  }
  EXPECT_GE(double(same) / c.size(), 0.999);
}

namespace {
std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}
}  // namespace

// The runner's file-level band: a file below min_density is left to G (byte-identical to the step
// off, its density measured and reported), one inside the band is changed, a dense one not measured.
TEST(GroundHybrid, RunnerLeavesFilesBelowMinDensityToTheModel) {
  test::TempDir dir;
  const std::string ckpt = dir.file("ckpt");
  Hierarchy(test::tiny_meta(48), 3).save(ckpt);
  const Hierarchy model = Hierarchy::load(ckpt);
  InferConfig on;
  on.threads = 1;
  on.temp_dir = dir.path();
  ASSERT_TRUE(on.post.ground_hybrid.enabled);  // the default
  InferConfig off = on;
  off.post.ground_hybrid.enabled = false;
  struct Case {
    double density;
    bool measured, changes;
  };
  for (const Case k : {Case{0.5, true, false}, Case{1.5, true, true}, Case{10.0, false, false}}) {
    std::vector<uint8_t> truth;
    PointCloud c = scene(k.density, truth);
    c.origin = Eigen::Vector3d(500000, 4000000, 100);
    const std::string in = dir.file("in.las"), a = dir.file("on.las"), b = dir.file("off.las");
    write_cloud(c, in);
    const InferReport rep = run_inference(in, a, model, on);
    run_inference(in, b, model, off);
    SCOPED_TRACE(k.density);
    if (k.measured)
      EXPECT_NEAR(rep.hybrid_density, k.density, 0.1);
    else
      EXPECT_LT(rep.hybrid_density, 0.0);
    EXPECT_EQ(rep.post.ground_hybrid > 0, k.changes);
    EXPECT_EQ(slurp(a) == slurp(b), !k.changes);
  }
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
