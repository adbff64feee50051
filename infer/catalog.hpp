// A catalog of point-cloud files labelled as one scene (terraseg-infer with
// several --input files, a folder or a glob, and --output-dir).
//
//   build_catalog   the index, from the headers only: per file its extent,
//                   point count and size; one CRS and one set of units for
//                   all (mixed ones are an error naming the two files).
//   context_files   the neighbours whose extent meets the halo band of a
//                   file's tiles (the catalog grid; infer/tile_planner.hpp).
//   assign_shards   a deterministic share of the files per shard, balanced
//                   by points (largest first onto the lightest shard).
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/point_cloud.hpp"
#include "data/tiles/voxel.hpp"

namespace terraseg {

// The integer coordinate grid the catalog's LAS files share (same scale,
// offsets a whole number of steps apart), with the origin a LAS reader
// would pick for the merged file (the centre of the union of the header
// bounds, on the grid). Chunks re-based onto it (rebase_chunk) carry the
// float coordinates and origin the merged file's reader would give, so the
// tiles of a catalog member are bit for bit those of the merged file.
struct CoordinateGrid {
  bool valid = false;
  Eigen::Vector3d scale{1, 1, 1}, offset{0, 0, 0};
  int64_t o[3] = {0, 0, 0};
  Eigen::Vector3d origin{0, 0, 0};  // offset + scale * o (file units)
};
// Re-expresses chunk.xyz relative to grid.origin exactly (integer steps);
// returns false (chunk unchanged) when the chunk is not on the grid.
bool rebase_chunk(PointCloud& chunk, const CoordinateGrid& grid);

struct CatalogFile {
  std::string path;  // as found
  std::string name;  // file name: the output's name
  uint64_t points = 0, bytes = 0;
  Eigen::Vector3d min_m{0, 0, 0}, max_m{0, 0, 0};  // world metres
  Eigen::Vector3d min_u{0, 0, 0}, max_u{0, 0, 0};  // header bounds (file units)
  bool las = false;                                // LAS header scale/offset known
  Eigen::Vector3d scale{1, 1, 1}, offset{0, 0, 0};
};

struct Catalog {
  std::vector<CatalogFile> files;  // sorted by name (names are unique)
  Crs crs;
  Eigen::Vector3d min_m{0, 0, 0}, max_m{0, 0, 0};
  CoordinateGrid grid;
  uint64_t points() const;
  // FNV-1a over the names, point counts and sizes: the same catalog gives the same digest.
  std::string digest() const;
};

// Files, folders (their .las/.laz/.ply files, not recursive) and globs
// (* ? [...] in the last component), as a sorted list without duplicates.
std::vector<std::string> expand_inputs(const std::vector<std::string>& args);
Catalog build_catalog(const std::vector<std::string>& paths);

// Indices of the other files whose extent meets the band of file i's tiles
// (their cores grown by the halo) on `tiling` (the catalog's).
std::vector<size_t> context_files(const Catalog& cat, size_t i, const Tiling& tiling);

struct Shard {
  int index = 0, count = 1;
};
// "I/N" with 0 <= I < N.
Shard parse_shard(const std::string& s);
// SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT (minus SLURM_ARRAY_TASK_MIN
// when set), or {0, 1} without them.
Shard shard_from_env();
// Shard of every file (same order as cat.files).
std::vector<int> assign_shards(const Catalog& cat, int count);

}  // namespace terraseg
