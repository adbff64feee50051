// Fusion tests on synthetic in-memory scenes: ICP variants recover known
// transforms, the ground step zeroes x/y translation, the seam field closes a
// bowl, merge leaves no city point inside the footprint, bad pairs fail clearly.
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <random>

#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "fusion/footprint.hpp"
#include "fusion/georef.hpp"
#include "fusion/ground_border.hpp"
#include "fusion/icp.hpp"
#include "fusion/merge.hpp"
#include "fusion/pipeline.hpp"
#include "fusion/quality.hpp"
#include "fusion/report.hpp"
#include "fusion/seam_field.hpp"
#include "test_support.hpp"

using namespace terraseg;
using namespace terraseg::fusion;

namespace {

const Eigen::Vector3d kWorld(500000.0, 5000000.0, 100.0);  // UTM-sized coordinates

double terrain(double x, double y) { return 0.02 * x + 1.2 * std::sin(x / 23.0) * std::cos(y / 31.0); }

struct Box {
  double x0, y0, x1, y1, h;
};
const Box kBoxes[] = {{-40, -35, -28, -20, 8},  {-10, -42, 2, -30, 11}, {20, -38, 34, -26, 6},  {-45, -5, -33, 8, 9},
                      {-12, -8, 0, 5, 12},       {15, -10, 28, 2, 7},    {-38, 22, -26, 36, 10}, {-8, 25, 6, 38, 6},
                      {22, 20, 36, 34, 13},      {38, -20, 48, -8, 8}};

// A scene of ground + box buildings in local coordinates (x, y in [-h, h]).
// Returns points and class codes (2 ground, 6 building).
void scene(double half, double step, std::mt19937_64& rng, std::vector<Eigen::Vector3d>& pts, std::vector<uint8_t>& cls) {
  std::uniform_real_distribution<double> j(-0.5 * step, 0.5 * step);
  for (double x = -half; x <= half; x += step)
    for (double y = -half; y <= half; y += step) {
      double px = x + j(rng), py = y + j(rng);
      bool roof = false;
      for (const Box& b : kBoxes)
        if (px >= b.x0 && px <= b.x1 && py >= b.y0 && py <= b.y1) {
          pts.emplace_back(px, py, terrain(b.x0, b.y0) + b.h);
          cls.push_back(6);
          roof = true;
          break;
        }
      if (!roof) {
        pts.emplace_back(px, py, terrain(px, py));
        cls.push_back(2);
      }
    }
  for (const Box& b : kBoxes) {  // walls
    double base = terrain(b.x0, b.y0);
    for (double z = 0; z < b.h; z += step) {
      for (double x = b.x0; x <= b.x1; x += step) {
        pts.emplace_back(x, b.y0, base + z);
        pts.emplace_back(x, b.y1, base + z);
        cls.push_back(6);
        cls.push_back(6);
      }
      for (double y = b.y0; y <= b.y1; y += step) {
        pts.emplace_back(b.x0, y, base + z);
        pts.emplace_back(b.x1, y, base + z);
        cls.push_back(6);
        cls.push_back(6);
      }
    }
  }
}

PointCloud make_cloud(const std::vector<Eigen::Vector3d>& local, const std::vector<uint8_t>& cls, int epsg) {
  PointCloud c;
  c.origin = kWorld;
  c.xyz.reserve(local.size());
  for (const auto& p : local) c.xyz.push_back(p.cast<float>());
  c.classification = cls;
  if (epsg) {
    c.crs = crs_from_definition("EPSG:" + std::to_string(epsg), "test");
  }
  return c;
}

Eigen::Matrix4d rigid(double yaw_deg, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 3>(0, 0) = Eigen::AngleAxisd(yaw_deg * M_PI / 180, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.block<3, 1>(0, 3) = t;
  return T;
}

double bowl(double x, double y, double amp, double R) { return amp * (x * x + y * y) / (R * R); }

// A UAV/city pair: city = whole scene thinned + noise; UAV = dense crop, noise,
// optional bowl, then the rigid distortion `D` (UAV = D * truth).
struct Pair {
  PointCloud uav, city;
  std::vector<Eigen::Vector3d> truth;  // UAV points before distortion, local to kWorld
};

Pair make_pair(const Eigen::Matrix4d& D, double bowl_amp, uint64_t seed = 7) {
  std::mt19937_64 rng(seed);
  std::vector<Eigen::Vector3d> all;
  std::vector<uint8_t> cls;
  scene(60, 0.5, rng, all, cls);
  std::normal_distribution<double> n1(0, 0.01), n3(0, 0.03);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector3d> city, uav;
  std::vector<uint8_t> ccls, ucls;
  Pair p;
  for (size_t i = 0; i < all.size(); ++i) {
    const auto& q = all[i];
    if (u(rng) < 0.35) {
      city.push_back(q + Eigen::Vector3d(n3(rng), n3(rng), n3(rng)));
      ccls.push_back(cls[i]);
    }
    if (std::abs(q.x()) <= 32 && std::abs(q.y()) <= 28) {
      Eigen::Vector3d t = q + Eigen::Vector3d(n1(rng), n1(rng), n1(rng));
      p.truth.push_back(t);
      Eigen::Vector3d d = t;
      d.z() += bowl(t.x(), t.y(), bowl_amp, std::hypot(32.0, 28.0));
      d = D.block<3, 3>(0, 0) * d + D.block<3, 1>(0, 3);
      uav.push_back(d);
      ucls.push_back(cls[i]);
    }
  }
  p.uav = make_cloud(uav, ucls, 32631);
  p.city = make_cloud(city, ccls, 32631);
  return p;
}

double rmse_vs_truth(const Pair& p, const PointCloud& corrected) {
  double s = 0;
  for (size_t i = 0; i < p.truth.size(); ++i) s += (corrected.world(i) - (kWorld + p.truth[i])).squaredNorm();
  return std::sqrt(s / double(p.truth.size()));
}

FuseConfig fast_config() {
  FuseConfig c;
  c.voxel = 0.8;
  return c;
}

const StageRecord& stage(const FusionResult& r, const std::string& name) {
  for (const auto& s : r.stages)
    if (s.name == name) return s;
  throw std::runtime_error("no stage " + name);
}

}  // namespace

TEST(Footprint, HullContainsAndDistance) {
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i <= 10; ++i)
    for (int j = 0; j <= 10; ++j) pts.emplace_back(i, j);
  Footprint f = Footprint::from_points(pts);
  EXPECT_EQ(f.hull().size(), 4u);
  EXPECT_NEAR(f.area(), 100.0, 1e-9);
  EXPECT_TRUE(f.contains(5, 5));
  EXPECT_TRUE(f.contains(0, 0));
  EXPECT_FALSE(f.contains(10.01, 5));
  EXPECT_NEAR(f.signed_distance(5, 5), 5.0, 1e-9);
  EXPECT_NEAR(f.signed_distance(12, 5), -2.0, 1e-9);
  EXPECT_TRUE(f.in_border_band(1, 5, 2));
  EXPECT_FALSE(f.in_border_band(5, 5, 2));
  EXPECT_TRUE(f.contains_buffered(11, 5, 2));
  EXPECT_TRUE(Footprint::from_points({{0, 0}, {1, 1}}).empty());
}

