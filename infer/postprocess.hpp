// Post-processing of per-point predictions, one tile (core + halo) at a time.
//
// Input: the tile's points in metres (PointCloud, rgb optional) and the
// model's per-point outputs (PointLabels): P(ground) from model G and
// P(building | non-ground) from model S, which is evaluated on every voxel,
// so points that a later step takes out of the ground class get model S's
// decision without re-running the network.
//
// Steps, in order, each on/off and configured by its own struct:
//   1. ground_components: ground points in small connected components or
//      floating above the local ground surface become non-ground (S decides
//      building/tree);
//   1b. building_refine: building/tree from planar roof segments and
//      multi-return scatter, where the geometry is confident
//      (infer/building_refine.hpp);
//   2. crf: fully connected CRF smoothing of the building/tree labels
//      (position + colour kernels, mean-field on a permutohedral lattice);
//   3. building_clean: local CRF over the building/tree interface with a
//      strong colour kernel, gathering points near segmented buildings that
//      have a similar colour. Skipped (and reported) without RGB.
//   4. sparse_vegetation: on sparse tiles with return information, building
//      points among mostly multi-return pulses become tree
//      (infer/sparse_vegetation.hpp).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"
#include "infer/building_refine.hpp"
#include "infer/crf.hpp"
#include "infer/ground_hybrid.hpp"
#include "infer/sparse_vegetation.hpp"

namespace terraseg {

struct PointLabels {
  std::vector<uint8_t> label;     // Class (kGround, kBuilding, kTree) or kIgnore = no prediction
  std::vector<float> p_ground;    // model G: P(ground)
  std::vector<float> p_building;  // model S: P(building | non-ground)
  size_t size() const { return label.size(); }
  // label from the probabilities (ground if p_ground >= 0.5, else S's argmax);
  // points with kIgnore stay kIgnore.
  void relabel_from_probs();
};

struct GroundComponentsConfig {
  bool enabled = true;
  double connect_m = 1.0;          // cell size of the connectivity grid (26-neighbour cells connect)
  int min_points = 100;            // components with fewer ground points become non-ground
  bool floating = true;            // also test the height above the local ground surface
  double dtm_cell = 2.0;           // metres, cell of the ground surface (lowest ground point)
  double cell_quantile = 0.5;      // per-cell ground height: this quantile of the cell's ground z
  double dtm_open = 16.0;          // metres, width of the morphological opening of that surface
  // 0.5 m: best mean weighted F1 over two Montpellier TRAINING tiles among
  // {2, 1, 0.5, 0.3, 0.2} (experiments/RESULTS.md, ## Inference); catches low
  // vegetation that model G calls ground.
  double max_height = 0.5;         // metres above the surface beyond which a ground point floats
  // 0.7 since 2026-12-18, chosen on the cross-region mean over 16 held-out units
  // (experiments/cross_region_infer_variants.sh, log experiments/logs/cross_region_floating.md):
  // 0.95 / 0.8 / 0.7 / 0.6 / test off gave 0.809 / 0.820 / 0.824 / 0.825 / 0.823; 0.7 is within
  // 0.001 of the best and loses on 4 units (flat dense cities, where the test earns its keep) where
  // 0.6 loses on 6. The gains are on hilly and steep ground that G is sure of (fr_bridge's river
  // banks 0.795 -> 0.872, regions/pyrenees 0.734 -> 0.869, corsica 0.094 -> 0.157). The previous
  // 0.95 was the best of {1, 0.99, 0.95, 0.9, 0.8} on two Montpellier training tiles
  // (experiments/infer_tune_floating.sh).
  double floating_p_max = 0.7;     // only ground points with P(ground) below this can float (1 = all)
  // Height per metre the opened surface may climb (a cone-shaped structuring element): terrain up to
  // this steep is not cut down, at a tile's upslope border either. 0 = the flat square opening.
  double floating_slope = 0.0;
  // Off: points sampled from a mesh skip the floating test. Their ground is one continuous surface,
  // and the test (tuned on LiDAR) called 4-8% of it non-ground on the synthetic photogrammetric test
  // meshes; without it each of them scored 0.02-0.08 higher (experiments/mesh_colour_compare.sh).
  bool floating_on_meshes = false;
  std::string s_decision = "model";  // "model" (model S output of the point's voxel) or "nearest"
  // Below this point density (all points per m² of occupied 5 m cells, measured per tile) the
  // connectivity cell grows with the point spacing (x sqrt(ref / density)) and min_points shrinks
  // with the density (x density / ref), so that a component means the same ground area at 0.3 and
  // at 30 pts/m². At or above it nothing changes. 0 turns the scaling off.
  double reference_density = 10.0;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "relabel small or floating ground components as non-ground");
    v("reference_density", reference_density,
      "pts/m²: below this measured point density, connect_m grows and min_points shrinks with the point "
      "spacing so that sparse ground is not broken into small components (0 = off)",
      config::in_range<double>(0.0, 1e6));
    v("connect_m", connect_m, "metres: ground points in 26-adjacent cells of this size are connected",
      config::in_range<double>(0.05, 100.0));
    v("min_points", min_points, "ground components with fewer points than this become non-ground",
      config::in_range<int>(0, 100000000));
    v("floating", floating, "also relabel ground points floating above the local ground surface");
    v("dtm_cell", dtm_cell, "metres: cell of the local ground surface",
      config::in_range<double>(0.1, 100.0));
    v("cell_quantile", cell_quantile,
      "quantile of the ground z in a surface cell taken as its height (0 = lowest point, 0.5 = median)",
      config::in_range<double>(0.0, 1.0));
    v("dtm_open", dtm_open,
      "metres: width of the morphological opening of that surface (objects narrower than this are removed)",
      config::in_range<double>(0.0, 1000.0));
    v("max_height", max_height, "metres: a ground point higher than this above the surface floats",
      config::in_range<double>(0.0, 1000.0));
    v("floating_slope", floating_slope,
      "height per metre the opened surface may climb (cone-shaped element): terrain up to this steep is kept, "
      "also at tile borders; 0 = flat square opening",
      config::in_range<double>(0.0, 100.0));
    v("floating_on_meshes", floating_on_meshes,
      "also run the floating test on points sampled from a mesh (a mesh input, or points with face_index)");
    v("floating_p_max", floating_p_max,
      "only ground points that model G calls ground with P(ground) below this can float (1 = every ground point; "
      "lower keeps confident ground on rough terrain)",
      config::in_range<double>(0.0, 1.0));
    v("s_decision", s_decision,
      "building/tree for relabelled points: 'model' = model S's output for the point's voxel (S runs on every "
      "voxel), 'nearest' = label of the nearest non-ground point",
      config::one_of({"model", "nearest"}));
  }
};

