// Outlier removal for the "clean" step (terraseg-crop --remove-outliers).
//
// Statistical outlier removal (the classic PCL StatisticalOutlierRemoval rule):
//   for every point p, d(p) = mean 3D distance to its k nearest other points;
//   mu, sigma = mean and (population) standard deviation of d over all points;
//   p is an outlier when d(p) > mu + std_ratio * sigma.
// Radius outlier removal:
//   p is an outlier when fewer than min_neighbors other points lie within
//   `radius` (3D, inclusive).
//
// Distances are in metres (data/neighbors.hpp metric_points), so feet-based
// files use the same thresholds. Neighbour search is data/neighbors.hpp
// (KD-tree for kNN, voxel hash for radius counts). Duplicated points count as
// neighbours at distance 0; the point itself never does. Results do not depend
// on the thread count (every per-point value is computed independently; the
// mean/sigma reduction is sequential in point order).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct StatisticalOutlierConfig {
  bool enabled = true;
  int k = 8;
  double std_ratio = 2.0;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "run statistical outlier removal");
    v("k", k, "number of nearest neighbours whose mean distance is scored", config::in_range<int>(1, 1000));
    v("std_ratio", std_ratio, "outlier when mean distance > mean + std_ratio * sigma (over all points)",
      config::positive<double>());
  }
};

struct RadiusOutlierConfig {
  bool enabled = false;
  double radius = 1.0;
  int min_neighbors = 2;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "run radius outlier removal");
    v("radius", radius, "search radius in metres (3D)", config::positive<double>());
    v("min_neighbors", min_neighbors, "outlier when fewer other points than this lie within radius",
      config::in_range<int>(1, 1000000));
  }
};

struct OutlierConfig {
  StatisticalOutlierConfig statistical;
  RadiusOutlierConfig radius;
  template <class V>
  void visit(V& v) {
    v.section("statistical", statistical, "statistical outlier removal (mean kNN distance)");
    v.section("radius", radius, "radius outlier removal (too few neighbours)");
  }
};

struct OutlierStats {
  size_t input = 0;
  size_t statistical_removed = 0;  // flagged by the statistical rule
  size_t radius_removed = 0;       // flagged by the radius rule (a point may be flagged by both)
  size_t removed = 0;              // flagged by either
  double mean_distance = 0, sigma_distance = 0, threshold = 0;  // statistical rule, metres
};

// 1 = outlier by the statistical rule. Clouds with <= k points: no outlier.
std::vector<uint8_t> statistical_outliers(const PointCloud& cloud, const StatisticalOutlierConfig& cfg,
                                          OutlierStats* stats = nullptr);
// 1 = outlier by the radius rule.
std::vector<uint8_t> radius_outliers(const PointCloud& cloud, const RadiusOutlierConfig& cfg);
// Both enabled rules; 1 = outlier by any.
std::vector<uint8_t> find_outliers(const PointCloud& cloud, const OutlierConfig& cfg, OutlierStats* stats = nullptr);
// The cloud without its outliers (all columns kept, order kept).
PointCloud remove_outliers(const PointCloud& cloud, const OutlierConfig& cfg, OutlierStats* stats = nullptr);

}  // namespace terraseg