TEST(Footprint, HullOfManyPointsIsTheConvexPolygonTheyFill) {
  // A convex heptagon's vertices among 20,000 points inside it (some on its
  // edges): the hull is the heptagon, counter-clockwise from its lowest-x vertex.
  std::vector<Eigen::Vector2d> poly;
  for (int k = 0; k < 7; ++k) {
    const double a = 2 * M_PI * k / 7 + 0.3;
    poly.emplace_back(40 * std::cos(a) + 3 * k, 25 * std::sin(a));
  }
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Eigen::Vector2d> pts;
  for (int i = 0; i < 20000; ++i) {
    // A random point of a random fan triangle (vertex 0, k, k+1), or of an edge.
    int k = 1 + int(u(rng) * 5);
    double s = u(rng), t = u(rng);
    if (s + t > 1) s = 1 - s, t = 1 - t;
    if (i % 10 == 0) k = 2 + i % 4, t = 0;  // on a diagonal (0, k): inside
    pts.push_back(poly[0] + s * (poly[size_t(k)] - poly[0]) + t * (poly[size_t(k) + 1] - poly[0]));
  }
  for (const auto& v : poly) pts.insert(pts.begin() + long(pts.size() / 2), v);
  const Footprint f = Footprint::from_points(pts);
  ASSERT_EQ(f.hull().size(), 7u);
  size_t first = 0;
  for (size_t k = 1; k < 7; ++k)
    if (poly[k].x() < poly[first].x()) first = k;
  for (size_t k = 0; k < 7; ++k) EXPECT_EQ(f.hull()[k], poly[(first + k) % 7]) << k;
  for (size_t i = 0; i < pts.size(); i += 97) EXPECT_TRUE(f.contains_buffered(pts[i].x(), pts[i].y(), 1e-9));
  EXPECT_FALSE(f.contains_buffered(200, 0, 5));
  EXPECT_TRUE(f.contains_buffered(f.max().x() + 4, 0.5 * (f.min().y() + f.max().y()), 50));
}

TEST(VoxelDownsample, CentroidsInTheOrderOfEachVoxelsFirstPoint) {
  // 50,000 points in 2,000 x 3 x 3 voxels (the table grows several times),
  // negative coordinates included, against a plain map.
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> ux(-300, 700), uyz(-1.4, 1.4);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 50000; ++i) pts.emplace_back(ux(rng), uyz(rng), uyz(rng) + 100);
  const double voxel = 0.5;
  std::map<std::array<int64_t, 3>, size_t> slot;
  std::vector<Eigen::Vector3d> sum;
  std::vector<double> count;
  for (const auto& p : pts) {
    const std::array<int64_t, 3> k{int64_t(std::floor(p.x() / voxel)), int64_t(std::floor(p.y() / voxel)),
                                   int64_t(std::floor(p.z() / voxel))};
    auto [it, fresh] = slot.emplace(k, sum.size());
    if (fresh) {
      sum.emplace_back(0, 0, 0);
      count.push_back(0);
    }
    sum[it->second] += p;
    count[it->second] += 1;
  }
  const std::vector<Eigen::Vector3d> got = voxel_downsample(pts, voxel);
  ASSERT_EQ(got.size(), sum.size());
  for (size_t s = 0; s < got.size(); ++s) EXPECT_EQ(got[s], sum[s] / count[s]) << s;
  EXPECT_EQ(voxel_downsample(pts, 0).size(), pts.size());
}

TEST(Icp, BoundedNearestIsTheNearestWithinTheBound) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(0, 20);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 3000; ++i) pts.emplace_back(u(rng), u(rng), 0.1 * u(rng));
  const IcpTarget t(pts);
  for (int q = 0; q < 2000; ++q) {
    const Eigen::Vector3d x(u(rng) * 1.5 - 5, u(rng) * 1.5 - 5, u(rng) - 5);
    size_t j, k;
    double d2, e2;
    ASSERT_TRUE(t.nearest(x, j, d2));
    const double bound = 0.5 * u(rng) * u(rng);
    const bool found = t.nearest_within(x, bound, k, e2);
    EXPECT_EQ(found, d2 <= bound) << q;
    if (found) {
      EXPECT_EQ(k, j);
      EXPECT_EQ(e2, d2);
    }
    ASSERT_TRUE(t.nearest_within(x, d2, k, e2)) << "a point exactly at the bound is accepted";
    EXPECT_EQ(k, j);
  }
}

TEST(GroundStep, DenseCellsUseAnEvenStrideOfTheirPoints) {
  // City ground z = 0 under UAV ground points: cell (0, 0) holds 100 points,
  // cell (1, 0) 10. With max_per_cell 16 the dense cell keeps 16 of its
  // points, spread over its order (the gap is the UAV z of point i, so the
  // median shows which were used); the sparse cell is untouched.
  std::vector<Eigen::Vector3d> city;
  for (int i = -10; i <= 20; ++i)
    for (int j = -10; j <= 10; ++j) city.emplace_back(0.5 * i, 0.5 * j, 0.0);
  const GroundSurface surface(city, 8, 5.0);
  std::vector<Eigen::Vector3d> uav;
  for (int i = 0; i < 100; ++i) uav.emplace_back(0.1 + 0.008 * i, 0.5, i < 80 ? 0.01 * i : 5.0);
  for (int i = 0; i < 10; ++i) uav.emplace_back(1.5, 0.5, 0.2);
  const Footprint fp = Footprint::from_points({{-5, -5}, {10, -5}, {10, 5}, {-5, 5}});
  const std::vector<GroundDiff> all = ground_differences(uav, surface, fp, 1.0);
  const std::vector<GroundDiff> thin = ground_differences(uav, surface, fp, 1.0, 16);
  ASSERT_EQ(all.size(), 2u);
  ASSERT_EQ(thin.size(), 2u);
  EXPECT_EQ(all[0].count, 100);
  EXPECT_EQ(thin[0].count, 16);
  // The stride keeps points 6, 12, 18, 24, 31, ..., 74 (gaps 0.06 .. 0.74) and 81, 87, 93, 99 (5.0):
  // the median of those 16 is (0.49 + 0.56) / 2; of all 100 it is (0.49 + 0.50) / 2.
  EXPECT_NEAR(thin[0].gap, 0.5 * (0.49 + 0.56), 1e-9);
  EXPECT_NEAR(all[0].gap, 0.5 * (0.49 + 0.50), 1e-9);
  EXPECT_EQ(thin[1].count, 10);
  EXPECT_DOUBLE_EQ(thin[1].gap, all[1].gap);
  const std::vector<GroundDiff> same = ground_differences(uav, surface, fp, 1.0, 100);
  EXPECT_DOUBLE_EQ(same[0].gap, all[0].gap);
  EXPECT_DOUBLE_EQ(same[0].x, all[0].x);
}

TEST(Georef, ProjectsKnownPointAndRefusesUnrelatedCrs) {
  Georef g("EPSG:4326", "EPSG:2154", "test");
  EXPECT_FALSE(g.identity());
  Eigen::Vector3d p = g.transform(Eigen::Vector3d(3.0, 46.5, 0));  // Lambert-93's projection centre (lon, lat)
  EXPECT_NEAR(p.x(), 700000.0, 0.01);
  EXPECT_NEAR(p.y(), 6600000.0, 0.01);
  Georef same("EPSG:2154", "EPSG:2154", "test");
  EXPECT_TRUE(same.identity());
  const std::string local =
      "LOCAL_CS[\"site grid\",LOCAL_DATUM[\"site\",0],UNIT[\"metre\",1],AXIS[\"X\",EAST],AXIS[\"Y\",NORTH]]";
  try {
    Georef bad(local, "EPSG:2154", "uav.las -> target CRS");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot relate"), std::string::npos) << e.what();
  }
}

class IcpVariants : public ::testing::TestWithParam<std::string> {};

