// HDF5 store of voxel tiles (what terraseg-prepare writes and the trainer reads).
//
// Layout, format_version 1 (also in docs/tiles_h5.md). All voxel arrays are
// concatenated over tiles; tile i owns rows [voxel_offset[i], voxel_offset[i+1]).
//   /                       attributes:
//       format_version      int32, = 1
//       producer            string, "terraseg"
//       voxel_size          float64, metres
//       tile_xy, halo, tile_z  int32 (nx = ny = tile_xy + 2*halo, nz = tile_z)
//       z_anchor            string ("ground" | "tile_min")
//       crs_wkt             string (may be empty), crs_epsg int32 (0 = unknown)
//       class_names         string, "ground,building,tree" (label values 0,1,2; 255 = ignored)
//       class_map           string, the ClassMap as YAML (ASPRS codes -> classes)
//       config              string, the full prepare config as YAML
//       sources             string, input files, one per line
//       num_tiles           int64; num_voxels int64
//   /feature_names          string dataset [F] (variable-length UTF-8)
//   /tiles/                 one row per tile, [T] or [T, k]:
//       tile_ix, tile_iy    int32
//       rotation            int32 (augmentation index, 0 = original)
//       rotation_deg        float64
//       scene_centre        float64 [T, 2] world metres, rotation centre
//       origin              float64 [T, 3] world metres of voxel (0,0,0)'s corner (rotated frame)
//       voxel_offset        int64 [T + 1]
//       column_anchor       float32 [T, nx*ny] (index x*ny + y): layer-0 bottom z minus origin.z
//   /voxels/                [V] or [V, k], chunked, deflate-compressed:
//       coords              int16 [V, 3] (x, y, z inside the tile)
//       features            float32 [V, F]
//       labels              uint8 [V] (0 ground, 1 building, 2 tree, 255 ignored or unlabelled)
//       point_count         uint32 [V]
//
// The writer streams (extendible datasets), so memory stays bounded; the file
// appears under its final name only on close() (AtomicFile). HDF5 calls are
// serialised by one process-wide mutex, so readers may be shared across
// threads (one reader per thread scales better for decompression).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/tiles/voxel.hpp"

namespace terraseg {

constexpr int kTileStoreFormatVersion = 1;

struct TileStoreMeta {
  int format_version = kTileStoreFormatVersion;
  VoxelConfig voxel;  // voxel_size, tile_xy, halo, tile_z, z_anchor (other fields informative)
  std::vector<std::string> feature_names = voxel_feature_names();
  std::string crs_wkt;
  int crs_epsg = 0;
  ClassMap class_map;
  std::string config_yaml;           // the producing config, informative
  std::vector<std::string> sources;  // input files
  // Filled by the reader:
  int64_t num_tiles = 0;
  int64_t num_voxels = 0;
};

// Per-tile summary readable without touching the voxel arrays.
struct TileInfo {
  int tile_ix = 0, tile_iy = 0, rotation = 0;
  double rotation_deg = 0;
  int64_t voxel_begin = 0, voxel_end = 0;
  size_t num_voxels() const { return size_t(voxel_end - voxel_begin); }
};

class TileStoreWriter {
 public:
  // Creates `path` (written to a temporary name until close()).
  TileStoreWriter(const std::string& path, const TileStoreMeta& meta);
  ~TileStoreWriter();  // without close(): the temporary file is removed
  TileStoreWriter(const TileStoreWriter&) = delete;
  TileStoreWriter& operator=(const TileStoreWriter&) = delete;
  // Appends one tile; its grid dims / features must match the meta.
  void write(const VoxelTile& tile);
  int64_t num_tiles() const;
  int64_t num_voxels() const;
  void close();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class TileStoreReader {
 public:
  // Opens and checks format_version; throws terraseg::Error naming the file.
  explicit TileStoreReader(const std::string& path);
  ~TileStoreReader();
  TileStoreReader(const TileStoreReader&) = delete;
  TileStoreReader& operator=(const TileStoreReader&) = delete;
  size_t size() const;  // number of tiles
  const TileStoreMeta& meta() const;
  const TileInfo& info(size_t i) const;
  // Full tile i (coords, features, labels, point_count, column_anchor, origin, ...).
  VoxelTile read(size_t i) const;
  // Just the labels of tile i (e.g. class statistics), cheaper than read().
  std::vector<uint8_t> read_labels(size_t i) const;
  const std::string& path() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace terraseg
