#include "infer/noise_points.hpp"

#include <algorithm>
#include <cmath>

#include "data/geom/neighbors.hpp"
#include "infer/ground_hybrid.hpp"
#include "infer/postprocess.hpp"

namespace terraseg {

std::vector<uint8_t> isolated_points(const PointCloud& cloud, const NoiseConfig& cfg, double* radius) {
  const size_t n = cloud.size();
  if (n < 2) return {};
  const double spacing = point_spacing(cloud);
  const double r = std::isfinite(spacing) ? std::max(cfg.min_radius, cfg.radius_spacing * spacing) : cfg.min_radius;
  if (radius) *radius = r;
  const std::vector<uint32_t> size = cell_cluster_sizes(cloud.xyz, r);
  std::vector<uint8_t> iso(n);
  for (size_t i = 0; i < n; ++i) iso[i] = size[i] <= uint32_t(cfg.max_cluster);
  return iso;
}

void label_isolated_from_nearest(const PointCloud& cloud, const std::vector<uint8_t>& isolated, PointLabels& pl) {
  if (isolated.empty()) return;
  std::vector<uint32_t> keep;
  for (size_t i = 0; i < cloud.size(); ++i)
    if (!isolated[i] && pl.label[i] != kIgnore) keep.push_back(uint32_t(i));
  if (keep.empty()) return;
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(keep.size());
  for (uint32_t i : keep) pts.push_back(cloud.xyz[i]);
  const PointKdTree<3, Eigen::Vector3f> tree(pts);
  for (size_t i = 0; i < cloud.size(); ++i) {
    size_t best = 0;
    float d2 = 0;
    if (!isolated[i] || !tree.nearest(cloud.xyz[i], best, d2)) continue;
    const uint32_t j = keep[best];
    pl.label[i] = pl.label[j];
    pl.p_ground[i] = pl.p_ground[j];
    pl.p_building[i] = pl.p_building[j];
  }
}

}  // namespace terraseg