TEST_P(IcpVariants, RecoversKnownTransform) {
  std::mt19937_64 rng(3);
  std::vector<Eigen::Vector3d> pts;
  std::vector<uint8_t> cls;
  scene(45, 0.6, rng, pts, cls);
  std::vector<Eigen::Vector3d> tgt = voxel_downsample(pts, 0.5);
  const Eigen::Matrix4d truth = rigid(2.0, Eigen::Vector3d(1.2, -0.8, 0.3));  // source = truth^-1 * target
  std::vector<Eigen::Vector3d> src;
  std::normal_distribution<double> n(0, 0.01);
  for (const auto& p : pts)
    if (std::abs(p.x()) < 30 && std::abs(p.y()) < 30) src.push_back(p + Eigen::Vector3d(n(rng), n(rng), n(rng)));
  src = transformed(voxel_downsample(src, 0.5), truth.inverse());
  IcpTarget target(tgt);
  IcpConfig cfg;
  cfg.variant = GetParam();
  cfg.distances = {5, 2, 1, 0.5};
  IcpResult r = icp(src, target, Eigen::Matrix4d::Identity(), cfg, "test");
  Eigen::Matrix4d err = r.transform * truth.inverse();
  EXPECT_LT(rotation_angle_deg(err), 0.05) << GetParam();
  EXPECT_LT((err.block<3, 1>(0, 3).norm()), 0.05) << GetParam();
  EXPECT_GT(r.fitness, 0.8);
  EXPECT_LT(r.rmse, 0.4);
  // The iterations actually run (PCL's too), not the cap: an easy pair converges before it.
  EXPECT_GT(r.iterations, 0);
  EXPECT_LT(r.iterations, cfg.max_iterations * int(cfg.distances.size())) << GetParam();
}
INSTANTIATE_TEST_SUITE_P(All, IcpVariants,
                         ::testing::Values("point_to_point", "point_to_plane", "gicp", "pcl_point_to_point",
                                           "pcl_point_to_plane", "pcl_gicp"));

TEST(Icp, RobustKernelsResistOutliers) {
  std::mt19937_64 rng(5);
  std::vector<Eigen::Vector3d> pts;
  std::vector<uint8_t> cls;
  scene(40, 0.6, rng, pts, cls);
  std::vector<Eigen::Vector3d> tgt = voxel_downsample(pts, 0.5);
  const Eigen::Matrix4d truth = rigid(-1.5, Eigen::Vector3d(-0.6, 0.9, -0.2));
  std::vector<Eigen::Vector3d> src = transformed(voxel_downsample(pts, 0.7), truth.inverse());
  std::uniform_real_distribution<double> u(-40, 40), uz(0, 4);
  for (int i = 0; i < 1500; ++i) src.emplace_back(u(rng), u(rng), uz(rng) + 15);  // clutter above the scene
  IcpTarget target(tgt);
  for (const char* k : {"huber", "cauchy", "tukey", "geman_mcclure"}) {
    IcpConfig cfg;
    cfg.kernel = k;
    cfg.distances = {4, 2, 1, 0.5};
    IcpResult r = icp(src, target, Eigen::Matrix4d::Identity(), cfg, "test");
    Eigen::Matrix4d err = r.transform * truth.inverse();
    EXPECT_LT(rotation_angle_deg(err), 0.05) << k;
    EXPECT_LT((err.block<3, 1>(0, 3).norm()), 0.05) << k;
  }
}

TEST(Icp, NoCorrespondencesIsAnError) {
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 100; ++i) {
    a.emplace_back(i, 0, 0);
    b.emplace_back(i + 1000, 0, 0);
  }
  IcpTarget t(b);
  IcpConfig cfg;
  EXPECT_THROW(icp(a, t, Eigen::Matrix4d::Identity(), cfg, "test"), Error);
}

TEST(GroundStep, ZeroesXyTranslationAtTheBandCentroid) {
  Eigen::Matrix4d T = rigid(0.7, Eigen::Vector3d(1.5, -2.0, 0.4));
  Eigen::Vector3d c(120.0, -40.0, 3.0);
  Eigen::Matrix4d Z = zero_xy_translation(T, c);
  // T acted in a frame centred on c: the centroid moves only vertically, rotation kept.
  Eigen::Vector3d cc = Z.block<3, 3>(0, 0) * c + Z.block<3, 1>(0, 3);
  EXPECT_NEAR(cc.x(), c.x(), 1e-9);
  EXPECT_NEAR(cc.y(), c.y(), 1e-9);
  EXPECT_NEAR(cc.z(), c.z() + 0.4, 1e-9);
  EXPECT_TRUE((Z.block<3, 3>(0, 0).isApprox(T.block<3, 3>(0, 0))));
}

TEST(SeamField, ClosesABowl) {
  std::vector<FieldObservation> obs;
  std::mt19937_64 rng(1);
  std::normal_distribution<double> n(0, 0.01);
  std::uniform_real_distribution<double> u(0, 1);
  for (double x = -40; x <= 40; x += 2)
    for (double y = -30; y <= 30; y += 2) {
      double v = -bowl(x, y, 1.0, 50.0) + n(rng);
      if (u(rng) < 0.03) v += 2.0;  // changed ground: outliers the robust fit must ignore
      obs.push_back({x, y, v, 1.0});
    }
  SeamFieldConfig cfg;
  FieldFitStats st;
  SeamField f = fit_seam_field(obs, Eigen::Vector2d(-40, -30), Eigen::Vector2d(40, 30), cfg, &st);
  double worst = 0;
  for (double x = -38; x <= 38; x += 1.3)
    for (double y = -28; y <= 28; y += 1.3) worst = std::max(worst, std::abs(f.eval(x, y) + bowl(x, y, 1.0, 50.0)));
  EXPECT_LT(worst, 0.03);
  EXPECT_GT(st.outliers, 10u);
  // Shifting the frame keeps values.
  SeamField g = f.shifted(1000, 2000);
  EXPECT_NEAR(g.eval(1010, 2005), f.eval(10, 5), 1e-12);
  EXPECT_THROW(fit_seam_field({}, Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1), cfg), Error);
}

TEST(SeamField, QuadraticTrendCarriesTheBowlWhereThereIsNoGround) {
  // Ground only in one corner third of the footprint (the rest: water under a
  // bridge): the B-spline alone extrapolates the bowl linearly and ends tens of
  // centimetres off in the far corner; with the quadratic trend it follows the bowl.
  std::vector<FieldObservation> obs;
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, 0.01);
  for (double x = -36; x <= 36; x += 2)
    for (double y = -36; y <= 36; y += 2)
      if (x + y < -20) obs.push_back({x, y, -bowl(x, y, 1.0, 50.0) + n(rng), 1.0});
  auto worst = [&](const SeamField& f) {
    double w = 0;
    for (double x = -36; x <= 36; x += 1.5)
      for (double y = -36; y <= 36; y += 1.5) w = std::max(w, std::abs(f.eval(x, y) + bowl(x, y, 1.0, 50.0)));
    return w;
  };
  SeamFieldConfig cfg;
  ASSERT_EQ(cfg.trend, "quadratic");
  const double with_trend = worst(fit_seam_field(obs, Eigen::Vector2d(-36, -36), Eigen::Vector2d(36, 36), cfg));
  cfg.trend = "none";
  const double spline_only = worst(fit_seam_field(obs, Eigen::Vector2d(-36, -36), Eigen::Vector2d(36, 36), cfg));
  EXPECT_LT(with_trend, 0.05);
  EXPECT_GT(spline_only, 0.2);
}

