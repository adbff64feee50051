// Step 0 of the post-processing: on sparse tiles, ground from the classical
// progressive morphological filter (data/label/ground_filter.hpp) combined
// with model G. On by default (experiments/ground_hybrid.sh,
// experiments/logs/ground_hybrid.txt: the ISPRS figures and the regions it
// does and does not touch).
//
// Model G was trained on 10-89 pts/m^2 data; at ~1 pt/m^2 on steep terrain it
// rejects much of the ground (ISPRS samp11: type I error above 70%), where a
// PMF is near 11% total error. The step runs on a tile when
//   - its density (all points per m^2 of occupied 5 m cells, the halo
//     included) is below `max_density` (denser: G sees enough points, and the
//     filter's windows of at most max_window_size turn large flat roofs into
//     ground: rgb/sample_c, 4 pts/m^2), and
//   - the file's density (same measure, over the whole file, measured in the
//     pass that builds the whole-cloud raster; the tile's own when the filter
//     runs per tile) is at least `min_density` (sparser: the filter's raster
//     is mostly cells filled from their neighbours and its ground is worse
//     than G's: the 0.06 pts/m^2 Savoie tile, sparse/ and Toronto at
//     ~0.4 pts/m^2 gain nothing).
// There the PMF decides each point and a point is ground when
//   PMF calls it ground and P(ground) >= p_reject', or
//   G calls it ground with P(ground) >= p_keep,
// with the agreement gate: p_reject' = p_reject on tiles where G calls
// non-ground at most `veto_max_rejected` of the points the filter calls
// ground (the two roughly agree, so G's confident rejections are objects the
// filter took: low vegetation, roof edges; ISPRS samp12), else 0 (G fails on
// the terrain there: on ISPRS samp11 it rejects most of the filter's ground on
// most tiles, and its low P(ground) does not separate objects from ground).
// Points that leave the ground class take model S's building/tree decision
// (P(building | non-ground) >= 0.5), points that join it become ground.
// The PMF is the whole cloud's when the runner could build it (files whose
// bounding-box density is below max_density and whose raster has at most
// whole_cloud_max_cells cells: one extra streamed pass, stream_pmf_raster);
// otherwise it runs on the tile's points (core + halo), which loses the
// context of the larger opening windows near the tile edges. Its settings
// (`pmf`) are the hybrid's own: a 0.5 m raster and slope 0.3 instead of
// terraseg-annotate's 1 m and 0.5, i.e. more ground accepted on steep slopes,
// whose extra objects the gate removes where G is reliable.
// Denser tiles are left to G alone (nothing changes there). On the tiles where
// the filter ran, the floating-ground test of step 1 is skipped (the filter
// already judged every point against its own terrain surface; the 16 m
// opening of step 1 sinks below steep slopes and rejected the filter's ground).
#pragma once
#include <cstdint>
#include <vector>

#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"
#include "data/label/ground_filter.hpp"

namespace terraseg {

struct PointLabels;
class PointReader;

// The hybrid's filter: terraseg-annotate's PMF on a 0.5 m raster with slope 0.3 (see above).
inline PmfConfig hybrid_pmf_defaults() {
  PmfConfig p;
  p.cell_size = 0.5;
  p.slope = 0.3;
  return p;
}

struct GroundHybridConfig {
  // On by default since the agreement gate and the density band (experiments/ground_hybrid.sh,
  // RESULTS.md ## Generalisation): ISPRS samp11 / samp12 below the project's PMF in the same run.
  bool enabled = true;
  double max_density = 3.0;
  double min_density = 0.7;
  double p_keep = 0.95;
  double p_reject = 0.2;
  double veto_max_rejected = 0.3;
  int64_t whole_cloud_max_cells = 25000000;
  PmfConfig pmf = hybrid_pmf_defaults();
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "on sparse tiles, combine model G's ground with the classical PMF ground filter");
    v("max_density", max_density,
      "pts/m^2 (all points per m^2 of occupied 5 m cells of the tile): only tiles below this use the filter",
      config::in_range<double>(0.0, 1e6));
    v("min_density", min_density,
      "pts/m^2 (same measure, over the whole file when the filter runs on the whole cloud, else the tile's): "
      "sparser inputs are left to model G too (too few points per filter cell to see the terrain)",
      config::in_range<double>(0.0, 1e6));
    v("p_keep", p_keep, "points G calls ground with P(ground) >= this stay ground whatever the filter says",
      config::in_range<double>(0.0, 1.0));
    v("p_reject", p_reject, "points the filter calls ground stay non-ground when P(ground) < this",
      config::in_range<double>(0.0, 1.0));
    v("veto_max_rejected", veto_max_rejected,
      "agreement gate: p_reject applies only on tiles where model G calls non-ground at most this fraction "
      "of the points the filter calls ground (1 = on every tile)",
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
// The point spacing the sparse-aware steps scale their radii by: 1 / sqrt(occupied_cell_density(cloud, 5 m));
// +infinity when the cloud is empty.
double point_spacing(const PointCloud& cloud);

// The agreement gate's statistic: the fraction of the labelled points the filter calls ground
// (pmf[i] = 1) that pl does not call ground (0 when the filter calls none ground).
double rejected_fraction(const PointLabels& pl, const std::vector<uint8_t>& pmf);

// True when the tile is in the density band (min_density: the tile's only when whole is null) and the
// filter ran; *changed = points whose label changed.
// whole: the whole cloud's PMF raster in world metres (cloud.origin + xyz), or null (per-tile PMF).
bool ground_hybrid(const PointCloud& cloud, PointLabels& pl, const GroundHybridConfig& cfg, const PmfRaster* whole,
                   uint64_t* changed);

// Whether the runner should build the whole-cloud raster for an input, and then the raster itself:
// one streamed pass (the reader is rewound); bounds in the input's units, mxy/mz metres per unit.
bool wants_whole_cloud_pmf(const GroundHybridConfig& cfg, uint64_t points, const Eigen::Vector3d& bmin,
                           const Eigen::Vector3d& bmax, double mxy);
// The same pass measures the file's density (points per m^2 of its occupied 5 m cells, in metres),
// which the runner compares with min_density (below it the step is off for the whole file and the
// raster holds the lowest z per cell only: the filter is not run).
struct WholeCloudPmf {
  PmfRaster raster;
  double density = 0;
};
WholeCloudPmf stream_pmf_raster(PointReader& reader, const Eigen::Vector3d& bmin, const Eigen::Vector3d& bmax,
                                double mxy, double mz, const GroundHybridConfig& cfg, size_t chunk_points);

}  // namespace terraseg
