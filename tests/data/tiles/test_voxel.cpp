#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <random>

#include "data/io/io.hpp"
#include "data/tiles/voxel.hpp"
#include "test_support.hpp"

using namespace terraseg;

namespace {
// A small labelled scene: sloped ground (ASPRS 2), a box building with walls
// and a flat roof (6), a round tree crown (5), a few unclassified points (1).
PointCloud make_scene(uint32_t seed, double density = 20.0, double building_h = 12.0, double slope = 0.05,
                      double size = 60.0) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> noise(0, 0.03);
  PointCloud c;
  c.origin = Eigen::Vector3d(700000, 6600000, 100);
  auto add = [&](double x, double y, double z, uint8_t cls) {
    c.xyz.emplace_back(float(x), float(y), float(z + noise(rng)));
    c.classification.push_back(cls);
  };
  auto ground_z = [&](double x, double y) { return slope * x + 0.5 * std::sin(y / 9.0); };
  const double bx0 = 20, bx1 = 34, by0 = 18, by1 = 30;
  const size_t n_ground = size_t(density * size * size);
  for (size_t i = 0; i < n_ground; ++i) {
    double x = u(rng) * size, y = u(rng) * size;
    if (x > bx0 && x < bx1 && y > by0 && y < by1) continue;
    add(x, y, ground_z(x, y), u(rng) < 0.02 ? 1 : 2);
  }
  double base = ground_z(bx1, by0);
  // roof
  for (size_t i = 0; i < size_t(density * (bx1 - bx0) * (by1 - by0)); ++i)
    add(bx0 + u(rng) * (bx1 - bx0), by0 + u(rng) * (by1 - by0), base + building_h, 6);
  // walls (fewer points: aerial view)
  double perim = 2 * ((bx1 - bx0) + (by1 - by0));
  for (size_t i = 0; i < size_t(0.3 * density * perim * building_h); ++i) {
    double t = u(rng) * perim, h = base - 1 + u(rng) * (building_h + 1);
    double x, y;
    if (t < bx1 - bx0) x = bx0 + t, y = by0;
    else if ((t -= bx1 - bx0) < by1 - by0) x = bx1, y = by0 + t;
    else if ((t -= by1 - by0) < bx1 - bx0) x = bx1 - t, y = by1;
    else t -= bx1 - bx0, x = bx0, y = by1 - t;
    add(x, y, std::max(h, ground_z(x, y)), 6);
  }
  // tree crown: ellipsoid shell around (45, 45)
  for (size_t i = 0; i < size_t(density * 60); ++i) {
    double th = u(rng) * 2 * M_PI, ph = std::acos(2 * u(rng) - 1), r = 3.0 * std::cbrt(u(rng));
    double x = 45 + r * std::sin(ph) * std::cos(th), y = 45 + r * std::sin(ph) * std::sin(th);
    add(x, y, ground_z(45, 45) + 6 + 2.5 * std::cos(ph) * r / 3.0, 5);
  }
  return c;
}

double agreement(const PointCloud& c, const std::vector<VoxelTile>& tiles, const std::vector<PointVoxel>& own) {
  auto lut = ClassMap().make_lut();
  size_t tot = 0, ok = 0;
  for (size_t i = 0; i < c.size(); ++i) {
    uint8_t cls = lut[c.classification[i]];
    if (cls == kIgnore) continue;
    ++tot;
    ok += tiles[own[i].tile].labels[own[i].voxel] == cls;
  }
  return double(ok) / double(tot);
}
}  // namespace

TEST(Voxel, ConfigDefaultsAndChecks) {
  VoxelConfig v;
  EXPECT_NO_THROW(config::validate(v, "test"));
  EXPECT_EQ(v.tile_nxy(), 80);
  EXPECT_DOUBLE_EQ(v.tile_size_m(), 32.0);
  YAML::Node bad = YAML::Load("voxel_size: -1");
  EXPECT_THROW(config::apply(v, bad, "bad.yaml"), Error);
  VoxelConfig w;
  EXPECT_THROW(config::apply(w, YAML::Load("z_anchor: sky"), "bad.yaml"), Error);
  EXPECT_THROW(config::apply(w, YAML::Load("no_such_key: 1"), "bad.yaml"), Error);
  EXPECT_NE(config::to_yaml(v).find("terrain-following"), std::string::npos);
}

