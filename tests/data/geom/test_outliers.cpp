// Tests of statistical and radius outlier removal (data/outliers.hpp).
#include <gtest/gtest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "data/geom/crop.hpp"
#include "data/geom/outliers.hpp"
#include "data/test_io_util.hpp"
#include "test_support.hpp"

using namespace terraseg;
using terraseg::test::error_of;

namespace {

PointCloud cloud_of(const std::vector<Eigen::Vector3f>& pts) {
  PointCloud c;
  c.origin = {382000.0, 6565000.0, 100.0};
  c.xyz = pts;
  c.classification.assign(pts.size(), 2);
  return c;
}

// A noisy 1 m grid plane 40 x 40 plus scattered points.
PointCloud plane_with_noise(uint32_t seed, size_t n_noise, std::vector<size_t>* noise_idx = nullptr) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> jitter(0.f, 0.02f);
  std::uniform_real_distribution<float> u(0.f, 40.f), h(5.f, 30.f);
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < 40; ++i)
    for (int j = 0; j < 40; ++j) p.emplace_back(i + jitter(rng), j + jitter(rng), jitter(rng));
  for (size_t k = 0; k < n_noise; ++k) {
    if (noise_idx) noise_idx->push_back(p.size());
    p.emplace_back(u(rng), u(rng), h(rng));
  }
  return cloud_of(p);
}

// O(n^2) reference of the statistical rule, in double precision.
std::vector<uint8_t> brute_statistical(const PointCloud& c, int k, double ratio, double* mu_out = nullptr,
                                       double* sigma_out = nullptr) {
  const size_t n = c.size();
  std::vector<double> md(n);
  std::vector<double> d;
  for (size_t i = 0; i < n; ++i) {
    d.clear();
    for (size_t j = 0; j < n; ++j)
      if (j != i) d.push_back((c.xyz[i] - c.xyz[j]).cast<double>().norm());
    std::partial_sort(d.begin(), d.begin() + k, d.end());
    double s = 0;
    for (int q = 0; q < k; ++q) s += d[static_cast<size_t>(q)];
    md[i] = s / k;
  }
  double mu = 0, s2 = 0;
  for (double v : md) mu += v;
  mu /= static_cast<double>(n);
  for (double v : md) s2 += (v - mu) * (v - mu);
  double sigma = std::sqrt(s2 / static_cast<double>(n));
  if (mu_out) *mu_out = mu;
  if (sigma_out) *sigma_out = sigma;
  std::vector<uint8_t> out(n);
  for (size_t i = 0; i < n; ++i) out[i] = md[i] > mu + ratio * sigma;
  return out;
}

std::vector<uint8_t> brute_radius(const PointCloud& c, double r, int min_nb) {
  std::vector<uint8_t> out(c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    int cnt = 0;
    for (size_t j = 0; j < c.size(); ++j)
      if (j != i && (c.xyz[i] - c.xyz[j]).norm() <= static_cast<float>(r)) ++cnt;
    out[i] = cnt < min_nb;
  }
  return out;
}

size_t count(const std::vector<uint8_t>& m) { return static_cast<size_t>(std::count(m.begin(), m.end(), 1)); }

}  // namespace

TEST(Outliers, StatisticalFindsTheScatteredPoints) {
  std::vector<size_t> noise;
  PointCloud c = plane_with_noise(1, 12, &noise);
  StatisticalOutlierConfig cfg;  // k 8, 2 sigma
  OutlierStats st;
  auto m = statistical_outliers(c, cfg, &st);
  for (size_t i : noise) EXPECT_EQ(m[i], 1) << "noise point " << i << " kept";
  EXPECT_EQ(count(m), noise.size());
  EXPECT_EQ(st.statistical_removed, noise.size());
  EXPECT_GT(st.threshold, st.mean_distance);
  PointCloud kept = remove_outliers(c, OutlierConfig(), nullptr);
  EXPECT_EQ(kept.size(), 1600u);
  for (const auto& p : kept.xyz) EXPECT_LT(std::abs(p.z()), 0.2f);
}

TEST(Outliers, StatisticalMatchesBruteForce) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(0.f, 30.f);
  std::exponential_distribution<float> e(0.5f);
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < 1500; ++i) p.emplace_back(u(rng), u(rng), e(rng));  // uneven density
  PointCloud c = cloud_of(p);
  for (int k : {1, 4, 10})
    for (double ratio : {0.5, 1.0, 2.0}) {
      StatisticalOutlierConfig cfg;
      cfg.k = k;
      cfg.std_ratio = ratio;
      OutlierStats st;
      auto got = statistical_outliers(c, cfg, &st);
      double mu, sigma;
      auto ref = brute_statistical(c, k, ratio, &mu, &sigma);
      EXPECT_NEAR(st.mean_distance, mu, 1e-5 * mu);
      EXPECT_NEAR(st.sigma_distance, sigma, 1e-4 * sigma + 1e-7);
      // Float vs double distances: allow a disagreement only right at the threshold.
      size_t diff = 0;
      for (size_t i = 0; i < got.size(); ++i) diff += got[i] != ref[i];
      EXPECT_LE(diff, 1u) << "k " << k << " ratio " << ratio;
      EXPECT_GT(count(ref), 0u);
    }
}

