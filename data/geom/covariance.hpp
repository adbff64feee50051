// The one neighbourhood covariance / normal estimator of the project: the
// per-point features (data/geom/features), and the target normals and GICP
// covariances of fusion's ICP (fusion/icp).
//
// Sums of p - q and of its outer products are taken in double, shifted by a
// point q near the neighbourhood (the query point), so that the values are
// small and the one-pass covariance is accurate even for world coordinates.
// (The voxelizer's shape features, data/tiles/voxel, decompose moments
// aggregated per voxel instead: the model's inputs, kept as trained.)
#pragma once
#include <Eigen/Core>

namespace terraseg {

struct CovarianceSums {
  double n = 0, sx = 0, sy = 0, sz = 0, xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  // Adds p, as p - q (any Eigen 3-vectors, float or double).
  template <class P, class Q>
  void add(const P& p, const Q& q) {
    double x = double(p.x()) - double(q.x()), y = double(p.y()) - double(q.y()), z = double(p.z()) - double(q.z());
    n += 1;
    sx += x;
    sy += y;
    sz += z;
    xx += x * x;
    xy += x * y;
    xz += x * z;
    yy += y * y;
    yz += y * z;
    zz += z * z;
  }
};

// The covariance C of the summed points (divided by n) and its eigen
// decomposition.
struct LocalShape {
  Eigen::Vector3d mean{0, 0, 0};                                 // centroid - q
  Eigen::Vector3d eigenvalues{0, 0, 0};                          // ascending, as solved (round-off may be < 0)
  Eigen::Matrix3d eigenvectors = Eigen::Matrix3d::Identity();  // columns, matching eigenvalues
  Eigen::Vector3d normal{0, 0, 1};  // unit eigenvector of the smallest eigenvalue (sign as solved)
};

// Closed-form solver on C scaled to unit magnitude (then undone), with the
// iterative solver as fallback for degenerate spectra; C == 0 gives zero
// eigenvalues, identity eigenvectors and normal (0, 0, 1). Needs sums.n > 0.
LocalShape local_shape(const CovarianceSums& sums);

}  // namespace terraseg