TEST(Voxel, EveryPointOwnedAndLabelsBackProject) {
  PointCloud c = make_scene(1);
  VoxelConfig cfg;
  ClassMap cm;
  std::vector<PointVoxel> own;
  auto tiles = voxelize_cloud(c, cfg, &cm, &own);
  ASSERT_FALSE(tiles.empty());
  for (size_t i = 0; i < c.size(); ++i) {
    ASSERT_GE(own[i].tile, 0) << i;
    ASSERT_GE(own[i].voxel, 0) << i;
    const auto& t = tiles[own[i].tile];
    ASSERT_LT(size_t(own[i].voxel), t.num_voxels());
    EXPECT_TRUE(t.in_core(t.coords[own[i].voxel][0], t.coords[own[i].voxel][1]));
  }
  double a = agreement(c, tiles, own);
  EXPECT_GE(a, 0.97) << "back-projection agreement " << a;
  // Features: right count, finite, roughly normalised.
  for (const auto& t : tiles) {
    ASSERT_EQ(t.features.size(), t.num_voxels() * voxel_feature_names().size());
    for (float f : t.features) {
      ASSERT_TRUE(std::isfinite(f));
      ASSERT_GE(f, -1.0f);
      ASSERT_LE(f, 1.5f);
    }
  }
}

TEST(Voxel, GeometricFeaturesSeparateGroundWallsAndRoofs) {
  PointCloud c = make_scene(2, 30.0);
  VoxelConfig cfg;
  ClassMap cm;
  auto tiles = voxelize_cloud(c, cfg, &cm);
  const int fv = voxel_feature_index("verticality"), fp = voxel_feature_index("planarity"),
            fh = voxel_feature_index("hag");
  double ground_vert = 0, roof_vert = 0, wall_vert = 0, ground_plan = 0;
  int ng = 0, nr = 0, nw = 0;
  for (const auto& t : tiles)
    for (size_t v = 0; v < t.num_voxels(); ++v) {
      if (t.point_count[v] < 2) continue;
      float hag = std::expm1(std::fabs(t.feature(v, fh)) * std::log1p(50.f));
      if (t.labels[v] == kGround) ground_vert += t.feature(v, fv), ground_plan += t.feature(v, fp), ++ng;
      if (t.labels[v] == kBuilding && hag > 11) roof_vert += t.feature(v, fv), ++nr;
      if (t.labels[v] == kBuilding && hag > 3 && hag < 9) wall_vert += t.feature(v, fv), ++nw;
    }
  ASSERT_GT(ng, 100);
  ASSERT_GT(nr, 50);
  ASSERT_GT(nw, 20);
  EXPECT_LT(ground_vert / ng, 0.2);
  EXPECT_GT(ground_plan / ng, 0.5);
  EXPECT_LT(roof_vert / nr, 0.2);
  EXPECT_GT(wall_vert / nw, 0.7);
}

TEST(Voxel, TerrainFollowingAnchorFitsTallBuildingsOnSlopes) {
  // 42 m tower on a 10% slope (extent 48 m incl. the 3 m margin): with the ground anchor the roof fits below the top layer.
  PointCloud c = make_scene(3, 10.0, 42.0, 0.10);
  VoxelConfig cfg;
  ClassMap cm;
  std::vector<PointVoxel> own;
  auto tiles = voxelize_cloud(c, cfg, &cm, &own);
  int top_layer = 0, bottom_ground = 0;
  auto lut = cm.make_lut();
  for (size_t i = 0; i < c.size(); ++i) {
    const auto& t = tiles[own[i].tile];
    int z = t.coords[own[i].voxel][2];
    if (z == cfg.tile_z - 1) ++top_layer;
    if (lut[c.classification[i]] == kGround && z == 0) ++bottom_ground;
    // z index ~ height above ground + margin: ground points sit near the margin layer.
    if (lut[c.classification[i]] == kGround) {
      EXPECT_GE(z * cfg.voxel_size, cfg.z_margin - 2.5) << i;
      EXPECT_LE(z * cfg.voxel_size, cfg.z_margin + 2.5) << i;
    }
  }
  EXPECT_EQ(top_layer, 0);
  EXPECT_EQ(bottom_ground, 0);
  // Voxel centres recover world heights (within a voxel).
  const auto& t = tiles[own[0].tile];
  Eigen::Vector3d w = t.voxel_centre(own[0].voxel);
  EXPECT_NEAR(w.z(), c.world(0).z(), cfg.voxel_size);
  EXPECT_NEAR(w.x(), c.world(0).x(), cfg.voxel_size);
}

