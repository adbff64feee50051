#include "infer/noise_points.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <unordered_map>

#include "data/geom/neighbors.hpp"
#include "infer/ground_hybrid.hpp"
#include "infer/postprocess.hpp"

namespace terraseg {

namespace {
uint64_t cell_key(int64_t x, int64_t y, int64_t z) {
  return (uint64_t(x & 0x1fffff) << 42) | (uint64_t(y & 0x1fffff) << 21) | uint64_t(z & 0x1fffff);
}
}  // namespace

std::vector<uint8_t> isolated_points(const PointCloud& cloud, const NoiseConfig& cfg, double* radius) {
  const size_t n = cloud.size();
  if (n < 2) return {};
  const double density = occupied_cell_density(cloud, 5.0);
  const double r = std::max(cfg.min_radius, density > 0 ? cfg.radius_spacing / std::sqrt(density) : cfg.min_radius);
  if (radius) *radius = r;
  // Occupied cells of side r and their point counts.
  std::vector<uint32_t> cell_of(n);
  std::vector<std::array<int64_t, 3>> cells;
  std::vector<uint32_t> count;
  std::unordered_map<uint64_t, uint32_t> index;
  index.reserve(n);
  for (size_t i = 0; i < n; ++i) {
    const auto& p = cloud.xyz[i];
    const std::array<int64_t, 3> c = {int64_t(std::floor(p.x() / r)), int64_t(std::floor(p.y() / r)),
                                      int64_t(std::floor(p.z() / r))};
    auto [it, fresh] = index.emplace(cell_key(c[0], c[1], c[2]), uint32_t(cells.size()));
    if (fresh) cells.push_back(c), count.push_back(0);
    cell_of[i] = it->second;
    ++count[it->second];
  }
  // Clusters: 26-connected occupied cells; a cluster of at most max_cluster points is noise.
  std::vector<int32_t> cluster(cells.size(), -1);
  std::vector<uint32_t> cluster_points, stack;
  for (uint32_t seed = 0; seed < cells.size(); ++seed) {
    if (cluster[seed] >= 0) continue;
    const int32_t id = int32_t(cluster_points.size());
    uint64_t pts = 0;
    cluster[seed] = id;
    stack.assign(1, seed);
    while (!stack.empty()) {
      const uint32_t c = stack.back();
      stack.pop_back();
      pts += count[c];
      for (int dx = -1; dx <= 1; ++dx)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dz = -1; dz <= 1; ++dz) {
            auto it = index.find(cell_key(cells[c][0] + dx, cells[c][1] + dy, cells[c][2] + dz));
            if (it == index.end() || cluster[it->second] >= 0) continue;
            cluster[it->second] = id;
            stack.push_back(it->second);
          }
    }
    cluster_points.push_back(uint32_t(std::min<uint64_t>(pts, UINT32_MAX)));
  }
  std::vector<uint8_t> iso(n, 0);
  for (size_t i = 0; i < n; ++i) iso[i] = cluster_points[cluster[cell_of[i]]] <= uint32_t(cfg.max_cluster);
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
