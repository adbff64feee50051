// Post step 4: on sparse tiles, building points among multi-return pulses become tree.
//
// Below a few points per m² a tree crown is one to three returns and a roof a handful, so model S
// has almost no shape to tell them apart, and its building/tree split on such data changes with the
// training seed (regions/pyrenees at 0.05 pts/m² of its bounding box: 0.869 with the seed-1 fold
// model, 0.665 with seed 2, most of its trees called building). The pulse is still telling: one of
// several returns comes from something the laser partly went through. On the shared data 40-99% of
// the tree points are one of several returns and 0-22% of the building points
// (experiments/logs/cross_region_sparse_vegetation.md).
//
// So, on an input below max_density (points per m² of its occupied cells of side `cell`: the whole
// file's for a single input, measured by the runner; each tile's in catalogs), a point the model calls
// building whose `neighbors` nearest non-ground points (itself included, in 3D) are at
// least min_multi_return one of several returns becomes tree, with P(building) lowered to 1 minus
// that fraction. Tiles without return information (photogrammetry, meshes, single-return sensors)
// and denser inputs, where model S sees the shapes and multi-return roof edges are common, are left
// as they are (on the dense Montpellier tiles the same rule costs 0.01-0.03 weighted F1). The file's
// density and not the tile's: regions/pyrenees is a dense patch (15 pts/m² in its busiest tile) in a
// sparse square kilometre, and the rule earns most of its gain in that patch. The decisions use the
// labels from before the step. max_density 5 (any value from 2.1 to 10 gives the same 16 held-out
// units) and the other settings were chosen on the cross-region mean of two training seeds.
#pragma once
#include <cstdint>
#include <vector>

#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct PointLabels;

struct SparseVegetationConfig {
  bool enabled = true;
  double max_density = 5.0;
  double cell = 10.0;
  int neighbors = 16;
  double min_multi_return = 0.5;
  // Not an option: the whole input's density, set by the runner for single files (-1: each tile's).
  double input_density = -1;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled,
      "on sparse tiles, building points whose nearest non-ground points are mostly one of several returns become "
      "tree");
    v("max_density", max_density,
      "pts/m^2 (points per m^2 of the occupied cells of side `cell` of the whole file; of the tile in catalogs): "
      "only sparser inputs are changed",
      config::in_range<double>(0.0, 1e6));
    v("cell", cell, "metres: occupancy cells of the density measurement", config::in_range<double>(0.5, 1000.0));
    v("neighbors", neighbors, "nearest non-ground points (the point itself included) whose returns are counted",
      config::in_range<int>(1, 1000));
    v("min_multi_return", min_multi_return,
      "fraction of those neighbours that must be one of several returns for a building point to become tree",
      config::in_range<double>(0.0, 1.0));
  }
};

struct SparseVegetationReport {
  uint64_t to_tree = 0;  // building points that became tree
  bool ran = false;      // the input was sparse enough and the tile had return information
};

// Coordinates in metres; returns: per point return_bits() (data/tiles/voxel.hpp), or null / a size
// other than the cloud's (no return information: nothing changes).
SparseVegetationReport sparse_vegetation(const PointCloud& cloud, const std::vector<uint8_t>* returns,
                                         PointLabels& pl, const SparseVegetationConfig& cfg);

}  // namespace terraseg
