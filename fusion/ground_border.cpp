#include "fusion/ground_border.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <unordered_map>

#include "data/geom/neighbors.hpp"

namespace terraseg::fusion {

struct GroundSurface::Index {
  PointKdTree<2> tree;
  explicit Index(const std::vector<Eigen::Vector2d>& p) : tree(p) {}
};

GroundSurface::GroundSurface(const std::vector<Eigen::Vector3d>& ground, int neighbours, double max_radius)
    : pts_(ground), k_(neighbours), max_radius_(max_radius) {
  xy_.reserve(ground.size());
  z_.reserve(ground.size());
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const auto& p : ground) {
    xy_.emplace_back(p.x(), p.y());
    z_.push_back(p.z());
    lo = lo.cwiseMin(xy_.back());
    hi = hi.cwiseMax(xy_.back());
  }
  index_ = std::make_unique<Index>(xy_);
  if (!ground.empty()) {
    Eigen::Vector2d e = (hi - lo).cwiseMax(Eigen::Vector2d(1, 1));
    spacing_ = std::sqrt(e.x() * e.y() / double(ground.size()));
  }
}
GroundSurface::~GroundSurface() = default;

bool GroundSurface::height(double x, double y, double& z) const {
  if (xy_.size() < 3) return false;
  const size_t k = size_t(k_);
  size_t idx[256];
  double d2[256];
  size_t n = index_->tree.knn(Eigen::Vector2d(x, y), std::min<size_t>(k, 256), idx, d2);
  const double r2 = max_radius_ > 0 ? max_radius_ * max_radius_ : 1e300;
  size_t m = 0;
  while (m < n && d2[m] <= r2) ++m;
  if (m < 3) return false;
  // Least-squares plane z = a + b dx + c dy (centred on the query), inverse-distance weighted lightly.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  double zsum = 0;
  for (size_t i = 0; i < m; ++i) {
    const Eigen::Vector2d& p = xy_[idx[i]];
    Eigen::Vector3d row(1, p.x() - x, p.y() - y);
    A += row * row.transpose();
    b += row * z_[idx[i]];
    zsum += z_[idx[i]];
  }
  Eigen::LDLT<Eigen::Matrix3d> ldlt(A);
  Eigen::Vector3d c = ldlt.solve(b);
  // Degenerate (collinear) neighbourhoods fall back to the mean height.
  double cond = A.diagonal().tail<2>().minCoeff();
  if (!c.allFinite() || ldlt.info() != Eigen::Success || cond < 1e-6 * double(m)) {
    z = zsum / double(m);
    return true;
  }
  z = c[0];
  return true;
}

namespace {
// Which points a cell keeps when it holds more than max_per_cell: an even
// stride through the cell's points in their order (all of them when
// max_per_cell is 0 or the cell holds no more). keys[i]: point i's cell.
std::vector<uint8_t> thin_per_cell(const std::vector<int64_t>& keys, size_t max_per_cell) {
  std::vector<uint8_t> use(keys.size(), 1);
  if (max_per_cell == 0) return use;
  std::unordered_map<int64_t, std::pair<size_t, size_t>> seen;  // key -> (count, visited)
  for (int64_t k : keys) ++seen[k].first;
  for (size_t i = 0; i < keys.size(); ++i) {
    auto& [count, visited] = seen[keys[i]];
    if (count > max_per_cell) use[i] = (visited + 1) * max_per_cell / count > visited * max_per_cell / count;
    ++visited;
  }
  return use;
}
}  // namespace