TEST(Voxel, ClampsOutOfRangePoints) {
  PointCloud c = make_scene(4, 5.0);
  // one point far above, one far below
  c.xyz.emplace_back(10.f, 10.f, 500.f);
  c.classification.push_back(2);
  c.xyz.emplace_back(12.f, 10.f, -300.f);
  c.classification.push_back(2);
  VoxelConfig cfg;
  std::vector<PointVoxel> own;
  auto tiles = voxelize_cloud(c, cfg, nullptr, &own);
  size_t n = c.size();
  EXPECT_EQ(tiles[own[n - 2].tile].coords[own[n - 2].voxel][2], cfg.tile_z - 1);
  EXPECT_EQ(tiles[own[n - 1].tile].coords[own[n - 1].voxel][2], 0);
  for (const auto& t : tiles) EXPECT_TRUE(t.labels.empty());  // no class map -> unlabelled
}

TEST(Voxel, VoxelizeTileMarksOutsidePointsAndIsOrderIndependent) {
  PointCloud c = make_scene(5, 8.0);
  VoxelConfig cfg;
  ClassMap cm;
  Eigen::Vector2d core_min(c.origin.x() + 10, c.origin.y() + 10);
  std::vector<int32_t> pv;
  VoxelTile t = voxelize_tile(c, cfg, core_min, &cm, &pv, 3, 4);
  EXPECT_EQ(t.tile_ix, 3);
  ASSERT_EQ(pv.size(), c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    Eigen::Vector3d w = c.world(i);
    double x = w.x() - core_min.x() + cfg.halo_m(), y = w.y() - core_min.y() + cfg.halo_m();
    bool inside = x >= 0.01 && y >= 0.01 && x < 39.99 && y < 39.99;
    bool outside = x < -0.01 || y < -0.01 || x > 40.01 || y > 40.01;
    if (inside) EXPECT_GE(pv[i], 0) << i;
    if (outside) EXPECT_EQ(pv[i], -1) << i;
  }
  // Reversed point order -> identical tile.
  std::vector<size_t> rev(c.size());
  for (size_t i = 0; i < rev.size(); ++i) rev[i] = rev.size() - 1 - i;
  PointCloud r = c.subset(rev);
  std::vector<int32_t> pv2;
  VoxelTile t2 = voxelize_tile(r, cfg, core_min, &cm, &pv2, 3, 4);
  ASSERT_EQ(t.coords, t2.coords);
  EXPECT_EQ(t.labels, t2.labels);
  ASSERT_EQ(t.features.size(), t2.features.size());
  for (size_t k = 0; k < t.features.size(); ++k) ASSERT_NEAR(t.features[k], t2.features[k], 1e-4);
  for (size_t i = 0; i < c.size(); ++i) EXPECT_EQ(pv[i], pv2[rev.size() - 1 - i]);
}

TEST(Voxel, FeetAreConvertedToMetres) {
  PointCloud m = make_scene(6, 5.0);
  PointCloud f = m;
  const double ft = 0.3048;
  f.origin /= ft;
  for (auto& p : f.xyz) p /= float(ft);
  f.crs.horizontal_units = LinearUnit::foot_international;
  f.crs.vertical_units = LinearUnit::foot_international;
  VoxelConfig cfg;
  ClassMap cm;
  auto tm = voxelize_cloud(m, cfg, &cm), tf = voxelize_cloud(f, cfg, &cm);
  ASSERT_EQ(tm.size(), tf.size());
  size_t vm = 0, vf = 0;
  for (size_t i = 0; i < tm.size(); ++i) vm += tm[i].num_voxels(), vf += tf[i].num_voxels();
  EXPECT_NEAR(double(vf), double(vm), 0.01 * vm);
}

