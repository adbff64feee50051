// terraseg-prepare: point clouds -> voxel tiles in an HDF5 tile store.
//
// All inputs form ONE scene (their union bounding box; tiles without points
// are not written). For every rotation r in 0..rotations-1 the points are
// rotated by r * 360/rotations degrees about the vertical axis through the
// scene centre (centre of the union box, world metres), then tiled and
// voxelized (data/voxel.hpp). Optional random thinning (density
// augmentation): per (rotation, tile), with probability thin_probability, only
// a fraction f (log-uniform in [thin_keep_min, thin_keep_max]) of the points
// is kept; decisions are hashes of (seed, point index, rotation, tile), so the
// result is deterministic and independent of chunking and threads.
//
// Bounded memory: when the scene does not fit in max_points_in_memory, a
// streamed pass counts points per tile row for every rotation; rows are grouped
// into bands of at most max_points_in_memory points (incl. halo copies); ONE
// more streamed pass writes every point, rotated, to a scratch file per band
// it belongs to (under TMPDIR, removed at the end), and each band is then
// produced from its own file. Memory is O(band), not O(scene), and the inputs
// are decoded 3 times (scan, count, bucket) whatever rotations x bands; the
// tiles are the same, in the same order, as when everything is in memory.
//
// Shards: shard_inputs() cuts the input list into N contiguous runs balanced by
// point count (from the headers), so N jobs write N stores (terraseg-prepare
// --shard I/N); each shard is a scene of its own.
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/core/config.hpp"
#include "data/tiles/voxel.hpp"

namespace terraseg {

struct PrepareConfig {
  VoxelConfig voxel;
  int rotations = 6;  // k: copies at 0, 360/k, 2*360/k, ... degrees (6 = 60 degree steps)
  double thin_probability = 0.0;
  double thin_keep_min = 0.05;
  double thin_keep_max = 1.0;
  int64_t seed = 1;
  std::string class_map;  // YAML class map file ("" = default map of ../shared/data/README.md)
  int64_t max_points_in_memory = 20000000;
  int64_t chunk_points = 1000000;
  int64_t min_core_points = 1;  // tiles with fewer points in their core are skipped
  template <class V>
  void visit(V& v) {
    v.section("voxel", voxel, "voxel grid and features (data/voxel.hpp)");
    v("rotations", rotations,
      "rotation augmentation: k copies rotated by i*360/k degrees about the vertical axis through the scene centre "
      "(1 = no augmentation; 6 = the published 60 degree steps)",
      config::in_range<int>(1, 360));
    v("thin_probability", thin_probability,
      "density augmentation: probability that a (rotation, tile) copy is randomly thinned", config::in_range(0.0, 1.0));
    v("thin_keep_min", thin_keep_min, "smallest kept fraction of a thinned tile (log-uniform draw)",
      config::in_range(1e-4, 1.0));
    v("thin_keep_max", thin_keep_max, "largest kept fraction of a thinned tile", config::in_range(1e-4, 1.0));
    v("seed", seed, "random seed of the thinning", config::non_negative<int64_t>());
    v("class_map", class_map, "YAML class map (ASPRS codes -> ground/building/tree); empty = default map");
    v("max_points_in_memory", max_points_in_memory,
      "memory bound: most points (incl. halo copies) held at once; rows of tiles are processed in bands",
      config::in_range<int64_t>(1000, int64_t(1) << 40));
    v("chunk_points", chunk_points, "points read per streamed chunk", config::in_range<int64_t>(1000, 100000000));
    v("min_core_points", min_core_points, "skip tiles with fewer points in their core",
      config::in_range<int64_t>(1, int64_t(1) << 40));
  }
};

struct PrepareStats {
  int64_t input_points = 0;   // points in the inputs
  int64_t tile_points = 0;    // core point assignments voxelized (over all rotations, after thinning)
  int64_t tiles = 0, voxels = 0;
  int passes = 0;             // passes over the inputs (scan; when streamed also count and bucket)
  int bands = 0;              // (rotation, row band) groups produced
  // Per rotation: core voxels (halo copies excluded) per label 0 ground, 1 building, 2 tree, 3 ignored.
  std::vector<std::array<int64_t, 4>> class_voxels;
  // Back-projection check over core points with a mapped class: voxel label == point label.
  int64_t backproject_total = 0, backproject_agree = 0;
  double seconds = 0;
  double agreement() const { return backproject_total ? double(backproject_agree) / backproject_total : 0.0; }
};

// The inputs of shard `index` of `count`: a contiguous run of the list, the
// runs balanced by the headers' point counts (each file goes to the shard that
// holds its middle point). Error when the shard gets no file.
std::vector<std::string> shard_inputs(const std::vector<std::string>& inputs, int index, int count);

PrepareStats prepare_tiles(const std::vector<std::string>& inputs, const std::string& output,
                           const PrepareConfig& cfg);

}  // namespace terraseg
