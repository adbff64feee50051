// Ground along the border: the city ground surface (local planes through the
// nearest city ground points), UAV-vs-city ground differences per grid cell,
// and the seam-gap statistics (vertical gap between UAV ground and city
// ground in the border band of the footprint).
#pragma once
#include <Eigen/Core>
#include <memory>
#include <vector>

#include "data/core/config.hpp"
#include "fusion/footprint.hpp"

namespace terraseg::fusion {

struct GroundBorderConfig {
  double band_width = 10.0;  // metres: width of the border band inside the footprint
  double cell = 0.0;         // metres: cell of the ground-difference grid (0 = auto from the city ground density)
  int neighbours = 12;       // city ground points per local plane
  double max_radius = 0.0;   // metres: farthest city ground point used (0 = auto: 3 cells)
  int max_points_per_cell = 32;  // city ground points per cell for the field and the verdict's seam (0 = all)
  template <class V>
  void visit(V& v) {
    v("band_width", band_width, "width in metres of the border band inside the UAV footprint (ground ICP and seam gap)",
      config::positive<double>());
    v("cell", cell, "cell size in metres of the ground-difference grid (0 = auto: max(1, 2 x city ground spacing))",
      config::non_negative<double>());
    v("neighbours", neighbours, "city ground points per local plane of the city ground surface", config::in_range<int>(3, 200));
    v("max_radius", max_radius, "farthest city ground point (xy metres) a surface height may use (0 = auto: 3 cells)",
      config::non_negative<double>());
    v("max_points_per_cell", max_points_per_cell,
      "city ground points per grid cell used against the UAV ground surface (seam field, the verdict's seam); a denser "
      "cell uses an even stride of that many (0 = all)",
      config::in_range<int>(0, 1000000));
  }
};

// Height of the city ground at (x, y) from a plane through its nearest ground points.
class GroundSurface {
 public:
  GroundSurface(const std::vector<Eigen::Vector3d>& ground, int neighbours, double max_radius);
  ~GroundSurface();
  // False when fewer than 3 ground points lie within max_radius.
  bool height(double x, double y, double& z) const;
  size_t size() const { return pts_.size(); }
  // Mean xy spacing of the ground points over their bounding box (sqrt(area / n)).
  double spacing() const { return spacing_; }
  void set_max_radius(double r) { max_radius_ = r; }

 private:
  struct Index;
  std::vector<Eigen::Vector2d> xy_;
  std::vector<double> z_;
  std::vector<Eigen::Vector3d> pts_;
  std::unique_ptr<Index> index_;
  int k_;
  double max_radius_;
  double spacing_ = 1;
};

// One grid cell of UAV ground with a city ground height under it.
struct GroundDiff {
  double x = 0, y = 0;   // mean xy of the UAV ground points in the cell
  double gap = 0;        // median over the cell of (UAV z - city ground height), metres
  double border_distance = 0;  // signed distance to the footprint boundary (> 0 inside)
  int count = 0;
};

// Per-cell ground differences of UAV ground (any frame shared with the surface).
// max_per_cell > 0: a cell with more points uses an even stride of that many of
// them (dense clouds: the median of a cell barely moves, the cost falls).
std::vector<GroundDiff> ground_differences(const std::vector<Eigen::Vector3d>& uav_ground, const GroundSurface& city,
                                           const Footprint& fp, double cell, size_t max_per_cell = 0);

struct SeamGapStats {
  size_t cells = 0;
  double mean = 0, median = 0, p95 = 0, max = 0;  // of |gap|
  double signed_mean = 0;
  bool valid() const { return cells > 0; }
};
// Statistics over the cells whose border_distance is in [0, band_width].
SeamGapStats seam_gap(const std::vector<GroundDiff>& diffs, double band_width);
// Statistics over all cells (whole overlap).
SeamGapStats gap_stats(const std::vector<double>& gaps);

// Step 5 of the published workflow: `T` is the border-ground ICP result in a
// frame centred on `centroid` (the band's centroid); its x and y translation
// are set to zero there and the result is returned in the outer frame.
Eigen::Matrix4d zero_xy_translation(const Eigen::Matrix4d& T, const Eigen::Vector3d& centroid);

// Resolved cell size: cfg.cell, or max(1, 2 x the surface's spacing).
double resolve_cell(const GroundBorderConfig& cfg, const GroundSurface& city);

}  // namespace terraseg::fusion