TEST(Voxel, ColourChannels) {
  PointCloud c = make_scene(7, 5.0);
  VoxelConfig cfg;
  const int fr = voxel_feature_index("r"), fhc = voxel_feature_index("has_colour");
  // no rgb column
  auto t0 = voxelize_cloud(c, cfg, nullptr);
  for (const auto& t : t0)
    for (size_t v = 0; v < t.num_voxels(); ++v) EXPECT_EQ(t.feature(v, fhc), 0.f);
  // all-zero rgb: treated as no colour
  c.rgb.assign(c.size(), {0, 0, 0});
  auto t1 = voxelize_cloud(c, cfg, nullptr);
  for (const auto& t : t1)
    for (size_t v = 0; v < t.num_voxels(); ++v) EXPECT_EQ(t.feature(v, fhc), 0.f);
  // 8-bit values in 16-bit fields
  c.rgb.assign(c.size(), {200, 100, 50});
  auto t2 = voxelize_cloud(c, cfg, nullptr);
  EXPECT_NEAR(t2[0].feature(0, fr), 200.f / 255.f, 1e-4);
  EXPECT_EQ(t2[0].feature(0, fhc), 1.f);
  c.rgb.assign(c.size(), {51400, 100, 50});
  auto t3 = voxelize_cloud(c, cfg, nullptr);
  EXPECT_NEAR(t3[0].feature(0, fr), 51400.f / 65535.f, 1e-4);
}

TEST(Voxel, ReturnChannels) {
  PointCloud c = make_scene(8, 5.0);
  VoxelConfig cfg;
  const int fm = voxel_feature_index("multi_return"), fn = voxel_feature_index("not_last_return"),
            fh = voxel_feature_index("has_returns");
  auto all_zero = [&](const std::vector<VoxelTile>& ts) {
    for (const auto& t : ts)
      for (size_t v = 0; v < t.num_voxels(); ++v)
        if (t.feature(v, fm) != 0.f || t.feature(v, fn) != 0.f || t.feature(v, fh) != 0.f) return false;
    return true;
  };
  // No return columns, and single returns only (photogrammetry-like): no return information.
  EXPECT_TRUE(all_zero(voxelize_cloud(c, cfg, nullptr)));
  c.return_number.assign(c.size(), 1);
  c.number_of_returns.assign(c.size(), 1);
  EXPECT_TRUE(all_zero(voxelize_cloud(c, cfg, nullptr)));
  // Every point the first of two returns: multi 1, not-last 1; every point the last of two: multi 1, not-last 0.
  c.number_of_returns.assign(c.size(), 2);
  auto t1 = voxelize_cloud(c, cfg, nullptr);
  EXPECT_EQ(t1[0].feature(0, fm), 1.f);
  EXPECT_EQ(t1[0].feature(0, fn), 1.f);
  EXPECT_EQ(t1[0].feature(0, fh), 1.f);
  c.return_number.assign(c.size(), 2);
  auto t2 = voxelize_cloud(c, cfg, nullptr);
  EXPECT_EQ(t2[0].feature(0, fm), 1.f);
  EXPECT_EQ(t2[0].feature(0, fn), 0.f);
  // Alternating first-of-two / single: the fractions are the voxel's shares.
  for (size_t i = 0; i < c.size(); ++i) {
    c.return_number[i] = 1;
    c.number_of_returns[i] = (i % 2) ? 2 : 1;
  }
  auto t3 = voxelize_cloud(c, cfg, nullptr);
  double sum_m = 0, sum_w = 0;
  for (const auto& t : t3)
    for (size_t v = 0; v < t.num_voxels(); ++v) {
      EXPECT_EQ(t.feature(v, fm), t.feature(v, fn));
      sum_m += t.feature(v, fm) * t.point_count[v];
      sum_w += t.point_count[v];
    }
  EXPECT_NEAR(sum_m / sum_w, 0.5, 0.02);
}

TEST(Voxel, BackProjectionOnRealMontpellier) {
  TERRASEG_REQUIRE_REAL_DATA();
  PointCloud c = read_cloud(test::real_file("montpellier/77055_627760.las"));
  VoxelConfig cfg;
  ClassMap cm;
  std::vector<PointVoxel> own;
  auto tiles = voxelize_cloud(c, cfg, &cm, &own);
  double a = agreement(c, tiles, own);
  std::printf("real montpellier/77055_627760.las back-projection agreement at %.2f m: %.4f\n", cfg.voxel_size, a);
  EXPECT_GE(a, 0.97);
}
