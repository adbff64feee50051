// The non-rigid vertical correction: a smooth field dz(x, y) over the UAV
// footprint, a uniform bicubic B-spline surface fitted by regularised least
// squares (thin-plate energy on the control net) to ground differences
// (city ground minus UAV ground), robustly (iteratively reweighted, Tukey).
// The weight of the thin-plate energy is chosen by spatially blocked
// cross-validation (smoothness_select: cv): ground differences of a sparse or
// noisy city hold little beyond the trend, and a field that follows them only
// carries their noise into the UAV (1-3 cm of z on 0.3-0.7 pts/m2 cities).
// With trend: quadratic, a robust quadratic (a dome or a bend) is fitted
// first and the B-spline only carries what is left, held at 0 on control
// points that no observation reaches: over water or large roofs the field
// follows the trend's curvature. The trend lives in the same coefficients
// (a cubic B-spline reproduces quadratics), so the field's format is unchanged.
// Corrected z = z + field.eval(x, y). Coordinates are those the field was
// fitted in (the pipeline hands out a world-coordinate field).
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "data/core/config.hpp"

namespace terraseg::fusion {

struct SeamFieldConfig {
  bool enabled = true;
  double spacing = 0.0;       // control-point spacing in metres; 0 = auto (footprint size / 10, in [4, 50])
  double smoothness = 0.1;    // weight of the thin-plate energy against the data term (smoothness_select: the smallest tried)
  std::string smoothness_select = "cv";  // cv | fixed: smoothness chosen by spatially blocked cross-validation, or as given
  int cv_folds = 5;           // smoothness_select cv: folds (blocks of control cells dealt to folds)
  int cv_steps = 3;           // smoothness_select cv: candidates smoothness x 10^(k/2), k = 0 .. cv_steps - 1
  double border_weight = 4.0; // weight of observations in the border band relative to the interior
  int robust_iterations = 5;  // IRLS rounds (Tukey weights, scale from the MAD)
  double min_outlier_threshold = 0.10;  // metres: residuals below this are never down-weighted
  std::string trend = "quadratic";     // quadratic | none: low-order trend fitted first, the B-spline on what is left
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "fit and apply the non-rigid vertical field");
    v("spacing", spacing, "B-spline control-point spacing in metres (0 = auto: footprint size / 10, clamped to [4, 50])",
      config::non_negative<double>());
    v("smoothness", smoothness,
      "weight of the thin-plate bending energy (larger = smoother field); with smoothness_select cv the smallest "
      "weight tried",
      config::positive<double>());
    v("smoothness_select", smoothness_select,
      "how the bending weight is chosen: cv (spatially blocked cross-validation of the ground differences over "
      "smoothness x 10^(k/2), k < cv_steps: sparse or noisy ground, which the field would only fit the noise of, gives "
      "the smoother field; ground that holds a real warp the sharper one) or fixed (smoothness as given)",
      config::one_of({"cv", "fixed"}));
    v("cv_folds", cv_folds, "smoothness_select cv: number of folds (blocks of 2 x 2 control cells are dealt to the folds)",
      config::in_range<int>(2, 20));
    v("cv_steps", cv_steps,
      "smoothness_select cv: number of bending weights tried, half a decade apart from smoothness up (3: up to 10 x "
      "smoothness; stiffer fields no longer follow the border band, where the seam is judged)",
      config::in_range<int>(1, 20));
    v("border_weight", border_weight, "weight of ground differences in the border band relative to interior ones",
      config::positive<double>());
    v("robust_iterations", robust_iterations, "iteratively reweighted rounds that down-weight outliers (changes, misclassified ground)",
      config::in_range<int>(1, 50));
    v("min_outlier_threshold", min_outlier_threshold, "metres; residuals below this are never treated as outliers",
      config::positive<double>());
    v("trend", trend,
      "low-order trend fitted (robustly) before the B-spline, which then carries only what is left and is held at 0 "
      "where no observation reaches: quadratic (a dome or a bend, as lens or boresight errors give; where there is no "
      "ground, e.g. water under a bridge, the field follows its curvature instead of extrapolating linearly) or none "
      "(the B-spline alone)",
      config::one_of({"quadratic", "none"}));
  }
};

// One ground-difference observation: at (x, y), the field should be `value`.
struct FieldObservation {
  double x = 0, y = 0, value = 0, weight = 1;
};

class SeamField {
 public:
  SeamField() = default;
  // Field over [x0, x0 + nx_cells*spacing] x [y0, ...]; coefficients zero.
  SeamField(double x0, double y0, double spacing, int nx_cells, int ny_cells);

  bool empty() const { return coeff_.empty(); }
  // dz at (x, y); outside the grid the value at the nearest grid point; 0 when empty.
  double eval(double x, double y) const;
  // The same field expressed in coordinates shifted by (dx, dy): new(x + dx, y + dy) = old(x, y).
  SeamField shifted(double dx, double dy) const;

  double x0() const { return x0_; }
  double y0() const { return y0_; }
  double spacing() const { return spacing_; }
  int nx_cells() const { return nx_; }
  int ny_cells() const { return ny_; }
  // Control coefficients, (nx_cells + 3) * (ny_cells + 3), row-major in y.
  std::vector<double>& coefficients() { return coeff_; }
  const std::vector<double>& coefficients() const { return coeff_; }

 private:
  double x0_ = 0, y0_ = 0, spacing_ = 1;
  int nx_ = 0, ny_ = 0;
  std::vector<double> coeff_;
};

struct FieldFitStats {
  size_t observations = 0;
  size_t outliers = 0;      // weight ~0 after the last round
  double spacing = 0;
  int grid_x = 0, grid_y = 0;
  double smoothness = 0;    // the bending weight used (chosen by cross-validation or as configured)
  double rms_residual = 0;  // inlier residual after fit, metres
  double min_dz = 0, max_dz = 0;  // over the observations
};

// Fits a field covering [min, max] (grown by one spacing) to the observations.
// Throws terraseg::Error when there are no observations.
SeamField fit_seam_field(const std::vector<FieldObservation>& obs, const Eigen::Vector2d& min,
                         const Eigen::Vector2d& max, const SeamFieldConfig& cfg, FieldFitStats* stats = nullptr);

}  // namespace terraseg::fusion