struct BuildingCleanConfig {
  bool enabled = true;
  double radius = 2.0;         // metres: interface zone around segmented buildings
  int iterations = 5;
  double w_colour = 3.0;       // weight of the position + colour kernel
  double sigma_pos = 2.0;      // metres
  double sigma_colour = 12.0;  // 8-bit colour units
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "local colour CRF near segmented buildings (skipped without RGB)");
    v("radius", radius, "metres: non-ground points this close to both classes form the local CRF",
      config::in_range<double>(0.1, 100.0));
    v("iterations", iterations, "mean-field iterations", config::in_range<int>(1, 100));
    v("w_colour", w_colour, "weight of the position + colour kernel", config::non_negative<double>());
    v("sigma_pos", sigma_pos, "metres: position std-dev of the kernel", config::positive<double>());
    v("sigma_colour", sigma_colour, "colour std-dev of the kernel (8-bit units)", config::positive<double>());
  }
};

struct PostprocessConfig {
  GroundHybridConfig ground_hybrid;
  GroundComponentsConfig ground_components;
  BuildingRefineConfig building_refine;
  CrfConfig crf;
  BuildingCleanConfig building_clean;
  SparseVegetationConfig sparse_vegetation;
  template <class V>
  void visit(V& v) {
    v.section("ground_hybrid", ground_hybrid, "step 0: classical ground filter combined with model G on sparse tiles");
    v.section("ground_components", ground_components, "step 1: ground connected components");
    v.section("building_refine", building_refine,
              "step 1b: building/tree refinement from planar roof segments and multi-return scatter");
    v.section("crf", crf, "step 2: fully connected CRF smoothing of building/tree");
    v.section("building_clean", building_clean, "step 3: building cleaning by colour (needs RGB)");
    v.section("sparse_vegetation", sparse_vegetation,
              "step 4: building -> tree among multi-return pulses on sparse tiles (needs return numbers)");
  }
};

// What the steps did (summed over tiles by the runner).
struct PostprocessReport {
  uint64_t ground_hybrid = 0;                       // points whose label the classical filter changed
  uint64_t ground_small = 0, ground_floating = 0;  // points relabelled non-ground
  uint64_t refine_to_building = 0, refine_to_tree = 0;  // points step 1b changed
  uint64_t refine_tiles = 0, refine_skipped_sparse = 0;  // tiles step 1b ran on / left to the model
  uint64_t crf_changed = 0;                         // points whose building/tree label changed
  uint64_t clean_changed = 0;
  uint64_t clean_region = 0;                        // points in the local CRFs
  bool clean_skipped_no_rgb = false;
  uint64_t sparse_to_tree = 0, sparse_tiles = 0;   // step 4: points building -> tree, tiles it ran on
  double seconds_hybrid = 0, seconds_ground = 0, seconds_refine = 0, seconds_crf = 0, seconds_clean = 0,
         seconds_sparse = 0;
  void add(const PostprocessReport& o);
};

// The steps on their own (cloud in metres; rgb used only when `use_rgb`).
// Each returns the number of points it changed.
void ground_components(const PointCloud& cloud, PointLabels& pl, const GroundComponentsConfig& cfg,
                       PostprocessReport& rep);
uint64_t crf_smooth(const PointCloud& cloud, bool use_rgb, double rgb_scale, PointLabels& pl,
                    const CrfConfig& cfg);
uint64_t building_clean(const PointCloud& cloud, double rgb_scale, PointLabels& pl,
                        const BuildingCleanConfig& cfg, uint64_t* region_points = nullptr);

// The post-processing for one input: points sampled from a mesh skip the
// floating test unless ground_components.floating_on_meshes.
PostprocessConfig post_for_input(const PostprocessConfig& cfg, bool sampled_from_mesh);

// CPU seconds of the calling thread (step timings that other processes on the cores do not distort).
double thread_cpu_seconds();

// All enabled steps in order. use_rgb: the input has real colour;
// rgb_scale converts stored rgb to 0..255 (1 for 8-bit data, 255/65535 for 16-bit).
// whole_ground: the whole cloud's PMF raster for step 0 (ground_hybrid.hpp), or null.
// returns: per point return bits for steps 1b and 4 (data/tiles/voxel.hpp return_bits), or null.
PostprocessReport postprocess(const PointCloud& cloud, bool use_rgb, double rgb_scale, PointLabels& pl,
                              const PostprocessConfig& cfg, const PmfRaster* whole_ground = nullptr,
                              const std::vector<uint8_t>* returns = nullptr);

}  // namespace terraseg
