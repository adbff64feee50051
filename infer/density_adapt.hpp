// Voxel size that follows the measured point density, so that the cost of
// the networks follows the points rather than the area.
//
// The 2D U-Net of the checkpoint costs the same per tile whatever the number
// of points in it. At 0.3 pts/m^2 a 0.5 m grid is ~93% empty columns and a
// 1 km^2 file is ~750 tiles of model time. Below `reference_density`, the
// runner voxelizes at the checkpoint's voxel size times a scale s (and so its
// tiles cover s^2 times the area in the same number of voxels):
//   s = sqrt(reference_density / density), floored to steps of `step`,
//   clamped to [1, max_scale]; s < 1 + step keeps the checkpoint's grid.
// A checkpoint trained at one voxel size only (CheckpointMeta::voxel_scales,
// e.g. models/dense_pretrained) is never adapted: s stays 1 (adapt_voxel_size).
// The density is the points per m^2 of occupied `cell` x `cell` m cells
// (one extra streamed pass), measured only when the header's points per m^2
// of the bounding box is below reference_density (denser files cost nothing
// and are unchanged: the occupied density is never below the bounding-box one).
#pragma once
#include <Eigen/Core>
#include <vector>

#include "data/core/config.hpp"

namespace terraseg {

class PointReader;
struct CloudHeader;

struct DensityAdaptConfig {
  // On (2026-12-18): over the 16 region-held-out units of experiments/cross_region.sh, the fold models
  // (trained with coarse copies: voxel_scales [1, 2, 4]) score a mean weighted F1 of 0.782 with it
  // against 0.771 without; sparse/ 0.694 -> 0.892 (RESULTS.md, "Cross-region evaluation").
  bool enabled = true;
  double reference_density = 2.0;  // pts/m^2 at or above which the checkpoint's voxel size is used
  // 2.5, not the recipe's largest trained scale 4: at x4 the fold models lost Savoie (0.06 pts/m^2;
  // 0.965 at x2.5 -> 0.916), and no unit gained (experiments/cross_region_infer_variants.sh).
  double max_scale = 2.5;
  double step = 0.5;
  double cell = 10.0;               // metres
  double scale = 0;                 // > 0: this scale, no measurement
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "voxelize sparse files at a coarser voxel size (cost follows points, not area)");
    v("reference_density", reference_density,
      "pts/m^2 (of occupied cells) at or above which the checkpoint's voxel size is used; below it the voxel "
      "size grows by sqrt(reference_density / density)",
      config::positive<double>());
    v("max_scale", max_scale, "largest voxel size multiplier", config::in_range<double>(1.0, 16.0));
    v("step", step, "the multiplier is floored to multiples of this", config::in_range<double>(0.05, 4.0));
    v("cell", cell, "metres: occupancy cells of the density measurement", config::in_range<double>(0.5, 1000.0));
    v("scale", scale, "fixed voxel size multiplier (0 = from the measured density; 1 = never adapt)",
      config::in_range<double>(0.0, 16.0));
  }
};

struct DensityAdapt {
  double density = 0;      // pts/m^2 of occupied cells (0 when not measured)
  double bbox_density = 0; // pts/m^2 of the bounding box
  double scale = 1;        // voxel size multiplier
  bool measured = false;
  bool single_scale_checkpoint = false;  // a scale was measured but the checkpoint knows one grid only
};

// Points per m^2 of the occupied `cell` x `cell` m cells of a grid over the bounds (in input units;
// mxy: metres per horizontal unit): one streamed pass, then the reader is rewound.
double stream_occupied_density(PointReader& reader, const Eigen::Vector3d& bmin, const Eigen::Vector3d& bmax,
                               double mxy, double cell, size_t chunk_points);
// The scale for a density (pure; see the header comment).
double voxel_scale_for(double density, const DensityAdaptConfig& cfg);

// Decides the scale of one input; may stream it once (then rewinds it).
// bmin/bmax: the input's bounds in its own units; mxy: metres per horizontal unit;
// trained_scales: the checkpoint's voxel_scales (one entry: a measured scale is not applied).
DensityAdapt adapt_voxel_size(PointReader& reader, const CloudHeader& hdr, const Eigen::Vector3d& bmin,
                              const Eigen::Vector3d& bmax, double mxy, const DensityAdaptConfig& cfg,
                              size_t chunk_points, const std::vector<double>& trained_scales);

}  // namespace terraseg
