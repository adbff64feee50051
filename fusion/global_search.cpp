#include "fusion/global_search.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>

#include "data/core/error.hpp"

namespace terraseg::fusion {

namespace {
// Highest point per cell over the points' bounding box; NaN = empty cell.
struct HeightGrid {
  double x0 = 0, y0 = 0, cell = 1;
  int nx = 0, ny = 0;
  std::vector<float> z;
  HeightGrid(const std::vector<Eigen::Vector3d>& pts, double c) : cell(c) {
    double x1 = -1e300, y1 = -1e300;
    x0 = y0 = 1e300;
    for (const auto& p : pts) {
      x0 = std::min(x0, p.x());
      y0 = std::min(y0, p.y());
      x1 = std::max(x1, p.x());
      y1 = std::max(y1, p.y());
    }
    nx = int(std::floor((x1 - x0) / cell)) + 1;
    ny = int(std::floor((y1 - y0) / cell)) + 1;
    z.assign(size_t(nx) * size_t(ny), std::numeric_limits<float>::quiet_NaN());
    for (const auto& p : pts) {
      float& v = z[index(int((p.x() - x0) / cell), int((p.y() - y0) / cell))];
      if (!(v >= float(p.z()))) v = float(p.z());
    }
  }
  size_t index(int i, int j) const { return size_t(j) * size_t(nx) + size_t(i); }
  // Height of the cell holding (x, y); NaN outside or empty.
  float at(double x, double y) const {
    const double fx = (x - x0) / cell, fy = (y - y0) / cell;
    if (fx < 0 || fy < 0 || fx >= nx || fy >= ny) return std::numeric_limits<float>::quiet_NaN();
    return z[index(int(fx), int(fy))];
  }
  // Filled cells as (centre x, centre y, z) samples.
  std::vector<Eigen::Vector3d> samples() const {
    std::vector<Eigen::Vector3d> s;
    for (int j = 0; j < ny; ++j)
      for (int i = 0; i < nx; ++i)
        if (std::isfinite(z[index(i, j)])) s.emplace_back(x0 + (i + 0.5) * cell, y0 + (j + 0.5) * cell, z[index(i, j)]);
    return s;
  }
};

struct Pose {
  double yaw = 0, dx = 0, dy = 0, dz = 0;
  double score = std::numeric_limits<double>::infinity();
};

struct Scorer {
  const HeightGrid& city;
  const GlobalConfig& cfg;
  size_t min_matched;
  // Truncated variance of d = city z - UAV z over the samples moved by (dx, dy); false when too few match.
  bool score(const std::vector<Eigen::Vector3d>& moved, double dx, double dy, std::vector<double>& d, Pose& p) const {
    d.clear();
    double sum = 0;
    for (const auto& s : moved) {
      const float c = city.at(s.x() + dx, s.y() + dy);
      if (!std::isfinite(c)) continue;
      d.push_back(double(c) - s.z());
      sum += d.back();
    }
    if (d.size() < min_matched) return false;
    const double m0 = sum / double(d.size());
    double m = 0;
    size_t n = 0;
    for (double x : d)
      if (std::abs(x - m0) < cfg.tau) {
        m += x;
        ++n;
      }
    m = n ? m / double(n) : m0;
    if (std::abs(m) > cfg.max_offset_z + cfg.tau) return false;  // tau: room for a bowl's mean
    double ss = 0;
    const double t2 = cfg.tau * cfg.tau;
    for (double x : d) ss += std::min((x - m) * (x - m), t2);
    p.dx = dx;
    p.dy = dy;
    p.dz = m;
    p.score = ss / double(d.size());
    return true;
  }
};

// Every pose of yaws x shifts (centre +- half, in steps), best per yaw kept in `all`.
std::vector<Pose> search(const std::vector<Eigen::Vector3d>& samples, const Eigen::Vector2d& c, const Scorer& sc,
                         const std::vector<double>& yaws, const Eigen::Vector2d& centre, double half, double step) {
  const int ns = int(std::floor(half / step + 1e-9));
  std::vector<Pose> poses;
  std::vector<std::vector<Pose>> per_yaw(yaws.size());
#pragma omp parallel for schedule(dynamic)
  for (long k = 0; k < long(yaws.size()); ++k) {
    const double a = yaws[size_t(k)] * M_PI / 180.0;
    const Eigen::Matrix2d R = Eigen::Rotation2Dd(a).toRotationMatrix();
    std::vector<Eigen::Vector3d> moved(samples.size());
    for (size_t i = 0; i < samples.size(); ++i)
      moved[i] << R * (samples[i].head<2>() - c) + c, samples[i].z();
    std::vector<double> d;
    d.reserve(samples.size());
    for (int iy = -ns; iy <= ns; ++iy)
      for (int ix = -ns; ix <= ns; ++ix) {
        Pose p;
        p.yaw = yaws[size_t(k)];
        if (sc.score(moved, centre.x() + ix * step, centre.y() + iy * step, d, p)) per_yaw[size_t(k)].push_back(p);
      }
  }
  for (auto& v : per_yaw) poses.insert(poses.end(), v.begin(), v.end());
  return poses;
}

const Pose& best_of(const std::vector<Pose>& poses) {
  return *std::min_element(poses.begin(), poses.end(), [](const Pose& a, const Pose& b) { return a.score < b.score; });
}

std::vector<double> yaw_list(double centre, double half, double step) {
  std::vector<double> y;
  const int n = int(std::floor(half / step + 1e-9));
  for (int i = -n; i <= n; ++i) y.push_back(centre + i * step);
  return y;
}

double point_spacing(const std::vector<Eigen::Vector3d>& pts) {
  Eigen::Vector2d lo(1e300, 1e300), hi(-1e300, -1e300);
  for (const auto& p : pts) {
    lo = lo.cwiseMin(p.head<2>());
    hi = hi.cwiseMax(p.head<2>());
  }
  const double area = std::max(1.0, (hi.x() - lo.x()) * (hi.y() - lo.y()));
  return std::sqrt(area / double(std::max<size_t>(1, pts.size())));
}
}  // namespace

GlobalResult global_search(const std::vector<Eigen::Vector3d>& uav, const std::vector<Eigen::Vector3d>& city,
                           const GlobalConfig& cfg, const std::string& where) {
  if (uav.size() < 10 || city.size() < 10) throw Error(where, "too few points for the global search");
  GlobalResult r;
  r.cell = cfg.cell > 0 ? cfg.cell : std::max(3.0, 2.5 * point_spacing(city));
  Eigen::Vector2d c = Eigen::Vector2d::Zero();
  for (const auto& p : uav) c += p.head<2>();
  c /= double(uav.size());

  // Coarse: every yaw step, shifts in steps of one cell.
  HeightGrid city_coarse(city, r.cell);
  std::vector<Eigen::Vector3d> coarse_samples = HeightGrid(uav, r.cell).samples();
  Scorer sc{city_coarse, cfg, size_t(std::ceil(cfg.min_coverage * double(coarse_samples.size())))};
  std::vector<Pose> coarse = search(coarse_samples, c, sc, yaw_list(0, cfg.max_yaw_deg, cfg.yaw_step_deg),
                                    Eigen::Vector2d::Zero(), cfg.max_offset_xy, r.cell);
  if (coarse.empty())
    throw Error(where, "global search: no pose within " + std::to_string(int(cfg.max_offset_xy)) + " m, " +
                           std::to_string(int(cfg.max_yaw_deg)) + " degrees and " + std::to_string(int(cfg.max_offset_z)) +
                           " m puts the UAV over the city (no overlap)");
  const Pose b = best_of(coarse);
  double second = std::numeric_limits<double>::infinity();
  for (const auto& p : coarse)
    if (std::abs(p.dx - b.dx) > 2 * r.cell || std::abs(p.dy - b.dy) > 2 * r.cell || std::abs(p.yaw - b.yaw) > 3.0)
      second = std::min(second, p.score);
  r.ambiguity = std::isfinite(second) && second > 0 ? b.score / second : 1.0;
  {
    std::vector<double> d;
    Pose id;
    r.identity_score = sc.score(coarse_samples, 0, 0, d, id) ? id.score : std::numeric_limits<double>::quiet_NaN();
  }

  // Refinement: half the cell, a third of the yaw step, around the coarse best.
  const double fine = 0.5 * r.cell;
  HeightGrid city_fine(city, fine);
  std::vector<Eigen::Vector3d> fine_samples = HeightGrid(uav, fine).samples();
  Scorer sf{city_fine, cfg, size_t(std::ceil(cfg.min_coverage * double(fine_samples.size())))};
  std::vector<Pose> refined = search(fine_samples, c, sf, yaw_list(b.yaw, cfg.yaw_step_deg, cfg.yaw_step_deg / 3.0),
                                     Eigen::Vector2d(b.dx, b.dy), r.cell, 0.5 * fine);
  const Pose best = refined.empty() ? b : best_of(refined);
  r.yaw_deg = best.yaw;
  r.dx = best.dx;
  r.dy = best.dy;
  r.dz = best.dz;
  r.score = best.score;
  r.uav_cells = coarse_samples.size();
  r.poses = coarse.size() + refined.size();
  // p' = R (p - c) + c + t
  Eigen::Matrix3d R = Eigen::AngleAxisd(best.yaw * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const Eigen::Vector3d c3(c.x(), c.y(), 0), t(best.dx, best.dy, best.dz);
  r.transform.block<3, 3>(0, 0) = R;
  r.transform.block<3, 1>(0, 3) = c3 + t - R * c3;
  return r;
}

}  // namespace terraseg::fusion