TEST(SeamField, CrossValidationSmoothsNoiseButKeepsARealWarp) {
  // Sparse, noisy ground differences of a pure bowl (the trend carries it all):
  // the field that follows them carries their noise; cross-validation picks the
  // stiffer field. A real warp (a 0.3 m bump, 8 m wide) on dense, exact ground:
  // cross-validation keeps the sharp field that follows it.
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0, 0.05);
  std::uniform_real_distribution<double> u(-40, 40);
  auto bump = [](double x, double y) { return 0.3 * std::exp(-((x - 10) * (x - 10) + (y + 5) * (y + 5)) / (2 * 8.0 * 8.0)); };
  std::vector<FieldObservation> sparse, warp;
  for (int k = 0; k < 150; ++k) {
    const double x = u(rng), y = 0.75 * u(rng);
    sparse.push_back({x, y, -bowl(x, y, 1.0, 50.0) + noise(rng), 1.0});
  }
  for (double x = -40; x <= 40; x += 1.5)
    for (double y = -30; y <= 30; y += 1.5) warp.push_back({x, y, -bowl(x, y, 1.0, 50.0) + bump(x, y), 1.0});
  auto error = [&](const SeamField& f, bool with_bump) {
    double s = 0;
    int n = 0;
    for (double x = -38; x <= 38; x += 1.3)
      for (double y = -28; y <= 28; y += 1.3, ++n) {
        const double e = f.eval(x, y) + bowl(x, y, 1.0, 50.0) - (with_bump ? bump(x, y) : 0.0);
        s += e * e;
      }
    return std::sqrt(s / n);
  };
  const Eigen::Vector2d lo(-40, -30), hi(40, 30);
  SeamFieldConfig cv, fixed;
  fixed.smoothness_select = "fixed";
  ASSERT_EQ(cv.smoothness_select, "cv");
  FieldFitStats st_cv, st_fixed;
  const double noisy_cv = error(fit_seam_field(sparse, lo, hi, cv, &st_cv), false);
  const double noisy_fixed = error(fit_seam_field(sparse, lo, hi, fixed, &st_fixed), false);
  EXPECT_GT(st_cv.smoothness, fixed.smoothness);
  EXPECT_DOUBLE_EQ(st_fixed.smoothness, fixed.smoothness);
  EXPECT_LT(noisy_cv, 0.8 * noisy_fixed) << noisy_cv << " vs " << noisy_fixed;
  FieldFitStats st_warp;
  const double warp_cv = error(fit_seam_field(warp, lo, hi, cv, &st_warp), true);
  EXPECT_DOUBLE_EQ(st_warp.smoothness, cv.smoothness);
  EXPECT_LT(warp_cv, 0.02);
  // The stiffest candidate alone would flatten the bump.
  fixed.smoothness = cv.smoothness * std::pow(10.0, 0.5 * (cv.cv_steps - 1));
  EXPECT_GT(error(fit_seam_field(warp, lo, hi, fixed), true), 1.5 * warp_cv);
}

TEST(Pipeline, RecoversRigidOffsetAndClosesTheSeam) {
  const Eigen::Matrix4d D = rigid(2.0, Eigen::Vector3d(3.0, -2.0, 0.8));
  Pair p = make_pair(D, 0.8);
  FuseConfig cfg = fast_config();
  FusionResult r = fuse(p.uav, p.city, cfg);
  ASSERT_EQ(r.stages.size(), 7u);
  EXPECT_EQ(r.stages[0].name, "before_coarse");
  EXPECT_EQ(r.stages[2].name, "after_global");
  EXPECT_EQ(r.stages[6].name, "after_nonrigid");
  const SeamGapStats& rigid_gap = stage(r, "after_ground").seam;
  const SeamGapStats& field_gap = stage(r, "after_nonrigid").seam;
  ASSERT_TRUE(rigid_gap.valid());
  EXPECT_LT(field_gap.p95, 0.10);
  EXPECT_LT(field_gap.p95, 0.5 * rigid_gap.p95);
  EXPECT_LT(field_gap.p95, r.stages[1].seam.p95);
  EXPECT_EQ(r.quality.verdict, "ok");
  PointCloud uc = corrected_uav(p.uav, r);
  ASSERT_EQ(uc.size(), p.uav.size());
  EXPECT_LT(rmse_vs_truth(p, uc), 0.08);
  // apply() agrees with the corrected cloud (the mesh-vertex path).
  for (size_t i = 0; i < uc.size(); i += 997) {
    Eigen::Vector3d v = r.apply(p.uav.world(i));
    EXPECT_LT((v - uc.world(i)).norm(), 1e-3);
  }
  // Rigid-only, for comparison: the bowl stays.
  FuseConfig rc = cfg;
  rc.field.enabled = false;
  FusionResult rr = fuse(p.uav, p.city, rc);
  EXPECT_EQ(rr.stages.size(), 6u);
  EXPECT_GT(rmse_vs_truth(p, corrected_uav(p.uav, rr)), rmse_vs_truth(p, uc));
}

TEST(Pipeline, FieldTiltBecomesRigidRollAndPitch) {
  // A 0.3 degree roll and a bowl. The field fitted to the ground alone would take
  // the roll's vertical part and leave the roofs 5 cm sideways; moved into the
  // rigid transform (tilt_to_rigid), the rotation undoes the roll.
  Eigen::Matrix4d D = rigid(2.0, Eigen::Vector3d(2.0, 1.0, 0.5));
  D.block<3, 3>(0, 0) = D.block<3, 3>(0, 0) * Eigen::AngleAxisd(0.3 * M_PI / 180, Eigen::Vector3d::UnitX()).toRotationMatrix();
  Pair p = make_pair(D, 0.6);
  FuseConfig cfg = fast_config();
  ASSERT_TRUE(cfg.tilt_to_rigid);
  FusionResult r = fuse(p.uav, p.city, cfg);
  const Eigen::Matrix3d E = r.transform.block<3, 3>(0, 0) * D.block<3, 3>(0, 0);  // identity when undone
  EXPECT_LT(Eigen::AngleAxisd(E).angle() * 180 / M_PI, 0.05);
  EXPECT_LT(rmse_vs_truth(p, corrected_uav(p.uav, r)), 0.05);
  EXPECT_EQ(r.quality.verdict, "ok");
}

TEST(Pipeline, BridgeDeckCarriesTheFieldOverWaterWithoutGround) {
  // Two thirds of the footprint (x > -10) has no ground in either input (water,
  // class 9), crossed by a bridge deck (class 17, |y| < 4). The bowl there is
  // only measurable on the deck; from the ground alone the field extrapolates.
  Pair p = make_pair(rigid(2.0, Eigen::Vector3d(2.0, 1.0, 0.5)), 1.0);
  auto relabel = [](const Eigen::Vector3d& q, uint8_t& c) {
    if (c == 2 && q.x() > -10) c = std::abs(q.y()) < 4 ? 17 : 9;
  };
  for (size_t i = 0; i < p.truth.size(); ++i) relabel(p.truth[i], p.uav.classification[i]);
  for (size_t i = 0; i < p.city.size(); ++i) relabel(p.city.xyz[i].cast<double>(), p.city.classification[i]);
  auto water_rmse = [&](const FuseConfig& cfg) {
    const PointCloud uc = corrected_uav(p.uav, fuse(p.uav, p.city, cfg));
    double s = 0;
    size_t n = 0;
    for (size_t i = 0; i < p.truth.size(); ++i)
      if (p.uav.classification[i] == 9) {
        s += (uc.world(i) - (kWorld + p.truth[i])).squaredNorm();
        ++n;
      }
    return std::sqrt(s / double(std::max<size_t>(1, n)));
  };
  FuseConfig cfg = fast_config();
  ASSERT_EQ(cfg.field_stable_classes, std::vector<int>{17});
  const double with_deck = water_rmse(cfg);
  cfg.field_stable_classes.clear();
  cfg.field.trend = "none";  // ground only, B-spline alone: the code before
  const double ground_only = water_rmse(cfg);
  EXPECT_LT(with_deck, 0.05);
  EXPECT_GT(ground_only, 2.0 * with_deck);
}