TEST(Outliers, RadiusMatchesBruteForce) {
  std::mt19937 rng(9);
  std::uniform_real_distribution<float> u(0.f, 20.f), z(0.f, 3.f);
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < 1200; ++i) p.emplace_back(u(rng), u(rng), z(rng));
  PointCloud c = cloud_of(p);
  for (double r : {0.5, 1.0, 2.0})
    for (int mn : {1, 3, 8}) {
      RadiusOutlierConfig cfg;
      cfg.enabled = true;
      cfg.radius = r;
      cfg.min_neighbors = mn;
      EXPECT_EQ(radius_outliers(c, cfg), brute_radius(c, r, mn)) << r << " " << mn;
    }
}

TEST(Outliers, DuplicatesAndTheSelf) {
  // Two points stacked at each of a few places, one lone point far away.
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < 10; ++i) {
    p.emplace_back(float(i), 0.f, 0.f);
    p.emplace_back(float(i), 0.f, 0.f);
  }
  p.emplace_back(100.f, 0.f, 0.f);
  PointCloud c = cloud_of(p);
  RadiusOutlierConfig rc;
  rc.enabled = true;
  rc.radius = 0.1;
  rc.min_neighbors = 1;
  auto m = radius_outliers(c, rc);  // each duplicate has exactly one other point at distance 0
  for (size_t i = 0; i < 20; ++i) EXPECT_EQ(m[i], 0);
  EXPECT_EQ(m[20], 1);
  StatisticalOutlierConfig sc;
  sc.k = 1;
  OutlierStats st;
  auto s = statistical_outliers(c, sc, &st);
  EXPECT_EQ(count(s), 1u);
  EXPECT_EQ(s[20], 1);
  // Mean 1-NN distance: 0 for the 20 duplicates, 91 for the lone point.
  EXPECT_NEAR(st.mean_distance, 91.0 / 21.0, 1e-9);
  // Fewer points than k: nothing is scored as an outlier.
  sc.k = 50;
  EXPECT_EQ(count(statistical_outliers(c, sc)), 0u);
}

TEST(Outliers, SameResultWithOneOrTwoThreads) {
  PointCloud c = plane_with_noise(3, 40);
  OutlierConfig cfg;
  cfg.radius.enabled = true;
  cfg.radius.radius = 1.5;
  cfg.radius.min_neighbors = 4;
  int before = omp_get_max_threads();
  omp_set_num_threads(1);
  OutlierStats s1, s2;
  auto a = find_outliers(c, cfg, &s1);
  omp_set_num_threads(2);
  auto b = find_outliers(c, cfg, &s2);
  omp_set_num_threads(before);
  EXPECT_EQ(a, b);
  EXPECT_EQ(s1.mean_distance, s2.mean_distance);
  EXPECT_EQ(s1.removed, s2.removed);
  EXPECT_EQ(s1.removed, count(a));
  EXPECT_GE(s1.removed, std::max(s1.statistical_removed, s1.radius_removed));
}

TEST(Outliers, ThresholdsAreMetresInFeetFiles) {
  // Points 2 ft (0.6096 m) apart on a line: with a 1 m radius every interior
  // point has 2 neighbours when measured in metres (it would have none if
  // the radius were taken as 1 ft).
  std::vector<Eigen::Vector3f> p;
  for (int i = 0; i < 30; ++i) p.emplace_back(2.f * i, 0.f, 0.f);
  PointCloud c = cloud_of(p);
  c.crs.horizontal_units = LinearUnit::foot_international;
  c.crs.vertical_units = LinearUnit::foot_international;
  RadiusOutlierConfig rc;
  rc.enabled = true;
  rc.radius = 1.0;
  rc.min_neighbors = 2;
  auto m = radius_outliers(c, rc);
  EXPECT_EQ(m[0], 1);  // end points have one neighbour
  EXPECT_EQ(m[29], 1);
  for (size_t i = 1; i < 29; ++i) EXPECT_EQ(m[i], 0) << i;
  c.crs.horizontal_units = LinearUnit::metre;
  c.crs.vertical_units = LinearUnit::metre;
  EXPECT_EQ(count(radius_outliers(c, rc)), 30u);
}

TEST(Outliers, ConfigChecks) {
  auto load = [](const std::string& yaml) {
    OutlierConfig c;
    config::apply(c, YAML::Load(yaml), "o.yaml");
    return c;
  };
  EXPECT_NE(error_of([&] { load("statistical: {std_ratio: -1}"); }).find("statistical.std_ratio"),
            std::string::npos);
  EXPECT_NE(error_of([&] { load("radius: {min_neighbors: 0}"); }).find("radius.min_neighbors"), std::string::npos);
  EXPECT_NE(error_of([&] { load("radius: {radius: abc}"); }).find("a number"), std::string::npos);
  EXPECT_NE(error_of([&] { load("sigma: 2"); }).find("sigma"), std::string::npos);
  // Direct calls validate too.
  RadiusOutlierConfig bad;
  bad.radius = 0;
  PointCloud c = plane_with_noise(1, 0);
  EXPECT_NE(error_of([&] { radius_outliers(c, bad); }).find("radius"), std::string::npos);
}

TEST(OutliersReal, MontpellierTileLosesFewPoints) {
  TERRASEG_REQUIRE_REAL_DATA();
  PointCloud c = read_cloud(terraseg::test::real_file("montpellier/77050_627755.las"));
  OutlierStats st;
  PointCloud kept = remove_outliers(c, OutlierConfig(), &st);
  EXPECT_EQ(kept.size() + st.removed, c.size());
  // A clean airborne tile: a few percent at most are flagged at 2 sigma.
  EXPECT_GT(st.removed, 0u);
  EXPECT_LT(st.removed, c.size() / 10);
  EXPECT_GT(st.mean_distance, 0.05);  // ~30 pts/m2: tens of centimetres
  EXPECT_LT(st.mean_distance, 2.0);
}
