// Global coarse alignment, before the ICP stages: georeferencing leaves the
// UAV tens of metres, several degrees and metres in height off, beyond the
// reach of ICP. Both clouds are rasterised into surface-height grids (highest
// point per cell: roofs, trees, terrain) and every pose of a grid of yaws x
// horizontal shifts is scored by how well the UAV grid fits the city grid,
// with the vertical offset taken as the mean height difference:
//   score = mean over the matched cells of min((d - mean d)^2, tau^2),  d = city z - UAV z
// (a truncated variance: changes and trees count at most tau^2). The best
// pose of a coarse search (cell `cell`, yaw step `yaw_step_deg`) is refined on
// a grid of half the cell and a third of the yaw step around it.
// `ambiguity` = best score / best score of a pose at least 2 coarse cells or
// 3 degrees away from it: near 1 when the terrain offers no distinct fit
// (flat or repetitive), which the quality verdict reports.
#pragma once
#include <Eigen/Core>
#include <string>
#include <vector>

#include "data/core/config.hpp"

namespace terraseg::fusion {

struct GlobalConfig {
  bool enabled = true;
  double max_offset_xy = 30.0;  // metres searched each way in x and y
  double max_offset_z = 10.0;   // metres: poses needing a larger vertical offset are not considered
  double max_yaw_deg = 15.0;    // degrees searched each way
  double yaw_step_deg = 1.5;    // coarse yaw step
  double cell = 0.0;            // coarse grid cell in metres; 0 = auto: max(3, 2.5 x city point spacing)
  double tau = 1.5;             // metres: truncation of the height residual in the score
  double min_coverage = 0.5;    // a pose counts only when this fraction of UAV cells lands on city cells
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "run the global search (surface-height grid correlation over yaw and x/y shift) before ICP");
    v("max_offset_xy", max_offset_xy, "metres searched each way in x and y", config::non_negative<double>());
    v("max_offset_z", max_offset_z, "metres: the largest vertical offset a pose may need", config::positive<double>());
    v("max_yaw_deg", max_yaw_deg, "degrees of yaw searched each way", config::in_range<double>(0, 180));
    v("yaw_step_deg", yaw_step_deg, "yaw step of the coarse search in degrees (the refinement uses a third of it)",
      config::positive<double>());
    v("cell", cell, "coarse grid cell in metres (0 = auto: max(3, 2.5 x city point spacing)); the refinement uses half",
      config::non_negative<double>());
    v("tau", tau, "metres: height residuals are truncated at this in the score", config::positive<double>());
    v("min_coverage", min_coverage, "fraction of UAV grid cells that must land on city cells for a pose to count",
      config::in_range<double>(0.01, 1));
  }
};

struct GlobalResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // local frame: UAV -> city
  double yaw_deg = 0, dx = 0, dy = 0, dz = 0;
  double score = 0;          // truncated variance of the best pose, m^2
  double identity_score = 0; // the same at the georeferenced pose (NaN when it has too little coverage)
  double ambiguity = 1;
  double cell = 0;           // coarse cell used
  size_t uav_cells = 0, poses = 0;
};

// `uav` and `city` in the same local frame; `city` may be restricted to the
// neighbourhood of the UAV. Throws terraseg::Error(where, ...) when no pose
// has enough coverage (the clouds do not overlap within the search range).
GlobalResult global_search(const std::vector<Eigen::Vector3d>& uav, const std::vector<Eigen::Vector3d>& city,
                           const GlobalConfig& cfg, const std::string& where);

}  // namespace terraseg::fusion
