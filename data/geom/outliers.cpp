#include "data/geom/outliers.hpp"

#include <cmath>

#include "data/core/error.hpp"
#include "data/geom/neighbors.hpp"

namespace terraseg {

std::vector<uint8_t> statistical_outliers(const PointCloud& cloud, const StatisticalOutlierConfig& cfg,
                                          OutlierStats* stats) {
  const size_t n = cloud.size();
  std::vector<uint8_t> out(n, 0);
  if (cfg.k < 1) throw Error("outliers", "statistical.k must be >= 1");
  if (!(cfg.std_ratio > 0)) throw Error("outliers", "statistical.std_ratio must be > 0");
  const size_t k = static_cast<size_t>(cfg.k);
  if (n <= k) return out;
  std::vector<Eigen::Vector3f> pts = metric_points(cloud);
  NeighborSearch search(pts, false, SearchBackend::kdtree);
  std::vector<double> mean_d(n, 0.0);
#pragma omp parallel
  {
    std::vector<uint32_t> idx;
    std::vector<float> d2;
#pragma omp for schedule(dynamic, 4096)
    for (long long ii = 0; ii < static_cast<long long>(n); ++ii) {
      const size_t i = static_cast<size_t>(ii);
      search.knn(pts[i], k + 1, idx, &d2);
      // Drop the point itself; when a duplicate displaced it from the list
      // (equal distance 0), drop one zero instead: same multiset either way.
      size_t skip = idx.size();
      for (size_t j = 0; j < idx.size(); ++j)
        if (idx[j] == i) {
          skip = j;
          break;
        }
      if (skip == idx.size()) skip = 0;  // sorted: entry 0 is a distance-0 duplicate of i
      double s = 0;
      size_t m = 0;
      for (size_t j = 0; j < idx.size() && m < k; ++j) {
        if (j == skip) continue;
        s += std::sqrt(static_cast<double>(d2[j]));
        ++m;
      }
      mean_d[i] = m ? s / static_cast<double>(m) : 0.0;
    }
  }
  double sum = 0, sum2 = 0;
  for (double d : mean_d) sum += d;
  const double mu = sum / static_cast<double>(n);
  for (double d : mean_d) sum2 += (d - mu) * (d - mu);
  const double sigma = std::sqrt(sum2 / static_cast<double>(n));
  const double thr = mu + cfg.std_ratio * sigma;
  size_t removed = 0;
  for (size_t i = 0; i < n; ++i)
    if (mean_d[i] > thr) {
      out[i] = 1;
      ++removed;
    }
  if (stats) {
    stats->mean_distance = mu;
    stats->sigma_distance = sigma;
    stats->threshold = thr;
    stats->statistical_removed = removed;
  }
  return out;
}

std::vector<uint8_t> radius_outliers(const PointCloud& cloud, const RadiusOutlierConfig& cfg) {
  const size_t n = cloud.size();
  std::vector<uint8_t> out(n, 0);
  if (!(cfg.radius > 0)) throw Error("outliers", "radius.radius must be > 0");
  if (cfg.min_neighbors < 1) throw Error("outliers", "radius.min_neighbors must be >= 1");
  if (n == 0) return out;
  std::vector<Eigen::Vector3f> pts = metric_points(cloud);
  const float r = static_cast<float>(cfg.radius);
  NeighborSearch search(pts, false, SearchBackend::voxel_hash, r);
  const size_t need = static_cast<size_t>(cfg.min_neighbors) + 1;  // + the point itself
#pragma omp parallel for schedule(dynamic, 4096)
  for (long long ii = 0; ii < static_cast<long long>(n); ++ii) {
    const size_t i = static_cast<size_t>(ii);
    size_t c = 0;
    search.for_each_in_radius(pts[i], r, [&](uint32_t, float, const Eigen::Vector3f&) { ++c; });
    if (c < need) out[i] = 1;
  }
  return out;
}

std::vector<uint8_t> find_outliers(const PointCloud& cloud, const OutlierConfig& cfg, OutlierStats* stats) {
  OutlierStats st;
  st.input = cloud.size();
  std::vector<uint8_t> mask(cloud.size(), 0);
  if (cfg.statistical.enabled) {
    std::vector<uint8_t> s = statistical_outliers(cloud, cfg.statistical, &st);
    for (size_t i = 0; i < mask.size(); ++i) mask[i] |= s[i];
  }
  if (cfg.radius.enabled) {
    std::vector<uint8_t> r = radius_outliers(cloud, cfg.radius);
    for (size_t i = 0; i < mask.size(); ++i) {
      st.radius_removed += r[i];
      mask[i] |= r[i];
    }
  }
  for (uint8_t m : mask) st.removed += m;
  if (stats) *stats = st;
  return mask;
}

PointCloud remove_outliers(const PointCloud& cloud, const OutlierConfig& cfg, OutlierStats* stats) {
  std::vector<uint8_t> mask = find_outliers(cloud, cfg, stats);
  std::vector<size_t> keep;
  keep.reserve(cloud.size());
  for (size_t i = 0; i < mask.size(); ++i)
    if (!mask[i]) keep.push_back(i);
  return cloud.subset(keep);
}

}  // namespace terraseg
