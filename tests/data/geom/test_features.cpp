#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "data/geom/features.hpp"
#include "data/geom/neighbors.hpp"

using namespace terraseg;

namespace {
std::vector<Eigen::Vector3f> random_points(size_t n, uint32_t seed, float ext = 20.f) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-ext, ext);
  std::vector<Eigen::Vector3f> p(n);
  for (auto& x : p) x = Eigen::Vector3f(u(rng), u(rng), u(rng) * 0.3f);
  return p;
}
std::vector<uint32_t> brute_radius(const std::vector<Eigen::Vector3f>& p, const Eigen::Vector3f& q, float r, bool xy) {
  std::vector<uint32_t> o;
  for (uint32_t i = 0; i < p.size(); ++i) {
    Eigen::Vector3f d = p[i] - q;
    if (xy) d.z() = 0;
    if (d.squaredNorm() <= r * r) o.push_back(i);
  }
  return o;
}
}  // namespace

TEST(Neighbors, BackendsAgreeWithBruteForce) {
  auto pts = random_points(3000, 7);
  for (bool xy : {false, true}) {
    NeighborSearch kd(pts, xy, SearchBackend::kdtree);
    NeighborSearch vh(pts, xy, SearchBackend::voxel_hash, 1.5f);
    NeighborSearch vh_auto(pts, xy, SearchBackend::voxel_hash);  // cell from density
    std::vector<uint32_t> a, b, c;
    for (int t = 0; t < 200; ++t) {
      const Eigen::Vector3f& q = pts[t * 13];
      for (float r : {0.5f, 1.5f, 3.0f}) {
        auto want = brute_radius(pts, q, r, xy);
        kd.radius(q, r, a);
        vh.radius(q, r, b);
        vh_auto.radius(q, r, c);
        std::sort(a.begin(), a.end());
        std::sort(b.begin(), b.end());
        std::sort(c.begin(), c.end());
        ASSERT_EQ(a, want) << "kdtree xy=" << xy << " r=" << r;
        ASSERT_EQ(b, want) << "voxel xy=" << xy << " r=" << r;
        ASSERT_EQ(c, want) << "voxel(auto cell) xy=" << xy << " r=" << r;
        EXPECT_EQ(kd.count(q, r), want.size());
      }
    }
  }
}

TEST(Neighbors, KnnAgrees) {
  auto pts = random_points(2000, 3);
  for (bool xy : {false, true}) {
    NeighborSearch kd(pts, xy, SearchBackend::kdtree);
    NeighborSearch vh(pts, xy, SearchBackend::voxel_hash, 1.0f);
    std::vector<uint32_t> a, b;
    std::vector<float> da, db;
    for (int t = 0; t < 100; ++t) {
      Eigen::Vector3f q = pts[t * 7] + Eigen::Vector3f(0.1f, -0.2f, 0.05f);
      kd.knn(q, 16, a, &da);
      vh.knn(q, 16, b, &db);
      ASSERT_EQ(a.size(), 16u);
      ASSERT_EQ(b.size(), 16u);
      for (size_t k = 0; k < 16; ++k) EXPECT_NEAR(da[k], db[k], 1e-5f);
      EXPECT_TRUE(std::is_sorted(db.begin(), db.end()));
    }
    // k larger than the set
    std::vector<Eigen::Vector3f> few(pts.begin(), pts.begin() + 5);
    NeighborSearch v2(few, xy, SearchBackend::voxel_hash, 0.1f);
    v2.knn(Eigen::Vector3f(100, 100, 0), 10, b);
    EXPECT_EQ(b.size(), 5u);
  }
}

TEST(Neighbors, InclusiveRadiusOnGrid) {
  std::vector<Eigen::Vector3f> pts;
  for (int i = -2; i <= 2; ++i)
    for (int j = -2; j <= 2; ++j) pts.emplace_back(float(i), float(j), 0.f);
  for (auto b : {SearchBackend::kdtree, SearchBackend::voxel_hash}) {
    NeighborSearch s(pts, false, b, 1.0f);
    EXPECT_EQ(s.count(Eigen::Vector3f(0, 0, 0), 1.0f), 5u);  // centre + 4 at exactly 1
    EXPECT_EQ(s.count(Eigen::Vector3f(0, 0, 0), 0.999f), 1u);
  }
}

