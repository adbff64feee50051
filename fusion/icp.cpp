#include "fusion/icp.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <random>

#include "data/core/error.hpp"
#include "data/geom/covariance.hpp"
#include "data/geom/neighbors.hpp"

namespace terraseg::fusion {

// Defined in icp_pcl.cpp.
IcpResult pcl_icp(const std::vector<Eigen::Vector3d>& source, const IcpTarget& target, const Eigen::Matrix4d& init,
                  const IcpConfig& cfg, const std::string& where);
void evaluate_fit(const std::vector<Eigen::Vector3d>& src, const IcpTarget& target, const Eigen::Matrix4d& T,
                  double max_dist, IcpResult& r);

struct IcpTarget::Index {
  PointKdTree<3> tree;
  explicit Index(const std::vector<Eigen::Vector3d>& p) : tree(p) {}
};

IcpTarget::IcpTarget(std::vector<Eigen::Vector3d> pts) : pts_(std::move(pts)) {
  index_ = std::make_unique<Index>(pts_);
}
IcpTarget::~IcpTarget() = default;

bool IcpTarget::nearest(const Eigen::Vector3d& q, size_t& index, double& dist2) const {
  return index_->tree.nearest(q, index, dist2);
}

bool IcpTarget::nearest_within(const Eigen::Vector3d& q, double max_dist2, size_t& index, double& dist2) const {
  return index_->tree.nearest_within(q, max_dist2, index, dist2);
}

void IcpTarget::knn(const Eigen::Vector3d& q, size_t k, std::vector<size_t>& idx, std::vector<double>& d2) const {
  idx.resize(k);
  d2.resize(k);
  size_t n = index_->tree.knn(q, k, idx.data(), d2.data());
  idx.resize(n);
  d2.resize(n);
}

namespace {
// Covariance shape of q's k nearest target points (data/geom/covariance.hpp,
// the project's one estimator); false with fewer than 3 neighbours.
bool local_shape_of(const IcpTarget& t, const Eigen::Vector3d& q, int k, LocalShape& shape) {
  std::vector<size_t> idx;
  std::vector<double> d2;
  t.knn(q, size_t(k), idx, d2);
  if (idx.size() < 3) return false;
  CovarianceSums sums;
  for (size_t i : idx) sums.add(t.points()[i], q);
  shape = local_shape(sums);
  return true;
}

// Splits [0, n) into fixed chunks so that sums are the same for any thread count.
constexpr size_t kChunks = 64;

double kernel_weight(const std::string& k, double r, double c) {
  double a = std::abs(r);
  if (k == "huber") return a <= c ? 1.0 : c / a;
  if (k == "cauchy") return 1.0 / (1.0 + (r / c) * (r / c));
  if (k == "tukey") {
    if (a >= c) return 0.0;
    double u = 1 - (r / c) * (r / c);
    return u * u;
  }
  if (k == "geman_mcclure") {
    double d = c * c + r * r;
    return (c * c * c * c) / (d * d);
  }
  return 1.0;
}

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d s;
  s << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return s;
}

Eigen::Matrix4d se3_exp(const Eigen::Vector3d& w, const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  double a = w.norm();
  if (a > 1e-15) T.block<3, 3>(0, 0) = Eigen::AngleAxisd(a, w / a).toRotationMatrix();
  T.block<3, 1>(0, 3) = t;
  return T;
}

std::vector<Eigen::Matrix3d> gicp_covs(const IcpTarget& t, int k) {
  std::vector<Eigen::Matrix3d> out(t.size());
#pragma omp parallel for schedule(static)
  for (long i = 0; i < long(t.size()); ++i) {
    LocalShape sh;
    if (!local_shape_of(t, t.points()[size_t(i)], k, sh)) {
      out[size_t(i)] = Eigen::Matrix3d::Identity();
      continue;
    }
    Eigen::Vector3d ev(1e-3, 1.0, 1.0);  // plane-like: thin along the normal (smallest eigenvalue)
    out[size_t(i)] = sh.eigenvectors * ev.asDiagonal() * sh.eigenvectors.transpose();
  }
  return out;
}
}  // namespace