TEST(Pipeline, GroundStepHasNoXyTranslation) {
  // A pure vertical offset: the border-ground step may only move things vertically (and tilt).
  Pair p = make_pair(rigid(0.0, Eigen::Vector3d(0, 0, 0.6)), 0.0);
  FuseConfig cfg = fast_config();
  FusionResult r = fuse(p.uav, p.city, cfg);
  const StageRecord& g = stage(r, "after_ground");
  EXPECT_TRUE(g.has_icp);
  EXPECT_EQ(g.icp.transform(0, 3), 0.0);
  EXPECT_EQ(g.icp.transform(1, 3), 0.0);
  Eigen::Vector3d q = kWorld + Eigen::Vector3d(3, 4, 1);
  Eigen::Vector3d moved = r.apply_aligned(q);
  EXPECT_NEAR(moved.z() - q.z(), -0.6, 0.05);
  EXPECT_LT((moved.head<2>() - q.head<2>()).norm(), 0.05);
  EXPECT_LT(g.seam.p95, 0.1);
}

TEST(GlobalSearch, RecoversOffsetsBeyondIcpReach) {
  // 22/-18/8 m and 12 degrees: the ICP stages alone end far off and are told so; with the search, recovered.
  Pair p = make_pair(rigid(12.0, Eigen::Vector3d(22.0, -18.0, 8.0)), 0.5);
  FuseConfig cfg = fast_config();
  FusionResult r = fuse(p.uav, p.city, cfg);
  ASSERT_TRUE(r.has_global);
  EXPECT_NEAR(r.global.yaw_deg, -12.0, 1.0);
  EXPECT_LT(rmse_vs_truth(p, corrected_uav(p.uav, r)), 0.08);
  EXPECT_EQ(r.quality.verdict, "ok");
  EXPECT_LT(r.global.ambiguity, cfg.quality.ambiguity_ok);
  cfg.global.enabled = false;
  try {
    FusionResult w = fuse(p.uav, p.city, cfg);
    EXPECT_GT(rmse_vs_truth(p, corrected_uav(p.uav, w)), 1.0);
    EXPECT_NE(w.quality.verdict, "ok") << "overlap " << w.quality.overlap_ratio << " resid " << w.quality.residual_median
                                       << " seam " << w.quality.seam_p95 << " field " << w.quality.field_max_abs_dz
                                       << " xy " << w.quality.xy_constraint << " rmse " << rmse_vs_truth(p, corrected_uav(p.uav, w));
    EXPECT_FALSE(w.quality.reasons.empty());
  } catch (const Error&) {
    // an ICP that finds no correspondences is an explicit failure too
  }
}

TEST(Quality, VerdictFromThresholds) {
  QualityConfig cfg;
  Quality q;
  q.overlap_ratio = 0.95;
  q.residual_median = 0.03;
  q.seam_valid = true;
  q.seam_p95 = 0.08;
  q.field_max_abs_dz = 0.5;
  q.xy_constraint = 0.3;
  q.has_field = true;
  q.field_support = 3.0;
  q.has_ambiguity = true;
  q.ambiguity = 0.5;
  judge(q, cfg);
  EXPECT_EQ(q.verdict, "ok");
  EXPECT_TRUE(q.reasons.empty());
  q.xy_constraint = 0.01;  // flat: suspect, never failed by itself
  judge(q, cfg);
  EXPECT_EQ(q.verdict, "suspect");
  ASSERT_EQ(q.reasons.size(), 1u);
  EXPECT_NE(q.reasons[0].find("xy_constraint"), std::string::npos);
  q.xy_constraint = 0.3;
  q.field_support = 0.4;  // fewer observations than control points
  judge(q, cfg);
  EXPECT_EQ(q.verdict, "suspect");
  q.field_support = 3.0;
  q.overlap_ratio = 0.1;
  judge(q, cfg);
  EXPECT_EQ(q.verdict, "failed");
  q.overlap_ratio = 0.95;
  q.xy_constraint = 0.3;
  q.field_max_abs_dz = 2.1 * cfg.field_bound;
  judge(q, cfg);
  EXPECT_EQ(q.verdict, "failed");
  q.field_max_abs_dz = 0.5;
  q.seam_valid = false;  // no border ground overlap: nothing says the seam is closed
  judge(q, cfg);
  EXPECT_EQ(q.verdict, "failed");
}

TEST(Merge, NoCityPointInsideTheFootprint) {
  Pair p = make_pair(rigid(1.0, Eigen::Vector3d(1, 1, 0.2)), 0.3);
  FuseConfig cfg = fast_config();
  FusionResult r = fuse(p.uav, p.city, cfg);
  PointCloud uc = corrected_uav(p.uav, r);
  MergeStats st;
  PointCloud fused = merged_cloud(p.city, uc, r, cfg, &st);
  const ExtraDim* sid = fused.find_extra("source_id");
  ASSERT_NE(sid, nullptr);
  ASSERT_EQ(sid->values.size(), fused.size());
  size_t nu = 0, nc = 0;
  for (size_t i = 0; i < fused.size(); ++i) {
    Eigen::Vector3d w = fused.world(i);
    if (sid->values[i] == 0) {
      ++nc;
      EXPECT_FALSE(r.footprint.contains(w.x(), w.y())) << "city point " << i << " inside the footprint";
    } else {
      ++nu;
    }
  }
  EXPECT_EQ(nu, p.uav.size());
  EXPECT_EQ(nc, st.city_kept);
  EXPECT_GT(st.city_removed, 1000u);
  EXPECT_EQ(st.city_kept + st.city_removed, p.city.size());
  // A blend band keeps city points only where the UAV has none nearby.
  cfg.merge.blend_width = 5;
  cfg.merge.blend_radius = 0.3;
  MergeStats sb;
  merged_cloud(p.city, uc, r, cfg, &sb);
  EXPECT_GE(sb.city_kept, st.city_kept);
  EXPECT_EQ(sb.city_kept - st.city_kept, sb.city_kept_in_blend);
}

TEST(BadPairs, NoOverlap) {
  Pair p = make_pair(rigid(0, Eigen::Vector3d(5000, 0, 0)), 0.0);
  try {
    fuse(p.uav, p.city, fast_config(), "uav.las", "city.las");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no overlap"), std::string::npos) << e.what();
  }
}

TEST(BadPairs, CrsPROJCannotRelate) {
  Pair p = make_pair(rigid(0, Eigen::Vector3d(0, 0, 0)), 0.0);
  p.uav.crs = Crs{};
  p.uav.crs.wkt = "LOCAL_CS[\"site grid\",LOCAL_DATUM[\"site\",0],UNIT[\"metre\",1],AXIS[\"X\",EAST],AXIS[\"Y\",NORTH]]";
  try {
    fuse(p.uav, p.city, fast_config(), "uav.las", "city.las");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("cannot relate"), std::string::npos) << e.what();
  }
}

TEST(BadPairs, NoGroundFound) {
  Pair p = make_pair(rigid(0, Eigen::Vector3d(0, 0, 0)), 0.0);
  std::fill(p.uav.classification.begin(), p.uav.classification.end(), uint8_t(1));
  FuseConfig cfg = fast_config();
  cfg.ground.source = "classification";
  try {
    fuse(p.uav, p.city, cfg, "uav.las", "city.las");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no ground found"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("uav.las"), std::string::npos) << e.what();
  }
  p.city.classification.clear();
  std::fill(p.uav.classification.begin(), p.uav.classification.end(), uint8_t(2));
  EXPECT_THROW(fuse(p.uav, p.city, cfg, "uav.las", "city.las"), Error);
}

TEST(Pipeline, GroundFromTheClassicalFilter) {
  // No classification on the UAV and no model ground handed in: source auto falls back to the ground filter.
  Pair p = make_pair(rigid(1.0, Eigen::Vector3d(1.5, -1, 0.4)), 0.5);
  p.uav.classification.clear();
  FuseConfig cfg = fast_config();
  cfg.ground.source = "classification";
  EXPECT_THROW(fuse(p.uav, p.city, cfg), Error);
  cfg.ground.source = "auto";
  FusionResult r = fuse(p.uav, p.city, cfg);
  EXPECT_EQ(r.uav_ground_source, "filter");
  EXPECT_EQ(r.city_ground_source, "classification");
  EXPECT_LT(r.stages.back().seam.p95, 0.10);
  EXPECT_LT(rmse_vs_truth(p, corrected_uav(p.uav, r)), 0.08);
}

