// Merge: one source per place. City points inside the UAV footprint are
// removed; an optional blend band keeps city points just inside the footprint
// edge where the UAV has no point nearby (ragged UAV borders).
#pragma once
#include <Eigen/Core>
#include <vector>

#include "data/core/config.hpp"
#include "fusion/footprint.hpp"

namespace terraseg::fusion {

struct MergeConfig {
  double blend_width = 0.0;   // metres inside the footprint edge where city points may stay (0 = none)
  double blend_radius = 1.0;  // metres: a city point in the band stays when no UAV point is this close in xy
  template <class V>
  void visit(V& v) {
    v("blend_width", blend_width, "width in metres of the blend band inside the footprint edge (0 = remove every city point inside)",
      config::non_negative<double>());
    v("blend_radius", blend_radius, "in the blend band, a city point stays when no UAV point lies within this xy distance",
      config::positive<double>());
  }
};

struct MergeStats {
  size_t city_points = 0, city_kept = 0, city_removed = 0, city_kept_in_blend = 0, uav_points = 0;
};

// Indices of city points to keep (ascending). `city` and `uav` share the frame of `fp`.
std::vector<size_t> city_points_to_keep(const std::vector<Eigen::Vector3d>& city, const std::vector<Eigen::Vector3d>& uav,
                                        const Footprint& fp, const MergeConfig& cfg, MergeStats* stats = nullptr);

}  // namespace terraseg::fusion
