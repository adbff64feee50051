// Before the model: isolated points (noise returns in the air, multipath returns under the terrain)
// are left out of the model's input, and take the label of their nearest point afterwards.
//
// One stray return 50 m above the ground becomes the top of its voxel column, so every ground
// voxel below it looks like the ground under a canopy (the depth feature); one 40 m under the
// terrain sinks the tile's DTM around it (the hag feature). On regions/pyrenees (894 such points
// among 37.8k, truth classes 1 and 65) model G then calls most ground tree.
//
// Points are clustered over cubic cells of side r (data/geom/neighbors.hpp cell_cluster_sizes, the
// clusters of the ground-components step too: occupied cells that touch, 26-connected, form a
// cluster: points less than r apart always share one, points more than 2 sqrt(3) r apart never link
// directly), with
//   r = max(min_radius, radius_spacing x point spacing),
// spacing = 1 / sqrt(points per m^2 of the tile's occupied 5 m cells): at 10 pts/m^2 r = 2 m, at
// 0.3 pts/m^2 about 7 m, so that sparse but real returns (a lone tree top) are not isolated. A
// cluster of at most max_cluster points is noise ("isolated"). max_cluster 32 was chosen on the
// cross-region mean (experiments/cross_region_infer_variants.sh, variants noise_off / noise_single
// / default at 8 / noise_cluster_32: 0.782 / 0.785 / 0.806 / 0.809; regions/pyrenees 0.308 ->
// 0.734, no held-out unit lower by more than 0.003; log experiments/logs/cross_region_noise.md).
// Isolated points keep their place in the output, with the label (and probabilities) of their
// nearest non-isolated point in 3D; a tile whose points are all isolated is left as it is.
#pragma once
#include <cstdint>
#include <vector>

#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct PointLabels;

struct NoiseConfig {
  bool enabled = true;
  double radius_spacing = 4.0;
  double min_radius = 2.0;
  int max_cluster = 32;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled,
      "leave isolated points (stray returns in the air or under the terrain) out of the model's input; they take "
      "their nearest point's label");
    v("radius_spacing", radius_spacing,
      "isolation radius in point spacings (spacing = 1/sqrt(points per m^2 of the tile's occupied 5 m cells))",
      config::in_range<double>(0.5, 1000.0));
    v("min_radius", min_radius, "metres: smallest isolation radius", config::in_range<double>(0.1, 1000.0));
    v("max_cluster", max_cluster,
      "points of a cluster (cells of the isolation radius, 26-connected) that is still noise: 1 = single "
      "points only", config::in_range<int>(1, 1000000));
  }
};

// 1 = isolated (see above); coordinates in metres. *radius (optional) gets r. Empty when the cloud
// has fewer than 2 points.
std::vector<uint8_t> isolated_points(const PointCloud& cloud, const NoiseConfig& cfg, double* radius = nullptr);

// The isolated points' labels and probabilities from their nearest non-isolated labelled point.
void label_isolated_from_nearest(const PointCloud& cloud, const std::vector<uint8_t>& isolated, PointLabels& pl);

}  // namespace terraseg