TEST(Pipeline, GroundFromTheModelMask) {
  // The model's ground, handed in as a mask, replaces the classes: with the
  // truth's ground as the mask the result is the by-class result.
  Pair p = make_pair(rigid(1.0, Eigen::Vector3d(1.5, -1, 0.4)), 0.5);
  FuseConfig cfg = fast_config();
  cfg.ground.source = "classification";
  const FusionResult by_class = fuse(p.uav, p.city, cfg);
  ModelGround mg;
  for (uint8_t c : p.uav.classification) mg.uav.push_back(c == 2);
  for (uint8_t c : p.city.classification) mg.city.push_back(c == 2);
  cfg.ground.source = "model";
  const FusionResult by_model = fuse(p.uav, p.city, cfg, "uav", "city", mg);
  EXPECT_EQ(by_model.uav_ground_source, "model");
  EXPECT_EQ(by_model.city_ground_source, "model");
  EXPECT_EQ(by_model.uav_ground_points, by_class.uav_ground_points);
  EXPECT_LT((by_model.transform - by_class.transform).cwiseAbs().maxCoeff(), 1e-9);

  // auto: the classes where an input has them, else the model.
  EXPECT_FALSE(needs_model_ground(p.uav, GroundConfig{}));
  PointCloud unclassified = p.uav;
  unclassified.classification.clear();
  EXPECT_TRUE(needs_model_ground(unclassified, GroundConfig{}));
  cfg.ground.source = "auto";
  const FusionResult by_auto = fuse(unclassified, p.city, cfg, "uav", "city", ModelGround{mg.uav, {}});
  EXPECT_EQ(by_auto.uav_ground_source, "model");
  EXPECT_EQ(by_auto.city_ground_source, "classification");
  EXPECT_LT(rmse_vs_truth(p, corrected_uav(unclassified, by_auto)), 0.08);

  // model without a mask, or with one of the wrong size: errors naming the input.
  cfg.ground.source = "model";
  try {
    fuse(p.uav, p.city, cfg, "uav.las", "city.las");
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("uav.las: ground.source: model needs"), std::string::npos) << e.what();
  }
  ModelGround short_mask = mg;
  short_mask.city.pop_back();
  EXPECT_THROW(fuse(p.uav, p.city, cfg, "uav.las", "city.las", short_mask), Error);
}

TEST(Pipeline, UavWithoutCrsUsesOffsets) {
  // The UAV has no CRS and sits 1000 m east in its own frame: georef.uav_offset places it.
  Pair p = make_pair(rigid(0, Eigen::Vector3d(0, 0, 0)), 0.0);
  p.uav.crs = Crs{};
  p.uav.origin += Eigen::Vector3d(1000, 0, 0);
  FuseConfig cfg = fast_config();
  cfg.georef.uav_offset = {-1000, 0, 0};
  FusionResult r = fuse(p.uav, p.city, cfg);
  EXPECT_LT(rmse_vs_truth(p, corrected_uav(p.uav, r)), 0.05);
  cfg.georef.uav_offset = {0, 0, 0};
  EXPECT_THROW(fuse(p.uav, p.city, cfg), Error);  // 1 km away: no overlap
}