const std::vector<Eigen::Vector3d>& IcpTarget::normals(int k) const {
  if (normals_.size() == pts_.size()) return normals_;
  normals_.assign(pts_.size(), Eigen::Vector3d::UnitZ());
#pragma omp parallel for schedule(static)
  for (long i = 0; i < long(pts_.size()); ++i) {
    LocalShape sh;
    if (local_shape_of(*this, pts_[size_t(i)], k, sh)) normals_[size_t(i)] = sh.normal;
  }
  return normals_;
}

const std::vector<Eigen::Matrix3d>& IcpTarget::covariances(int k) const {
  if (covs_.size() != pts_.size()) covs_ = gicp_covs(*this, k);
  return covs_;
}

namespace {
// Voxel key: 21 bits per axis (the cell index modulo 2^21).
uint64_t voxel_key(const Eigen::Vector3d& p, double voxel) {
  const int64_t x = int64_t(std::floor(p.x() / voxel)) & 0x1FFFFF;
  const int64_t y = int64_t(std::floor(p.y() / voxel)) & 0x1FFFFF;
  const int64_t z = int64_t(std::floor(p.z() / voxel)) & 0x1FFFFF;
  return (uint64_t(x) << 42) | (uint64_t(y) << 21) | uint64_t(z);
}

// Open-addressing map from a voxel key to its slot, slots numbered in the order
// their voxels are first seen (linear probing, grown at half load).
class VoxelSlots {
 public:
  explicit VoxelSlots(size_t expected) {
    size_t cap = 1024;
    while (cap < 2 * expected) cap <<= 1;
    table_.assign(cap, kEmpty);
  }
  // The slot of `key`, a new one (== size() before the call) when unseen.
  uint32_t slot(uint64_t key) {
    if (2 * (keys_.size() + 1) > table_.size()) grow();
    size_t h = probe_start(key);
    while (table_[h] != kEmpty) {
      if (keys_[table_[h]] == key) return table_[h];
      h = (h + 1) & (table_.size() - 1);
    }
    table_[h] = uint32_t(keys_.size());
    keys_.push_back(key);
    return table_[h];
  }
  size_t size() const { return keys_.size(); }

 private:
  static constexpr uint32_t kEmpty = 0xFFFFFFFFu;
  size_t probe_start(uint64_t key) const { return size_t(detail::mix64(key)) & (table_.size() - 1); }
  void grow() {
    table_.assign(table_.size() * 2, kEmpty);
    for (uint32_t s = 0; s < keys_.size(); ++s) {
      size_t h = probe_start(keys_[s]);
      while (table_[h] != kEmpty) h = (h + 1) & (table_.size() - 1);
      table_[h] = s;
    }
  }
  std::vector<uint32_t> table_;
  std::vector<uint64_t> keys_;
};
}  // namespace

std::vector<Eigen::Vector3d> voxel_downsample(const std::vector<Eigen::Vector3d>& pts, double voxel) {
  if (voxel <= 0 || pts.empty()) return pts;
  // Sums in point order per voxel; voxels in the order of their first point.
  VoxelSlots slots(pts.size() / 4 + 16);
  std::vector<Eigen::Vector3d> sum;
  std::vector<uint32_t> count;
  for (const auto& p : pts) {
    const uint32_t s = slots.slot(voxel_key(p, voxel));
    if (s == sum.size()) {
      sum.emplace_back(0, 0, 0);
      count.push_back(0);
    }
    sum[s] += p;
    ++count[s];
  }
  for (size_t s = 0; s < sum.size(); ++s) sum[s] /= double(count[s]);
  return sum;
}

std::vector<Eigen::Vector3d> transformed(const std::vector<Eigen::Vector3d>& pts, const Eigen::Matrix4d& T) {
  std::vector<Eigen::Vector3d> out(pts.size());
  const Eigen::Matrix3d R = T.block<3, 3>(0, 0);
  const Eigen::Vector3d t = T.block<3, 1>(0, 3);
  for (size_t i = 0; i < pts.size(); ++i) out[i] = R * pts[i] + t;
  return out;
}