std::vector<GroundDiff> ground_differences(const std::vector<Eigen::Vector3d>& uav_ground, const GroundSurface& city,
                                           const Footprint& fp, double cell, size_t max_per_cell) {
  struct Acc {
    double sx = 0, sy = 0;
    std::vector<double> gaps;
  };
  std::vector<int64_t> keys(uav_ground.size());  // each point's cell
  for (size_t i = 0; i < keys.size(); ++i) {
    const int64_t ci = int64_t(std::floor(uav_ground[i].x() / cell)), cj = int64_t(std::floor(uav_ground[i].y() / cell));
    keys[i] = (ci << 32) ^ (cj & 0xffffffff);
  }
  const std::vector<uint8_t> use = thin_per_cell(keys, max_per_cell);
  std::vector<double> gap(uav_ground.size(), std::nan(""));
#pragma omp parallel for schedule(static)
  for (long i = 0; i < long(uav_ground.size()); ++i) {
    const auto& p = uav_ground[size_t(i)];
    double z;
    if (use[size_t(i)] && city.height(p.x(), p.y(), z)) gap[size_t(i)] = p.z() - z;
  }
  std::unordered_map<int64_t, Acc> cells;
  for (size_t i = 0; i < uav_ground.size(); ++i) {
    if (!std::isfinite(gap[i])) continue;
    Acc& a = cells[keys[i]];
    a.sx += uav_ground[i].x();
    a.sy += uav_ground[i].y();
    a.gaps.push_back(gap[i]);
  }
  std::vector<std::pair<int64_t, GroundDiff>> out;
  out.reserve(cells.size());
  for (auto& [k, a] : cells) {
    GroundDiff d;
    d.count = int(a.gaps.size());
    d.x = a.sx / d.count;
    d.y = a.sy / d.count;
    size_t m = a.gaps.size() / 2;
    std::nth_element(a.gaps.begin(), a.gaps.begin() + m, a.gaps.end());
    d.gap = a.gaps[m];
    if (a.gaps.size() % 2 == 0) {
      double lo = *std::max_element(a.gaps.begin(), a.gaps.begin() + m);
      d.gap = 0.5 * (d.gap + lo);
    }
    d.border_distance = fp.signed_distance(d.x, d.y);
    out.emplace_back(k, d);
  }
  std::sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::vector<GroundDiff> r;
  r.reserve(out.size());
  for (auto& o : out) r.push_back(o.second);
  return r;
}

SeamGapStats gap_stats(const std::vector<double>& gaps) {
  SeamGapStats s;
  s.cells = gaps.size();
  if (gaps.empty()) return s;
  std::vector<double> a(gaps.size());
  double sum = 0, ssum = 0;
  for (size_t i = 0; i < gaps.size(); ++i) {
    a[i] = std::abs(gaps[i]);
    sum += a[i];
    ssum += gaps[i];
  }
  std::sort(a.begin(), a.end());
  auto q = [&](double f) {
    double pos = f * double(a.size() - 1);
    size_t i = size_t(std::floor(pos));
    size_t j = std::min(i + 1, a.size() - 1);
    return a[i] + (pos - double(i)) * (a[j] - a[i]);
  };
  s.mean = sum / double(a.size());
  s.signed_mean = ssum / double(a.size());
  s.median = q(0.5);
  s.p95 = q(0.95);
  s.max = a.back();
  return s;
}

SeamGapStats seam_gap(const std::vector<GroundDiff>& diffs, double band_width) {
  std::vector<double> g;
  for (const auto& d : diffs)
    if (d.border_distance >= 0 && d.border_distance <= band_width) g.push_back(d.gap);
  return gap_stats(g);
}

Eigen::Matrix4d zero_xy_translation(const Eigen::Matrix4d& T, const Eigen::Vector3d& centroid) {
  Eigen::Matrix4d Z = T;
  Z(0, 3) = 0;
  Z(1, 3) = 0;
  Eigen::Matrix4d A = Eigen::Matrix4d::Identity(), B = Eigen::Matrix4d::Identity();
  A.block<3, 1>(0, 3) = centroid;
  B.block<3, 1>(0, 3) = -centroid;
  return A * Z * B;
}

double resolve_cell(const GroundBorderConfig& cfg, const GroundSurface& city) {
  return cfg.cell > 0 ? cfg.cell : std::max(1.0, 2.0 * city.spacing());
}

}  // namespace terraseg::fusion
