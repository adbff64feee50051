// Fine registration: ICP variants (point-to-point, point-to-plane, GICP — own
// implementations, plus PCL's as "pcl_*"), robust kernels and a schedule of
// maximum correspondence distances (coarse to fine), small_gicp/KISS-ICP style.
// All coordinates are local doubles (world minus a common origin).
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <memory>
#include <string>
#include <vector>

#include "data/core/config.hpp"

namespace terraseg::fusion {

struct IcpConfig {
  std::string variant = "point_to_plane";  // point_to_point | point_to_plane | gicp | pcl_point_to_point | pcl_point_to_plane | pcl_gicp
  std::string kernel = "huber";            // none | huber | cauchy | tukey | geman_mcclure
  double kernel_scale = 0.0;               // metres; 0 = a third of the stage's correspondence distance
  std::vector<double> distances{8.0, 4.0, 2.0, 1.0, 0.5};  // max correspondence distance per stage
  int max_iterations = 30;                 // per stage
  double rotation_epsilon = 1e-4;          // radians: stop a stage when the update is smaller
  double translation_epsilon = 5e-4;       // metres
  int neighbours = 10;                     // k for target normals / covariances
  size_t max_source_points = 60000;        // random (seeded) subsample of the source above this
  size_t coarse_source_points = 8000;      // every stage but the last uses a subsample of this many source points
  std::string dof = "all";                 // all | z_tilt (z translation + roll/pitch) | z (z translation only)
  template <class V>
  void visit(V& v) {
    v("variant", variant, "ICP variant: point_to_point, point_to_plane, gicp (own) or pcl_point_to_point, pcl_point_to_plane, pcl_gicp (PCL)",
      config::one_of({"point_to_point", "point_to_plane", "gicp", "pcl_point_to_point", "pcl_point_to_plane", "pcl_gicp"}));
    v("kernel", kernel, "robust kernel on residuals (own variants): none, huber, cauchy, tukey, geman_mcclure",
      config::one_of({"none", "huber", "cauchy", "tukey", "geman_mcclure"}));
    v("kernel_scale", kernel_scale, "robust kernel scale in metres (0 = a third of the stage's correspondence distance)",
      config::non_negative<double>());
    v("distances", distances, "schedule of maximum correspondence distances in metres, one ICP stage each (coarse to fine)",
      config::Check<std::vector<double>>([](const std::vector<double>& d) {
        if (d.empty()) return std::string("must list at least one distance");
        for (double x : d)
          if (!(x > 0)) return std::string("every distance must be > 0");
        return std::string();
      }));
    v("max_iterations", max_iterations, "iterations per stage", config::in_range<int>(1, 1000));
    v("rotation_epsilon", rotation_epsilon, "radians; a stage ends when the rotation update is below this and the translation update below translation_epsilon",
      config::positive<double>());
    v("translation_epsilon", translation_epsilon, "metres; see rotation_epsilon", config::positive<double>());
    v("neighbours", neighbours, "neighbours for target normals (point_to_plane) and covariances (gicp)", config::in_range<int>(3, 100));
    v("dof", dof, "degrees of freedom estimated (point_to_plane, gicp): all, z_tilt (z translation, roll, pitch) or z",
      config::one_of({"all", "z_tilt", "z"}));
    v("max_source_points", max_source_points, "source points used at most (seeded random subsample)", config::positive<size_t>());
    v("coarse_source_points", coarse_source_points,
      "source points used by every stage but the last (seeded random subsample; the last stage uses them all)",
      config::positive<size_t>());
  }
};

struct IcpResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // maps source (local) onto target (local)
  double fitness = 0;   // fraction of source points with a target neighbour within the last stage's distance
  double rmse = 0;      // RMS distance of those inlier correspondences, metres
  int iterations = 0;
  size_t source_points = 0, target_points = 0;
  bool converged = false;  // the last stage converged before max_iterations
};

// A target cloud with its search index and lazily computed normals/covariances.
class IcpTarget {
 public:
  explicit IcpTarget(std::vector<Eigen::Vector3d> pts);
  ~IcpTarget();
  IcpTarget(const IcpTarget&) = delete;
  IcpTarget& operator=(const IcpTarget&) = delete;
  const std::vector<Eigen::Vector3d>& points() const { return pts_; }
  size_t size() const { return pts_.size(); }
  // Nearest target point to q: index and squared distance; false when the target is empty.
  bool nearest(const Eigen::Vector3d& q, size_t& index, double& dist2) const;
  // The same nearest point, if within max_dist2 (squared): a bounded, faster search.
  bool nearest_within(const Eigen::Vector3d& q, double max_dist2, size_t& index, double& dist2) const;
  // k nearest (indices, squared distances ascending).
  void knn(const Eigen::Vector3d& q, size_t k, std::vector<size_t>& idx, std::vector<double>& d2) const;
  const std::vector<Eigen::Vector3d>& normals(int k) const;
  const std::vector<Eigen::Matrix3d>& covariances(int k) const;

 private:
  struct Index;
  std::vector<Eigen::Vector3d> pts_;
  std::unique_ptr<Index> index_;
  mutable std::vector<Eigen::Vector3d> normals_;
  mutable std::vector<Eigen::Matrix3d> covs_;
};

// Registers `source` onto `target` starting from `init`. Throws terraseg::Error
// (context `where`) when the clouds have too few points or no correspondences.
IcpResult icp(const std::vector<Eigen::Vector3d>& source, const IcpTarget& target, const Eigen::Matrix4d& init,
              const IcpConfig& cfg, const std::string& where);

// Voxel-grid downsampling (centroid per voxel), deterministic order.
std::vector<Eigen::Vector3d> voxel_downsample(const std::vector<Eigen::Vector3d>& pts, double voxel);
// Applies a 4x4 rigid transform.
std::vector<Eigen::Vector3d> transformed(const std::vector<Eigen::Vector3d>& pts, const Eigen::Matrix4d& T);
// Indices of a seeded random subsample of [0, size) to at most n (ascending; all when size <= n).
std::vector<size_t> subsample_indices(size_t size, size_t n, uint64_t seed);
// Seeded random subsample to at most n points (order kept).
std::vector<Eigen::Vector3d> subsample(const std::vector<Eigen::Vector3d>& pts, size_t n, uint64_t seed);
// Rotation angle (degrees) and translation norm of a rigid transform.
double rotation_angle_deg(const Eigen::Matrix4d& T);

}  // namespace terraseg::fusion
