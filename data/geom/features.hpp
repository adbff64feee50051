// Per-point neighbourhood features (covariance eigen features, verticality,
// roughness, neighbour counts) and colour, computed in parallel (OpenMP).
//
// Definitions (neighbourhood N(p) = the points within `radius` of p, p
// itself included, or its k nearest neighbours when knn > 0; spheres in 3D or
// vertical cylinders when xy_neighbourhood):
//   C           covariance of N(p) (divided by |N|), eigenvalues l1 >= l2 >= l3 >= 0
//   eigenvalues (1, l2/l1, l3/l1)   (all 0 when l1 == 0)
//   normal      e3, the unit eigenvector of l3, oriented so that e3.z >= 0
//   verticality 1 - |<(0,0,1), e3>|          in [0, 1]; 0 = horizontal plane, 1 = wall
//   roughness   |<p - centroid(N(p)), e3>| / R  in [0, 1]: the distance from p to the
//               least-squares plane of its neighbours, divided by the neighbourhood
//               radius R (`radius`, or the distance to the k-th neighbour with knn).
//               p lies within R of the centroid, so the ratio cannot exceed 1; a
//               threshold t means "farther than t*R from the plane" (0.3 at R = 1 m is
//               close to CloudCompare's roughness 0.3 m, which fits the plane without p).
//   neighbors   |N(p)| (with knn: the number of points found, <= k)
// Points with fewer than min_neighbors neighbours get valid = 0, eigenvalues
// 0, normal (0,0,1), verticality 0, roughness 0.
// Coordinates are metres (metric_points), so radii are metres.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/config.hpp"
#include "data/geom/neighbors.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct FeatureConfig {
  double radius = 1.0;
  int knn = 0;
  bool xy_neighbourhood = false;
  int min_neighbors = 3;
  std::string search = "auto";
  int threads = 0;

  template <class V>
  void visit(V& v) {
    v("radius", radius, "neighbourhood radius in metres (ignored when knn > 0)", config::positive<double>());
    v("knn", knn, "use the k nearest neighbours instead of a radius when > 0", config::non_negative<int>());
    v("xy_neighbourhood", xy_neighbourhood, "neighbourhood is a vertical cylinder (distances in xy) instead of a sphere");
    v("min_neighbors", min_neighbors, "fewer neighbours (self included) -> features invalid", config::in_range<int>(3, 1000000));
    v("search", search, "neighbour search backend: auto, kdtree or voxel_hash",
      config::one_of({"auto", "kdtree", "voxel_hash"}));
    v("threads", threads, "OpenMP threads (0 = all)", config::non_negative<int>());
  }
};

struct Features {
  std::vector<Eigen::Vector3f> eigenvalues;  // (1, l2/l1, l3/l1)
  std::vector<Eigen::Vector3f> normal;       // e3
  std::vector<float> verticality;
  std::vector<float> roughness;
  std::vector<uint32_t> neighbors;
  std::vector<uint8_t> valid;
  size_t size() const { return verticality.size(); }
  // Derived eigen features (Weinmann et al.): (l1-l2)/l1, (l2-l3)/l1, l3/l1.
  float linearity(size_t i) const { return eigenvalues[i][0] - eigenvalues[i][1]; }
  float planarity(size_t i) const { return eigenvalues[i][1] - eigenvalues[i][2]; }
  float sphericity(size_t i) const { return eigenvalues[i][2]; }
};

// Features of every point of `pts` (metric), neighbours taken from `pts`.
Features compute_features(const std::vector<Eigen::Vector3f>& pts, const FeatureConfig& cfg);
// Same, with neighbours from an existing search over `search.points()`, for the
// query points `queries` (which need not be part of the search set).
Features compute_features(const NeighborSearch& search, const std::vector<Eigen::Vector3f>& queries,
                          const FeatureConfig& cfg);
// Whole cloud (metric coordinates from the cloud's units).
Features compute_features(const PointCloud& cloud, const FeatureConfig& cfg);

// Number of points of `search` within radius r (metres) of each query
// (self included when the query is part of the set). Parallel.
std::vector<uint32_t> neighbor_counts(const NeighborSearch& search, const std::vector<Eigen::Vector3f>& queries,
                                      float r, int threads = 0);

// Colour as 8-bit values. LAS stores 16-bit fields, but many files keep
// 8-bit values in them: when the largest value of any channel is <= 255 the
// values are taken as 8-bit, otherwise they are scaled by 255/65535 (rounded).
// Empty when the cloud has no RGB column.
bool rgb_is_16bit(const PointCloud& cloud);
std::vector<std::array<uint8_t, 3>> rgb8(const PointCloud& cloud);

}  // namespace terraseg
