// Step 0 of the post-processing: on sparse tiles, ground from the classical
// progressive morphological filter (data/label/ground_filter.hpp) combined
// with model G.
//
// Model G was trained on 10-89 pts/m^2 data; at ~1 pt/m^2 on steep terrain it
// rejects much of the ground (ISPRS samp11: type I error 67-72%), where the
// project's PMF reaches 11% total error. When a tile's density (all points
// per m^2 of occupied 5 m cells, the halo included) is below `max_density`,
// the PMF decides each point and a point is ground when
//   PMF calls it ground and P(ground) >= p_reject, or
//   G calls it ground with P(ground) >= p_keep.
// Points that leave the ground class take model S's building/tree decision
// (P(building | non-ground) >= 0.5), points that join it become ground.
// The PMF is the whole cloud's when the runner could build it (files whose
// bounding-box density is below max_density and whose 1 m raster has at most
// whole_cloud_max_cells cells: one extra streamed pass, stream_pmf_raster);
// otherwise it runs on the tile's points (core + halo), which loses the
// context of the larger opening windows near the tile edges.
// Denser tiles are left to G alone (nothing changes there). On the tiles where
// the filter ran, the floating-ground test of step 1 is skipped (the filter
// already judged every point against its own terrain surface; the 16 m
// opening of step 1 sinks below steep slopes and rejected the filter's ground).
#pragma once
#include <cstdint>

#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"
#include "data/label/ground_filter.hpp"

namespace terraseg {

struct PointLabels;
class PointReader;

struct GroundHybridConfig {
  // Off by default: it meets the PMF on the ISPRS samples but lowers ground F1 on the sparse
  // 0.3 pts/m^2 file and Toronto (experiments/ground_hybrid.sh, RESULTS.md ## Generalisation).
  bool enabled = false;
  double max_density = 5.0;
  double p_keep = 0.95;
  double p_reject = 0.0;
  int64_t whole_cloud_max_cells = 25000000;
  PmfConfig pmf;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "on sparse tiles, combine model G's ground with the classical PMF ground filter");
    v("max_density", max_density,
      "pts/m^2 (all points per m^2 of occupied 5 m cells of the tile): only tiles below this use the filter",
      config::in_range<double>(0.0, 1e6));
    v("p_keep", p_keep, "points G calls ground with P(ground) >= this stay ground whatever the filter says",
      config::in_range<double>(0.0, 1.0));
    v("p_reject", p_reject, "points the filter calls ground stay non-ground when P(ground) < this",
      config::in_range<double>(0.0, 1.0));
    v("whole_cloud_max_cells", whole_cloud_max_cells,
      "largest PMF raster (cells of pmf.cell_size) built over the whole cloud (8 bytes per cell); larger sparse "
      "files run the filter per tile",
      config::in_range<int64_t>(0, 400000000));
    v.section("pmf", pmf, "the progressive morphological filter (metres)");
  }
};

// Points per m^2 of the occupied `cell` x `cell` m cells of a cloud in metres (0 when empty).
double occupied_cell_density(const PointCloud& cloud, double cell);

// True when the tile is below max_density and the filter ran; *changed = points whose label changed.
// whole: the whole cloud's PMF raster in world metres (cloud.origin + xyz), or null (per-tile PMF).
bool ground_hybrid(const PointCloud& cloud, PointLabels& pl, const GroundHybridConfig& cfg, const PmfRaster* whole,
                   uint64_t* changed);

// Whether the runner should build the whole-cloud raster for an input, and then the raster itself:
// one streamed pass (the reader is rewound); bounds in the input's units, mxy/mz metres per unit.
bool wants_whole_cloud_pmf(const GroundHybridConfig& cfg, uint64_t points, const Eigen::Vector3d& bmin,
                           const Eigen::Vector3d& bmax, double mxy);
PmfRaster stream_pmf_raster(PointReader& reader, const Eigen::Vector3d& bmin, const Eigen::Vector3d& bmax, double mxy,
                            double mz, const PmfConfig& cfg, size_t chunk_points);

}  // namespace terraseg