TEST(Cli, FusesFilesAndReportsEveryStage) {
  test::TempDir dir;
  Pair p = make_pair(rigid(1.5, Eigen::Vector3d(2, -1, 0.5)), 0.5);
  write_cloud(p.uav, dir.file("uav.las"));
  write_cloud(p.city, dir.file("city.las"));
  test::RunResult r = test::run_binary(
      "terraseg-fuse", {"--quiet", "--uav", dir.file("uav.las"), "--city", dir.file("city.las"), "--output",
                        dir.file("fused.las"), "--uav-out", dir.file("uav_out.las"), "--report", dir.file("r.json"),
                        "--set", "voxel=0.8"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  PointCloud fused = read_cloud(dir.file("fused.las"));
  ASSERT_NE(fused.find_extra("source_id"), nullptr);
  PointCloud uo = read_cloud(dir.file("uav_out.las"));
  ASSERT_EQ(uo.size(), p.uav.size());
  EXPECT_LT(rmse_vs_truth(p, uo), 0.08);
  EXPECT_EQ(uo.crs.epsg, 32631);
  std::ifstream is(dir.file("r.json"));
  std::string js((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
  for (const char* k : {"before_coarse", "after_global", "after_icp_full", "after_icp_crop", "after_ground", "after_nonrigid",
                        "\"p95\"", "\"fitness\"", "\"rmse\"", "final_transform", "\"verdict\": \"ok\"", "\"overlap_ratio\"",
                        "\"residual_median\"", "\"field_max_abs_dz\"", "\"global_search\""})
    EXPECT_NE(js.find(k), std::string::npos) << k;

  // The report carries everything needed to apply the fusion to other geometry (mesh vertices).
  FusionResult back = read_fusion_result(dir.file("r.json"));
  for (size_t i = 0; i < uo.size(); i += 1009) {
    Eigen::Vector3d v = back.apply(p.uav.world(i));
    EXPECT_LT((v - uo.world(i)).norm(), 2e-3);
  }
  EXPECT_FALSE(back.footprint.empty());
  EXPECT_THROW(read_fusion_result(dir.file("uav.las")), Error);

  // A bad pair: one-line error naming the file, non-zero exit, no output.
  PointCloud far = p.uav;
  far.origin += Eigen::Vector3d(20000, 0, 0);
  write_cloud(far, dir.file("far.las"));
  test::RunResult b = test::run_binary("terraseg-fuse", {"--uav", dir.file("far.las"), "--city", dir.file("city.las"),
                                                          "--output", dir.file("bad.las"), "--quiet"});
  EXPECT_NE(b.exit_code, 0);
  EXPECT_NE(b.err.find("no overlap"), std::string::npos) << b.err;
  EXPECT_NE(b.err.find("far.las"), std::string::npos) << b.err;
  EXPECT_FALSE(std::ifstream(dir.file("bad.las")).good());
  // --strict: a verdict other than ok exits non-zero, says why, writes the report and no cloud.
  test::RunResult st = test::run_binary(
      "terraseg-fuse", {"--quiet", "--strict", "--uav", dir.file("uav.las"), "--city", dir.file("city.las"), "--output",
                        dir.file("strict.las"), "--report", dir.file("strict.json"), "--set", "voxel=0.8", "--set",
                        "quality.seam_p95_ok=0.0001"});
  EXPECT_NE(st.exit_code, 0);
  EXPECT_NE(st.err.find("verdict suspect"), std::string::npos) << st.err;
  EXPECT_NE(st.err.find("seam_p95"), std::string::npos) << st.err;
  EXPECT_FALSE(std::ifstream(dir.file("strict.las")).good());
  std::ifstream sj(dir.file("strict.json"));
  std::string sjs((std::istreambuf_iterator<char>(sj)), std::istreambuf_iterator<char>());
  EXPECT_NE(sjs.find("\"verdict\": \"suspect\""), std::string::npos);
  test::RunResult h = test::run_binary("terraseg-fuse", {"--help-config"});
  EXPECT_EQ(h.exit_code, 0);
  EXPECT_NE(h.out.find("band_width"), std::string::npos);
}

TEST(Cli, UnclassifiedUavGetsItsGroundFromTheModel) {
  // ground.source auto (the default): the UAV file has no classes, so
  // terraseg-fuse runs G of the checkpoint on it; the city keeps its classes.
  test::TempDir dir;
  Pair p = make_pair(rigid(1.5, Eigen::Vector3d(2, -1, 0.5)), 0.5);
  p.uav.classification.clear();
  write_cloud(p.uav, dir.file("uav.las"));
  write_cloud(p.city, dir.file("city.las"));
  const std::string ckpt = test::source_dir() + "/models/default";
  test::RunResult r = test::run_binary(
      "terraseg-fuse", {"--quiet", "--uav", dir.file("uav.las"), "--city", dir.file("city.las"), "--output",
                        dir.file("fused.las"), "--uav-out", dir.file("uav_out.las"), "--report", dir.file("r.json"),
                        "--checkpoint", ckpt, "--set", "voxel=0.8"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream is(dir.file("r.json"));
  std::string js((std::istreambuf_iterator<char>(is)), std::istreambuf_iterator<char>());
  EXPECT_NE(js.find("\"uav_ground_source\": \"model\""), std::string::npos) << js.substr(0, 600);
  EXPECT_NE(js.find("\"city_ground_source\": \"classification\""), std::string::npos);
  EXPECT_LT(rmse_vs_truth(p, read_cloud(dir.file("uav_out.las"))), 0.08);
  // A checkpoint that is not one: one line naming it, no output.
  test::RunResult b = test::run_binary(
      "terraseg-fuse", {"--quiet", "--uav", dir.file("uav.las"), "--city", dir.file("city.las"), "--output",
                        dir.file("bad.las"), "--checkpoint", dir.file("nowhere"), "--set", "voxel=0.8"});
  EXPECT_NE(b.exit_code, 0);
  EXPECT_NE(b.err.find("nowhere"), std::string::npos) << b.err;
  EXPECT_NE(b.err.find("no model.yaml"), std::string::npos) << b.err;
  EXPECT_FALSE(std::ifstream(dir.file("bad.las")).good());
}

TEST(RealData, MontpellierBowlAndOffsetAreRecovered) {
  TERRASEG_REQUIRE_REAL_DATA();
  // The benchmark setup in memory: 6 tiles, 70 x 50 m UAV crop (2 cm noise, bowl 1 m,
  // yaw 3 deg, offset 5/5/1 m), city thinned to 1 pt/m2 with 5 cm noise.
  PointCloud all;
  for (const char* t : {"77050_627755", "77050_627760", "77055_627755", "77055_627760", "77060_627755", "77060_627760"}) {
    PointCloud c = read_cloud(test::real_file(std::string("montpellier/") + t + ".las"));
    if (all.empty())
      all = std::move(c);
    else
      all.append(c);
  }
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n2(0, 0.02), n5(0, 0.05);
  std::uniform_real_distribution<double> u(0, 1);
  const Eigen::Vector3d c(770575, 6277550, 0);
  const double R = std::hypot(35.0, 25.0);
  const Eigen::Matrix4d D = rigid(3.0, Eigen::Vector3d(5, 5, 1));
  std::vector<size_t> uidx, cidx;
  for (size_t i = 0; i < all.size(); ++i) {
    Eigen::Vector3d w = all.world(i);
    if (std::abs(w.x() - c.x()) <= 35 && std::abs(w.y() - c.y()) <= 25) uidx.push_back(i);
    if (u(rng) < 1.0 / 27.0) cidx.push_back(i);  // ~27 pts/m2 -> ~1 pt/m2
  }
  PointCloud uav = all.subset(uidx), city = all.subset(cidx);
  uav.las.valid = city.las.valid = false;
  std::vector<Eigen::Vector3d> truth(uav.size());
  for (size_t i = 0; i < uav.size(); ++i) {
    Eigen::Vector3d w = uav.world(i) + Eigen::Vector3d(n2(rng), n2(rng), n2(rng));
    truth[i] = w;
    Eigen::Vector3d l = w - c;
    l.z() += bowl(l.x(), l.y(), 1.0, R);
    l = D.block<3, 3>(0, 0) * l + D.block<3, 1>(0, 3);
    uav.xyz[i] = (l + c - uav.origin).cast<float>();
  }
  for (auto& p : city.xyz) p += Eigen::Vector3f(float(n5(rng)), float(n5(rng)), float(n5(rng)));
  FusionResult r = fuse(uav, city, FuseConfig());
  PointCloud uc = corrected_uav(uav, r);
  double s = 0;
  for (size_t i = 0; i < uc.size(); ++i) s += (uc.world(i) - truth[i]).squaredNorm();
  EXPECT_LT(std::sqrt(s / double(uc.size())), 0.10);
  EXPECT_LT(r.stages.back().seam.p95, 0.10);
  EXPECT_GT(stage(r, "after_ground").seam.p95, 0.2);  // the rigid pipeline leaves the bowl's seam open
  EXPECT_EQ(r.quality.verdict, "ok");
}

TEST(RealData, TorontoAmbiguousSearchIsNeverOk) {
  TERRASEG_REQUIRE_REAL_DATA();
  // The Toronto control of fusion_bench.sh: a 250 x 250 m crop of the 2023
  // capture, undistorted, against the 2015 capture of the same flat park. The
  // global search has no distinct peak there and picks a pose ~30 m off.
  PointCloud y2023 = read_cloud(test::real_file("toronto/ttp_2023.las"));
  PointCloud city = read_cloud(test::real_file("toronto/ttp_2015.las"));
  std::vector<size_t> idx;
  for (size_t i = 0; i < y2023.size(); ++i) {
    const Eigen::Vector3d w = y2023.world(i);
    if (std::abs(w.x() - 634250) <= 125 && std::abs(w.y() - 4831665) <= 125) idx.push_back(i);
  }
  PointCloud uav = y2023.subset(idx);
  auto xy_error = [&](const FusionResult& r) {
    const PointCloud uc = corrected_uav(uav, r);
    double s = 0;
    for (size_t i = 0; i < uc.size(); ++i) s += (uc.world(i) - uav.world(i)).head<2>().squaredNorm();
    return std::sqrt(s / double(uc.size()));
  };
  FuseConfig cfg;
  cfg.ambiguous_retry = false;  // the search's pose alone: wrong, and told
  FusionResult searched = fuse(uav, city, cfg);
  ASSERT_TRUE(searched.has_global);
  EXPECT_GT(searched.global.ambiguity, cfg.quality.ambiguity_ok);
  EXPECT_GT(xy_error(searched), 10.0);
  EXPECT_NE(searched.quality.verdict, "ok");
  cfg.ambiguous_retry = true;  // default: the georeferenced start fits better and is kept, still not ok
  FusionResult kept = fuse(uav, city, cfg);
  EXPECT_EQ(kept.start, "georeference (global search ambiguous)");
  EXPECT_LT(xy_error(kept), 2.0);  // the two epochs themselves disagree by about a metre
  EXPECT_NE(kept.quality.verdict, "ok");
  bool ambiguity_reason = false;
  for (const auto& why : kept.quality.reasons) ambiguity_reason |= why.find("global_ambiguity") != std::string::npos;
  EXPECT_TRUE(ambiguity_reason);
}

TEST(Pipeline, ReprojectsUavFromAnotherCrs) {
  // City in Lambert-93; the same UAV capture delivered in UTM 31N: PROJ brings it back.
  Pair p = make_pair(rigid(0.5, Eigen::Vector3d(0.5, -0.3, 0.2)), 0.3);
  const Eigen::Vector3d l93(770500.0, 6277500.0, 50.0);
  p.city.origin = l93;
  p.city.crs = crs_from_definition("EPSG:2154", "test");
  std::vector<Eigen::Vector3d> w(p.uav.size());
  for (size_t i = 0; i < w.size(); ++i) w[i] = l93 + p.uav.xyz[i].cast<double>();
  Georef to_utm("EPSG:2154", "EPSG:32631", "test");
  to_utm.transform(w);
  p.uav.origin = w[0];
  for (size_t i = 0; i < w.size(); ++i) p.uav.xyz[i] = (w[i] - p.uav.origin).cast<float>();
  p.uav.crs = crs_from_definition("EPSG:32631", "test");
  FusionResult r = fuse(p.uav, p.city, fast_config());
  EXPECT_FALSE(r.georef->identity());
  // Before coarse alignment the UTM coordinates are ~ 200 km away from the Lambert-93 city: no seam cells.
  EXPECT_FALSE(r.stages[0].seam.valid());
  EXPECT_TRUE(r.stages[1].seam.valid());
  PointCloud uc = corrected_uav(p.uav, r);
  EXPECT_EQ(uc.crs.epsg, 2154);
  double s = 0;
  for (size_t i = 0; i < p.truth.size(); ++i) s += (uc.world(i) - (l93 + p.truth[i])).squaredNorm();
  EXPECT_LT(std::sqrt(s / double(p.truth.size())), 0.08);
}

// ---------------------------------------------------------------- vertical datums (issue 18, Deliver 1)
namespace {

// UTM 31N with heights above the WGS 84 ellipsoid, as a UAV file says it (GeoTIFF
// ProjectedCSType 32631 + VerticalCSType 5030, or a 3D WKT).
Crs utm31_ellipsoidal() {
  Crs c = crs_from_definition("EPSG:32631", "test");
  c.ellipsoidal_heights = true;
  c.vertical_name = "ellipsoidal height";
  return c;
}

// The pair with the city in EGM96 heights and the UAV in ellipsoidal heights:
// each UAV point lifted by the geoid undulation PROJ gives there (h = H + N).
Pair ellipsoidal_pair(const Eigen::Matrix4d& D) {
  Pair p = make_pair(D, 0.3);
  p.city.crs = crs_from_definition("EPSG:32631+5773", "test");
  p.uav.crs = utm31_ellipsoidal();
  Georef to_ellipsoid("EPSG:32631+5773", crs_definition_3d(p.uav.crs), "test");
  std::vector<Eigen::Vector3d> w(p.uav.size());
  for (size_t i = 0; i < w.size(); ++i) w[i] = p.uav.world(i);
  to_ellipsoid.transform(w);
  for (size_t i = 0; i < w.size(); ++i) p.uav.xyz[i] = (w[i] - p.uav.origin).cast<float>();
  return p;
}

// A PROJ data folder with proj.db only (the grids hidden); "" when proj.db is not found.
std::string proj_db_only(const test::TempDir& t) {
  for (const char* dir : {"/usr/share/proj", "/usr/local/share/proj"}) {
    std::ifstream in(std::string(dir) + "/proj.db", std::ios::binary);
    if (!in) continue;
    std::ofstream out(t.file("proj.db"), std::ios::binary);
    out << in.rdbuf();
    return t.path();
  }
  return "";
}

}  // namespace

TEST(Georef, EllipsoidalHeightsToEgm96WithTheGeoidGrid) {
  const GeorefPlan plan = plan_georef(utm31_ellipsoidal(), crs_from_definition("EPSG:32631+5773", "test"));
  ASSERT_TRUE(plan.vertical) << plan.note;
  Georef g(plan.from, plan.to, "test");
  ASSERT_TRUE(g.vertical());
  // Near Montpellier (43.6 N, 3.9 E) the EGM96 geoid lies ~50 m above the WGS 84 ellipsoid.
  const Eigen::Vector3d p = g.transform(Eigen::Vector3d(574000, 4830000, 100));
  EXPECT_NEAR(p.x(), 574000, 1e-3);
  EXPECT_GT(100 - p.z(), 45.0);
  EXPECT_LT(100 - p.z(), 55.0);
  // Same vertical datum, or one side without one: heights unchanged (2D).
  EXPECT_FALSE(plan_georef(crs_from_definition("EPSG:32631", "test"), crs_from_definition("EPSG:32631+5773", "test")).vertical);
  EXPECT_FALSE(plan_georef(crs_from_definition("EPSG:2154+5773", "test"), crs_from_definition("EPSG:32631+5773", "test")).vertical);
}

TEST(Pipeline, UavEllipsoidalHeightsOntoEgm96City) {
  const Eigen::Matrix4d D = rigid(0.5, Eigen::Vector3d(0.6, -0.4, 0.3));
  Pair same = make_pair(D, 0.3);
  same.city.crs = crs_from_definition("EPSG:32631+5773", "test");
  same.uav.crs = same.city.crs;
  FusionResult r0 = fuse(same.uav, same.city, fast_config());
  EXPECT_FALSE(r0.vertical.applied) << r0.vertical.note;

  Pair p = ellipsoidal_pair(D);
  FusionResult r = fuse(p.uav, p.city, fast_config());
  ASSERT_TRUE(r.vertical.applied) << r.vertical.note;
  EXPECT_LT(r.vertical.mean, -40.0);  // the geoid undulation at 45 N 3 E, taken off the UAV heights
  EXPECT_GT(r.vertical.mean, -60.0);
  PointCloud uc = corrected_uav(p.uav, r);
  EXPECT_EQ(uc.crs.vertical_epsg, 5773);
  EXPECT_LT(rmse_vs_truth(p, uc), 0.08);
  // The seam closes as in the same-datum case.
  const double s0 = r0.stages.back().seam.p95, s1 = r.stages.back().seam.p95;
  EXPECT_LT(s1, 0.10);
  EXPECT_LT(std::abs(s1 - s0), 0.02) << "same datum " << s0 << ", ellipsoidal -> EGM96 " << s1;
  std::printf("seam p95: same datum %.4f m, ellipsoidal -> EGM96 %.4f m; shift mean %.3f m (%.3f .. %.3f); RMSE %.4f m\n", s0,
              s1, r.vertical.mean, r.vertical.min, r.vertical.max, rmse_vs_truth(p, uc));
  const Json rep = report_document(r, ReportExtras());
  EXPECT_TRUE(rep.at("vertical_datum").at("applied").get<bool>());
  EXPECT_NEAR(rep.at("vertical_datum").at("shift_mean").get<double>(), r.vertical.mean, 1e-9);
  EXPECT_EQ(rep.at("target_crs").at("vertical").at("epsg").get<int>(), 5773);
}

TEST(BadPairs, MissingGeoidGridIsNamed) {
  test::TempDir t;
  const std::string dir = proj_db_only(t);
  if (dir.empty()) GTEST_SKIP() << "proj.db not found";
  Pair p = ellipsoidal_pair(rigid(0.5, Eigen::Vector3d(0.6, -0.4, 0.3)));
  // In a child process: PROJ keeps its search paths once it has read PROJ_DATA.
  EXPECT_EXIT(
      {
        setenv("PROJ_DATA", dir.c_str(), 1);
        try {
          fuse(p.uav, p.city, fast_config(), "uav.las", "city.las");
        } catch (const Error& e) {
          std::fprintf(stderr, "%s\n", e.what());
          std::exit(3);
        }
        std::exit(0);
      },
      ::testing::ExitedWithCode(3), "uav.las -> target CRS: the height grid 'us_nga_egm96_15.tif' needed for [^\n]* is not installed");
}

TEST(BadPairs, GeographicTargetIsRefused) {
  Pair p = make_pair(rigid(0.5, Eigen::Vector3d(0.6, -0.4, 0.3)), 0.3);
  FuseConfig c = fast_config();
  c.georef.target_crs = "EPSG:4326";
  try {
    fuse(p.uav, p.city, c, "uav.las", "city.las");
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("geographic (degrees)"), std::string::npos) << e.what();
  }
}