std::vector<size_t> subsample_indices(size_t size, size_t n, uint64_t seed) {
  std::vector<size_t> idx(size);
  for (size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  if (size <= n) return idx;
  std::mt19937_64 rng(seed);
  for (size_t i = 0; i < n; ++i) {
    std::uniform_int_distribution<size_t> d(i, idx.size() - 1);
    std::swap(idx[i], idx[d(rng)]);
  }
  idx.resize(n);
  std::sort(idx.begin(), idx.end());
  return idx;
}

std::vector<Eigen::Vector3d> subsample(const std::vector<Eigen::Vector3d>& pts, size_t n, uint64_t seed) {
  if (pts.size() <= n) return pts;
  std::vector<Eigen::Vector3d> out;
  out.reserve(n);
  for (size_t i : subsample_indices(pts.size(), n, seed)) out.push_back(pts[i]);
  return out;
}

double rotation_angle_deg(const Eigen::Matrix4d& T) {
  Eigen::AngleAxisd aa(Eigen::Matrix3d(T.block<3, 3>(0, 0)));
  return aa.angle() * 180.0 / M_PI;
}

void evaluate_fit(const std::vector<Eigen::Vector3d>& src, const IcpTarget& target, const Eigen::Matrix4d& T,
                  double max_dist, IcpResult& r) {
  const Eigen::Matrix3d R = T.block<3, 3>(0, 0);
  const Eigen::Vector3d t = T.block<3, 1>(0, 3);
  std::vector<double> d2s(src.size(), -1);
#pragma omp parallel for schedule(static)
  for (long i = 0; i < long(src.size()); ++i) {
    size_t j;
    double d2;
    if (target.nearest_within(R * src[size_t(i)] + t, max_dist * max_dist, j, d2)) d2s[size_t(i)] = d2;
  }
  size_t n = 0;
  double ss = 0;
  for (double d : d2s)
    if (d >= 0) {
      ++n;
      ss += d;
    }
  r.fitness = src.empty() ? 0 : double(n) / double(src.size());
  r.rmse = n ? std::sqrt(ss / double(n)) : 0;
  r.source_points = src.size();
  r.target_points = target.size();
}

namespace {
// The fixed inputs of one run of the own variants: the (subsampled) source,
// the variant's target normals or covariances, and the unknowns estimated.
struct IcpProblem {
  std::vector<Eigen::Vector3d> src;
  int variant = 0;  // 0 point_to_point, 1 point_to_plane, 2 gicp
  const std::vector<Eigen::Vector3d>* normals = nullptr;  // point_to_plane
  const std::vector<Eigen::Matrix3d>* tcovs = nullptr;    // gicp: target
  std::vector<Eigen::Matrix3d> scovs;                     // gicp: source
  std::vector<int> free;  // indices into (rx, ry, rz, tx, ty, tz)
};

IcpProblem prepare_problem(const std::vector<Eigen::Vector3d>& source_in, const IcpTarget& target, const IcpConfig& cfg,
                           const std::string& where) {
  IcpProblem p;
  p.src = subsample(source_in, cfg.max_source_points, 42);
  p.variant = cfg.variant == "point_to_point" ? 0 : cfg.variant == "point_to_plane" ? 1 : 2;
  if (p.variant == 1) p.normals = &target.normals(cfg.neighbours);
  if (p.variant == 2) {
    p.tcovs = &target.covariances(cfg.neighbours);
    IcpTarget s(p.src);
    p.scovs = gicp_covs(s, cfg.neighbours);
  }
  p.free = cfg.dof == "z" ? std::vector<int>{5} : cfg.dof == "z_tilt" ? std::vector<int>{0, 1, 5} : std::vector<int>{0, 1, 2, 3, 4, 5};
  if (p.variant == 0 && p.free.size() != 6)
    throw Error(where, "ICP dof '" + cfg.dof + "' needs variant point_to_plane or gicp (point_to_point is closed-form)");
  return p;
}

// corr[i] = the nearest target point of active source point i under T within
// dmax, or -1; returns how many were found.
size_t find_correspondences(const IcpProblem& p, const std::vector<size_t>& act, const IcpTarget& target,
                            const Eigen::Matrix4d& T, double dmax, std::vector<long>& corr) {
  const Eigen::Matrix3d R = T.block<3, 3>(0, 0);
  const Eigen::Vector3d t = T.block<3, 1>(0, 3);
#pragma omp parallel for schedule(static)
  for (long a = 0; a < long(act.size()); ++a) {
    const size_t i = act[size_t(a)];
    size_t j;
    double d2;
    corr[i] = target.nearest_within(R * p.src[i] + t, dmax * dmax, j, d2) ? long(j) : -1;
  }
  size_t nvalid = 0;
  for (size_t i : act) nvalid += corr[i] >= 0;
  return nvalid;
}

// point_to_point: weighted Kabsch (closed form), kernel weights on the distances.
Eigen::Matrix4d kabsch_update(const IcpProblem& p, const std::vector<size_t>& act, const std::vector<long>& corr,
                              const IcpTarget& target, const Eigen::Matrix4d& T, const std::string& kernel, double kscale,
                              const std::string& where) {
  const Eigen::Matrix3d R = T.block<3, 3>(0, 0);
  const Eigen::Vector3d t = T.block<3, 1>(0, 3);
  std::vector<double> w(p.src.size(), 0.0);
  double wsum = 0;
  Eigen::Vector3d ps = Eigen::Vector3d::Zero(), qs = Eigen::Vector3d::Zero();
  for (size_t i : act) {
    if (corr[i] < 0) continue;
    Eigen::Vector3d pt = R * p.src[i] + t;
    const Eigen::Vector3d& q = target.points()[size_t(corr[i])];
    w[i] = kernel_weight(kernel, (pt - q).norm(), kscale);
    wsum += w[i];
    ps += w[i] * pt;
    qs += w[i] * q;
  }
  if (wsum <= 0) throw Error(where, "ICP: every correspondence was rejected by the robust kernel");
  ps /= wsum;
  qs /= wsum;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (size_t i : act) {
    if (w[i] <= 0) continue;
    Eigen::Vector3d pt = R * p.src[i] + t - ps;
    H += w[i] * pt * (target.points()[size_t(corr[i])] - qs).transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(H, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) D(2, 2) = -1;
  Eigen::Matrix3d dR = svd.matrixV() * D * svd.matrixU().transpose();
  Eigen::Matrix4d dT = Eigen::Matrix4d::Identity();
  dT.block<3, 3>(0, 0) = dR;
  dT.block<3, 1>(0, 3) = qs - dR * ps;
  return dT;
}

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// Normal equations H x = -b of the point_to_plane / gicp residuals for a
// left-multiplied increment (w, t): p' = p + w x p + t. Summed in fixed chunks,
// so the result is the same for any thread count.
void normal_equations(const IcpProblem& p, const std::vector<size_t>& act, const std::vector<long>& corr,
                      const IcpTarget& target, const Eigen::Matrix4d& T, const std::string& kernel, double kscale,
                      Matrix6d& H, Vector6d& b) {
  const Eigen::Matrix3d R = T.block<3, 3>(0, 0);
  const Eigen::Vector3d t = T.block<3, 1>(0, 3);
  const size_t m = act.size();
  std::vector<Matrix6d> Hc(kChunks, Matrix6d::Zero());
  std::vector<Vector6d> bc(kChunks, Vector6d::Zero());
#pragma omp parallel for schedule(dynamic)
  for (long c = 0; c < long(kChunks); ++c) {
    size_t lo = m * size_t(c) / kChunks, hi = m * size_t(c + 1) / kChunks;
    Matrix6d& Hk = Hc[size_t(c)];
    Vector6d& bk = bc[size_t(c)];
    for (size_t a = lo; a < hi; ++a) {
      const size_t i = act[a];
      if (corr[i] < 0) continue;
      Eigen::Vector3d pt = R * p.src[i] + t;
      const Eigen::Vector3d& q = target.points()[size_t(corr[i])];
      if (p.variant == 1) {
        const Eigen::Vector3d& nn = (*p.normals)[size_t(corr[i])];
        double r = nn.dot(pt - q);
        Vector6d J;
        J << pt.cross(nn), nn;
        double w = kernel_weight(kernel, r, kscale);
        Hk += w * J * J.transpose();
        bk += w * J * r;
      } else {
        Eigen::Vector3d r = pt - q;
        Eigen::Matrix3d C = R * p.scovs[i] * R.transpose() + (*p.tcovs)[size_t(corr[i])];
        Eigen::Matrix3d M = C.inverse();
        Eigen::Matrix<double, 3, 6> J;
        J << -skew(pt), Eigen::Matrix3d::Identity();
        double w = kernel_weight(kernel, r.norm(), kscale);
        Hk += w * J.transpose() * M * J;
        bk += w * J.transpose() * M * r;
      }
    }
  }
  H = Matrix6d::Zero();
  b = Vector6d::Zero();
  for (size_t c = 0; c < kChunks; ++c) {
    H += Hc[c];
    b += bc[c];
  }
}

// Solves H x = -b for the free unknowns only (the others stay 0), with
// Levenberg-style damping that keeps degenerate directions (flat ground: x, y,
// yaw) still.
Vector6d solve_free_unknowns(Matrix6d H, const Vector6d& b, const std::vector<int>& free, const std::string& where) {
  H.diagonal().array() += 1e-6 * std::max(1.0, H.diagonal().maxCoeff());
  Vector6d x = Vector6d::Zero();
  if (free.size() == 6) {
    x = H.ldlt().solve(-b);
  } else {
    const int m = int(free.size());
    Eigen::MatrixXd Hs(m, m);
    Eigen::VectorXd bs(m);
    for (int a = 0; a < m; ++a) {
      bs[a] = b[free[size_t(a)]];
      for (int c = 0; c < m; ++c) Hs(a, c) = H(free[size_t(a)], free[size_t(c)]);
    }
    Eigen::VectorXd xs = Hs.ldlt().solve(-bs);
    for (int a = 0; a < m; ++a) x[free[size_t(a)]] = xs[a];
  }
  if (!x.allFinite()) throw Error(where, "ICP: the linear system is singular (degenerate geometry)");
  return x;
}

bool update_is_small(const Eigen::Matrix4d& dT, const IcpConfig& cfg) {
  double dr = Eigen::AngleAxisd(Eigen::Matrix3d(dT.block<3, 3>(0, 0))).angle();
  double dt = dT.block<3, 1>(0, 3).norm();
  return dr < cfg.rotation_epsilon && dt < cfg.translation_epsilon;
}
}  // namespace

IcpResult icp(const std::vector<Eigen::Vector3d>& source_in, const IcpTarget& target, const Eigen::Matrix4d& init,
              const IcpConfig& cfg, const std::string& where) {
  if (source_in.size() < 10) throw Error(where, "too few source points for ICP (" + std::to_string(source_in.size()) + ")");
  if (target.size() < 10) throw Error(where, "too few target points for ICP (" + std::to_string(target.size()) + ")");
  if (cfg.variant.rfind("pcl_", 0) == 0) {
    if (cfg.dof != "all") throw Error(where, "ICP dof '" + cfg.dof + "' is only available with the own variants");
    return pcl_icp(source_in, target, init, cfg, where);
  }
  const IcpProblem p = prepare_problem(source_in, target, cfg, where);
  // Every stage but the last runs on a subsample: it only has to bring the
  // pose within reach of the next, smaller correspondence distance.
  const std::vector<size_t> all_idx = subsample_indices(p.src.size(), p.src.size(), 0);
  const std::vector<size_t> coarse_idx = subsample_indices(p.src.size(), cfg.coarse_source_points, 43);
  IcpResult res;
  Eigen::Matrix4d T = init;
  std::vector<long> corr(p.src.size());
  for (size_t stage = 0; stage < cfg.distances.size(); ++stage) {  // coarse to fine correspondence distances
    const double dmax = cfg.distances[stage];
    const std::vector<size_t>& active = stage + 1 < cfg.distances.size() ? coarse_idx : all_idx;
    const double kscale = cfg.kernel_scale > 0 ? cfg.kernel_scale : dmax / 3.0;
    res.converged = false;
    for (int it = 0; it < cfg.max_iterations; ++it) {
      ++res.iterations;
      if (find_correspondences(p, active, target, T, dmax, corr) < 6)
        throw Error(where, "ICP found no correspondences within " + std::to_string(dmax) +
                               " m: the clouds do not overlap after coarse alignment");
      Eigen::Matrix4d dT;
      if (p.variant == 0) {
        dT = kabsch_update(p, active, corr, target, T, cfg.kernel, kscale, where);
      } else {
        Matrix6d H;
        Vector6d b;
        normal_equations(p, active, corr, target, T, cfg.kernel, kscale, H, b);
        const Vector6d x = solve_free_unknowns(H, b, p.free, where);
        dT = se3_exp(x.head<3>(), x.tail<3>());
      }
      T = dT * T;
      if (update_is_small(dT, cfg)) {
        res.converged = true;
        break;
      }
    }
  }
  res.transform = T;
  evaluate_fit(p.src, target, T, cfg.distances.back(), res);
  return res;
}

}  // namespace terraseg::fusion