TEST(Neighbors, MetricPointsUseUnits) {
  PointCloud c;
  c.xyz = {Eigen::Vector3f(10, 20, 30)};
  c.crs.horizontal_units = LinearUnit::foot_international;
  c.crs.vertical_units = LinearUnit::foot_international;
  auto m = metric_points(c);
  EXPECT_NEAR(m[0].x(), 3.048f, 1e-5f);
  EXPECT_NEAR(m[0].z(), 9.144f, 1e-5f);
}

TEST(Features, PlaneWallAndLine) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-5.f, 5.f), n(-0.01f, 0.01f);
  std::vector<Eigen::Vector3f> plane, wall;
  for (int i = 0; i < 4000; ++i) plane.emplace_back(u(rng), u(rng), n(rng));
  for (int i = 0; i < 4000; ++i) wall.emplace_back(u(rng), n(rng), u(rng));
  FeatureConfig cfg;
  cfg.radius = 1.0;
  for (const char* b : {"kdtree", "voxel_hash"}) {
    cfg.search = b;
    Features fp = compute_features(plane, cfg), fw = compute_features(wall, cfg);
    for (size_t i = 0; i < 100; ++i) {
      ASSERT_TRUE(fp.valid[i]);
      EXPECT_LT(fp.verticality[i], 0.02f) << b;
      EXPECT_GT(fw.verticality[i], 0.98f) << b;
      EXPECT_NEAR(fp.normal[i].z(), 1.f, 0.02f);
      EXPECT_LT(fp.eigenvalues[i][2], 0.01f);
      EXPECT_FLOAT_EQ(fp.eigenvalues[i][0], 1.f);
      EXPECT_LT(fp.roughness[i], 0.03f);
      EXPECT_GT(fp.neighbors[i], 50u);
    }
  }
  // A line along x: one dominant eigenvalue.
  std::vector<Eigen::Vector3f> line;
  for (int i = 0; i < 2000; ++i) line.emplace_back(i * 0.01f, n(rng), n(rng));
  Features fl0 = compute_features(line, cfg);
  EXPECT_GT(fl0.linearity(1000), 0.99f);
  EXPECT_LT(fl0.planarity(1000), 0.01f);
  // A point 0.5 m above a flat 1-m neighbourhood: roughness = 0.5/1 (the
  // plane fitted with it included is lifted by 0.5/n).
  std::vector<Eigen::Vector3f> grid;
  for (int i = -10; i <= 10; ++i)
    for (int j = -10; j <= 10; ++j) grid.emplace_back(i * 0.1f, j * 0.1f, 0.f);
  grid.emplace_back(0.f, 0.f, 0.5f);
  Features fg = compute_features(grid, cfg);
  size_t top = grid.size() - 1;
  uint32_t k = fg.neighbors[top];
  EXPECT_NEAR(fg.roughness[top], 0.5 * (1.0 - 1.0 / k), 1e-3) << k;
  // Isolated point: invalid, zeros.
  std::vector<Eigen::Vector3f> lone{{0, 0, 0}, {10, 10, 10}, {10.1f, 10, 10}};
  Features fl = compute_features(lone, cfg);
  EXPECT_EQ(fl.valid[0], 0);
  EXPECT_EQ(fl.neighbors[0], 1u);
  EXPECT_EQ(fl.verticality[0], 0.f);
}

TEST(Features, KnnNeighbourhoodAndThreadsDeterministic) {
  auto pts = random_points(5000, 11, 10.f);
  FeatureConfig cfg;
  cfg.knn = 12;
  Features a = compute_features(pts, cfg);
  cfg.threads = 1;
  Features b = compute_features(pts, cfg);
  for (size_t i = 0; i < pts.size(); ++i) {
    EXPECT_EQ(a.neighbors[i], 12u);
    EXPECT_EQ(a.verticality[i], b.verticality[i]);
    EXPECT_GE(a.roughness[i], 0.f);
    EXPECT_LE(a.roughness[i], 1.f);
  }
}

TEST(Features, ColourEightBitDetection) {
  PointCloud c;
  c.xyz.assign(2, Eigen::Vector3f::Zero());
  c.rgb = {{10, 20, 255}, {0, 0, 0}};
  EXPECT_FALSE(rgb_is_16bit(c));
  EXPECT_EQ(rgb8(c)[0][2], 255);
  EXPECT_EQ(rgb8(c)[0][0], 10);
  c.rgb = {{257 * 10, 257 * 60, 65535}, {0, 0, 0}};
  EXPECT_TRUE(rgb_is_16bit(c));
  EXPECT_EQ(rgb8(c)[0][0], 10);
  EXPECT_EQ(rgb8(c)[0][1], 60);
  EXPECT_EQ(rgb8(c)[0][2], 255);
}
