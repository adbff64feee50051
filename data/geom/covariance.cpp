#include "data/geom/covariance.hpp"

#include <Eigen/Eigenvalues>
#include <cmath>

namespace terraseg {

LocalShape local_shape(const CovarianceSums& m) {
  LocalShape out;
  const double inv = 1.0 / m.n;
  out.mean = Eigen::Vector3d(m.sx * inv, m.sy * inv, m.sz * inv);
  const Eigen::Vector3d& mean = out.mean;
  Eigen::Matrix3d C;
  C(0, 0) = m.xx * inv - mean.x() * mean.x();
  C(0, 1) = C(1, 0) = m.xy * inv - mean.x() * mean.y();
  C(0, 2) = C(2, 0) = m.xz * inv - mean.x() * mean.z();
  C(1, 1) = m.yy * inv - mean.y() * mean.y();
  C(1, 2) = C(2, 1) = m.yz * inv - mean.y() * mean.z();
  C(2, 2) = m.zz * inv - mean.z() * mean.z();
  // The closed-form solver is scale-sensitive: solve on C / s.
  const double s = C.cwiseAbs().maxCoeff();
  if (!(s > 0)) return out;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
  es.computeDirect(C / s);
  const double nrm = es.eigenvectors().col(0).norm();
  if (!(nrm > 0.5) || !std::isfinite(nrm)) es.compute(C / s);  // iterative fallback for degenerate spectra
  out.eigenvalues = es.eigenvalues() * s;
  out.eigenvectors = es.eigenvectors();
  out.normal = es.eigenvectors().col(0).normalized();
  return out;
}

}  // namespace terraseg
