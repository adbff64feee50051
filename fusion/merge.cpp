#include "fusion/merge.hpp"

#include <memory>

#include "data/geom/neighbors.hpp"

namespace terraseg::fusion {

std::vector<size_t> city_points_to_keep(const std::vector<Eigen::Vector3d>& city, const std::vector<Eigen::Vector3d>& uav,
                                        const Footprint& fp, const MergeConfig& cfg, MergeStats* stats) {
  std::vector<uint8_t> keep(city.size(), 1), blend(city.size(), 0);
  std::vector<Eigen::Vector2d> uxy;
  std::unique_ptr<PointKdTree<2>> tree;
  if (cfg.blend_width > 0) {
    uxy.reserve(uav.size());
    for (const auto& p : uav) uxy.emplace_back(p.x(), p.y());
    tree = std::make_unique<PointKdTree<2>>(uxy);
  }
  const double r2 = cfg.blend_radius * cfg.blend_radius;
#pragma omp parallel for schedule(static)
  for (long i = 0; i < long(city.size()); ++i) {
    const auto& p = city[size_t(i)];
    if (!fp.contains(p.x(), p.y())) continue;
    keep[size_t(i)] = 0;
    if (tree && fp.signed_distance(p.x(), p.y()) <= cfg.blend_width) {
      size_t j;
      double d2;
      if (!tree->nearest(Eigen::Vector2d(p.x(), p.y()), j, d2) || d2 > r2) {
        keep[size_t(i)] = 1;
        blend[size_t(i)] = 1;
      }
    }
  }
  std::vector<size_t> out;
  out.reserve(city.size());
  size_t nb = 0;
  for (size_t i = 0; i < city.size(); ++i) {
    if (keep[i]) out.push_back(i);
    nb += blend[i];
  }
  if (stats) {
    stats->city_points = city.size();
    stats->city_kept = out.size();
    stats->city_removed = city.size() - out.size();
    stats->city_kept_in_blend = nb;
    stats->uav_points = uav.size();
  }
  return out;
}

}  // namespace terraseg::fusion
