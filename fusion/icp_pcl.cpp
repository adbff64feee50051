// PCL's ICP variants behind the same interface (variant "pcl_*"); also the
// baseline the benchmark compares against.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/gicp.h>
#include <pcl/registration/icp.h>

#include "data/core/error.hpp"
#include "fusion/icp.hpp"

namespace terraseg::fusion {

void evaluate_fit(const std::vector<Eigen::Vector3d>& src, const IcpTarget& target, const Eigen::Matrix4d& T,
                  double max_dist, IcpResult& r);

namespace {
// PCL keeps the iteration count of an align() protected: this exposes it.
template <class Base>
struct Counted : Base {
  int iterations() const { return this->nr_iterations_; }
};

template <class P>
typename pcl::PointCloud<P>::Ptr to_pcl(const std::vector<Eigen::Vector3d>& pts, const std::vector<Eigen::Vector3d>* normals) {
  typename pcl::PointCloud<P>::Ptr c(new pcl::PointCloud<P>);
  c->resize(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    (*c)[i].x = float(pts[i].x());
    (*c)[i].y = float(pts[i].y());
    (*c)[i].z = float(pts[i].z());
    if constexpr (std::is_same_v<P, pcl::PointNormal>) {
      (*c)[i].normal_x = float((*normals)[i].x());
      (*c)[i].normal_y = float((*normals)[i].y());
      (*c)[i].normal_z = float((*normals)[i].z());
    }
  }
  return c;
}

template <class Reg, class P>
Eigen::Matrix4d run_stages(Reg& reg, typename pcl::PointCloud<P>::Ptr src, typename pcl::PointCloud<P>::Ptr tgt,
                           const Eigen::Matrix4d& init, const IcpConfig& cfg, int& iterations, bool& converged) {
  reg.setInputSource(src);
  reg.setInputTarget(tgt);
  reg.setMaximumIterations(cfg.max_iterations);
  reg.setTransformationEpsilon(cfg.translation_epsilon * cfg.translation_epsilon);
  reg.setEuclideanFitnessEpsilon(1e-10);
  Eigen::Matrix4f T = init.cast<float>();
  pcl::PointCloud<P> out;
  for (double d : cfg.distances) {
    reg.setMaxCorrespondenceDistance(d);
    reg.align(out, T);
    T = reg.getFinalTransformation();
    iterations += reg.iterations();
    converged = reg.hasConverged();
  }
  return T.cast<double>();
}
}  // namespace

IcpResult pcl_icp(const std::vector<Eigen::Vector3d>& source_in, const IcpTarget& target, const Eigen::Matrix4d& init,
                  const IcpConfig& cfg, const std::string& where) {
  const std::vector<Eigen::Vector3d> src = subsample(source_in, cfg.max_source_points, 42);
  IcpResult res;
  if (cfg.variant == "pcl_point_to_point") {
    Counted<pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>> reg;
    res.transform = run_stages<decltype(reg), pcl::PointXYZ>(reg, to_pcl<pcl::PointXYZ>(src, nullptr),
                                                            to_pcl<pcl::PointXYZ>(target.points(), nullptr), init, cfg,
                                                            res.iterations, res.converged);
  } else if (cfg.variant == "pcl_point_to_plane") {
    IcpTarget s(src);
    Counted<pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal>> reg;
    res.transform = run_stages<decltype(reg), pcl::PointNormal>(
        reg, to_pcl<pcl::PointNormal>(src, &s.normals(cfg.neighbours)),
        to_pcl<pcl::PointNormal>(target.points(), &target.normals(cfg.neighbours)), init, cfg, res.iterations,
        res.converged);
  } else if (cfg.variant == "pcl_gicp") {
    Counted<pcl::GeneralizedIterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ>> reg;
    reg.setCorrespondenceRandomness(cfg.neighbours);
    res.transform = run_stages<decltype(reg), pcl::PointXYZ>(reg, to_pcl<pcl::PointXYZ>(src, nullptr),
                                                            to_pcl<pcl::PointXYZ>(target.points(), nullptr), init, cfg,
                                                            res.iterations, res.converged);
  } else {
    throw Error(where, "unknown PCL ICP variant '" + cfg.variant + "'");
  }
  if (!res.transform.allFinite()) throw Error(where, "PCL ICP diverged (non-finite transform)");
  evaluate_fit(src, target, res.transform, cfg.distances.back(), res);
  if (res.fitness == 0)
    throw Error(where, "ICP found no correspondences: the clouds do not overlap after coarse alignment");
  return res;
}

}  // namespace terraseg::fusion
