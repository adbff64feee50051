// Says whether a fusion can be trusted: quality figures measured on the final
// result (overlap with the city, point-to-plane residuals, seam gap, size of
// the non-rigid field, how well the geometry pins x/y, how distinct the
// global search's peak was) and a verdict computed from them:
//   ok       every figure within its `ok` threshold;
//   suspect  some figure beyond its `ok` threshold but none beyond `failed`;
//   failed   some figure beyond its `failed` threshold.
// The thresholds are options (configs/fuse.yaml, section quality); the
// defaults and how they were chosen are documented in experiments/RESULTS.md
// ("Fusion robustness").
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "data/core/config.hpp"

namespace terraseg::fusion {

class IcpTarget;
class SeamField;
struct SeamGapStats;

struct QualityConfig {
  double overlap_distance = 0.0;     // metres; 0 = auto: max(1, 2.5 x city ground spacing)
  double overlap_ok = 0.95;          // fraction of UAV points with city geometry within overlap_distance
  double overlap_failed = 0.80;
  double residual_ok = 0.08;         // metres: median point-to-plane residual of the overlapping UAV points ...
  double residual_ok_per_spacing = 0.10;  // ... plus this times the city point spacing (sparse cities: coarser normals)
  double residual_failed = 0.50;
  double seam_p95_ok = 0.30;         // metres: p95 over the border-band cells of |city ground - corrected UAV ground surface|
  double seam_p95_failed = 0.75;
  double field_support_ok = 1.0;     // field observations per B-spline control point below which the field is under-determined
  double field_bound = 2.5;          // metres: largest |dz| the non-rigid field may reach (ok); 2x = failed
  double xy_constraint_ok = 0.05;    // sqrt of the smallest eigenvalue of mean(n_xy n_xy^T): 0 = x/y unobservable
  double ambiguity_ok = 0.98;        // global search: best score / best score of a distinct pose (1 = no distinct peak)
  template <class V>
  void visit(V& v) {
    v("overlap_distance", overlap_distance,
      "metres: a corrected UAV point overlaps the city when a city point lies this close (0 = auto: max(1, 2.5 x city ground spacing))",
      config::non_negative<double>());
    v("overlap_ok", overlap_ok, "overlap ratio (fraction of UAV points overlapping the city) at or above which the overlap is ok",
      config::in_range<double>(0, 1));
    v("overlap_failed", overlap_failed, "overlap ratio below which the fusion failed", config::in_range<double>(0, 1));
    v("residual_ok", residual_ok,
      "metres: median point-to-plane residual (overlapping UAV points vs the city) at or below which it is ok, plus "
      "residual_ok_per_spacing x the city point spacing",
      config::positive<double>());
    v("residual_ok_per_spacing", residual_ok_per_spacing,
      "added to residual_ok per metre of city point spacing (the normals of a sparse city are coarser)",
      config::non_negative<double>());
    v("residual_failed", residual_failed, "metres: median point-to-plane residual above which the fusion failed",
      config::positive<double>());
    v("seam_p95_ok", seam_p95_ok, "metres: final seam p95 (per border-band cell, the median of city ground z minus the corrected UAV ground surface) at or below which the seam is ok", config::positive<double>());
    v("seam_p95_failed", seam_p95_failed, "metres: final seam p95 (as seam_p95_ok) above which the fusion failed", config::positive<double>());
    v("field_bound", field_bound, "metres: largest |dz| of the non-rigid field that is ok; above twice this the fusion failed",
      config::positive<double>());
    v("field_support_ok", field_support_ok,
      "ground-difference observations per control point of the non-rigid field below which the field is suspect "
      "(under-determined: the smoothness term, not the data, shapes it)",
      config::non_negative<double>());
    v("xy_constraint_ok", xy_constraint_ok,
      "x/y constraint (sqrt of the smallest eigenvalue of the mean horizontal normal outer product) below which x/y is "
      "poorly observed (suspect: flat ground cannot fix a horizontal offset)",
      config::non_negative<double>());
    v("ambiguity_ok", ambiguity_ok,
      "global search ambiguity (best score / best score of a pose at least 2 cells or 3 degrees away) above which the "
      "coarse pose is suspect (repetitive or featureless terrain)",
      config::in_range<double>(0, 1));
  }
};

// One figure with its value and what the thresholds made of it.
struct QualityFigure {
  std::string name;
  double value = 0;
  double ok = 0, failed = 0;   // thresholds (failed = NaN: the figure can only make a fusion suspect)
  bool higher_is_better = false;
  std::string verdict;         // ok | suspect | failed
  std::string meaning;         // one line for the report
};

struct Quality {
  double city_spacing = 1;      // mean xy spacing of the city points near the UAV, metres
  double overlap_distance = 0;
  size_t points = 0;            // UAV points tested
  double overlap_ratio = 0;
  double residual_median = 0, residual_p90 = 0;  // point-to-plane, metres, over the overlapping points
  double xy_constraint = 0;
  double field_max_abs_dz = 0;
  double field_support = 0;     // observations per control point (0 when no field)
  bool has_field = false;
  double seam_p95 = 0;
  bool seam_valid = false;
  double ambiguity = 0;         // global search (0 when the search did not run)
  bool has_ambiguity = false;
  std::vector<QualityFigure> figures;
  std::string verdict = "failed";
  std::vector<std::string> reasons;  // one line per figure that is not ok
};

// Overlap, residuals and x/y constraint of the corrected UAV points (local
// frame shared with `city`) against the city points and their normals.
void measure_overlap(const std::vector<Eigen::Vector3d>& corrected_uav, const IcpTarget& city, int normal_neighbours,
                     double overlap_distance, Quality& q);
// Fills figures, verdict and reasons from the measured values.
void judge(Quality& q, const QualityConfig& cfg);

}  // namespace terraseg::fusion
