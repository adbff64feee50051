#include "fusion/quality.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "fusion/icp.hpp"

namespace terraseg::fusion {

namespace {
double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = size_t(q * double(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + long(k), v.end());
  return v[k];
}

// ok / suspect / failed of one value against its thresholds.
QualityFigure figure(const std::string& name, double value, double ok, double failed, bool higher_is_better,
                     const std::string& meaning) {
  QualityFigure f{name, value, ok, failed, higher_is_better, "ok", meaning};
  const bool beyond_ok = higher_is_better ? value < ok : value > ok;
  const bool beyond_failed = std::isfinite(failed) && (higher_is_better ? value < failed : value > failed);
  f.verdict = beyond_failed ? "failed" : beyond_ok ? "suspect" : "ok";
  return f;
}

std::string fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}
}  // namespace

void measure_overlap(const std::vector<Eigen::Vector3d>& uav, const IcpTarget& city, int normal_neighbours,
                     double overlap_distance, Quality& q) {
  const std::vector<Eigen::Vector3d>& normals = city.normals(normal_neighbours);
  std::vector<double> residual(uav.size(), -1.0);
  std::vector<size_t> nearest(uav.size(), 0);
  const double r2 = overlap_distance * overlap_distance;
#pragma omp parallel for schedule(static)
  for (long i = 0; i < long(uav.size()); ++i) {
    size_t j;
    double d2;
    if (city.nearest_within(uav[size_t(i)], r2, j, d2)) {
      residual[size_t(i)] = std::abs(normals[j].dot(uav[size_t(i)] - city.points()[j]));
      nearest[size_t(i)] = j;
    }
  }
  // Horizontal information of the overlapping points: how strongly the
  // surfaces they lie on pin x and y (flat ground: normals vertical, ~0).
  Eigen::Matrix2d info = Eigen::Matrix2d::Zero();
  std::vector<double> inliers;
  inliers.reserve(uav.size());
  for (size_t i = 0; i < uav.size(); ++i) {
    if (residual[i] < 0) continue;
    inliers.push_back(residual[i]);
    const Eigen::Vector2d nxy = normals[nearest[i]].head<2>();
    info += nxy * nxy.transpose();
  }
  q.overlap_distance = overlap_distance;
  q.points = uav.size();
  q.overlap_ratio = uav.empty() ? 0 : double(inliers.size()) / double(uav.size());
  q.residual_median = quantile(inliers, 0.5);
  q.residual_p90 = quantile(inliers, 0.9);
  if (!inliers.empty()) {
    info /= double(inliers.size());
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> es(info);
    q.xy_constraint = std::sqrt(std::max(0.0, es.eigenvalues()(0)));
  }
}

void judge(Quality& q, const QualityConfig& cfg) {
  const double none = std::numeric_limits<double>::quiet_NaN();
  q.figures.clear();
  q.figures.push_back(figure("overlap_ratio", q.overlap_ratio, cfg.overlap_ok, cfg.overlap_failed, true,
                             "fraction of corrected UAV points with a city point within " + fixed(q.overlap_distance, 2) + " m"));
  const double residual_ok = cfg.residual_ok + cfg.residual_ok_per_spacing * q.city_spacing;
  q.figures.push_back(figure("residual_median", q.residual_median, residual_ok, std::max(residual_ok, cfg.residual_failed), false,
                             "median point-to-plane distance (m) of the overlapping UAV points to the city surface"));
  q.figures.push_back(figure("seam_p95", q.seam_valid ? q.seam_p95 : std::numeric_limits<double>::infinity(),
                             cfg.seam_p95_ok, cfg.seam_p95_failed, false,
                             "seam p95 (m) after the last step: per border-band cell, the median of city ground z minus the corrected UAV "
                             "ground surface (infinite: no border ground overlap)"));
  q.figures.push_back(figure("field_max_abs_dz", q.field_max_abs_dz, cfg.field_bound, 2.0 * cfg.field_bound, false,
                             "largest |dz| (m) of the non-rigid field, against its bound field_bound"));
  if (q.has_field)
    q.figures.push_back(figure("field_support", q.field_support, cfg.field_support_ok, none, true,
                               "ground-difference observations per control point of the non-rigid field"));
  q.figures.push_back(figure("xy_constraint", q.xy_constraint, cfg.xy_constraint_ok, none, true,
                             "how well the overlapping surfaces pin x/y (0 = flat: a horizontal offset is unobservable)"));
  if (q.has_ambiguity)
    q.figures.push_back(figure("global_ambiguity", q.ambiguity, cfg.ambiguity_ok, none, false,
                               "global search: best score / best score of a distinct pose (1 = no distinct peak)"));
  q.verdict = "ok";
  q.reasons.clear();
  for (const auto& f : q.figures) {
    if (f.verdict == "ok") continue;
    q.reasons.push_back(f.name + " " + fixed(f.value, 3) + (f.verdict == "failed" ? " beyond the failed threshold " : " beyond the ok threshold ") +
                        fixed(f.verdict == "failed" ? f.failed : f.ok, 3));
    if (f.verdict == "failed")
      q.verdict = "failed";
    else if (q.verdict == "ok")
      q.verdict = "suspect";
  }
}

}  // namespace terraseg::fusion
