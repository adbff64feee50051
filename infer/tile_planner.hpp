// Streaming tiling for inference: a square grid of tiles over the scene's
// x/y bounds (in metres), each tile with a halo; points are bucketed into
// temporary per-tile files in one streaming pass, so that a tile (core +
// halo) can be loaded on its own later. Memory is bounded by the bucket
// write buffer (a fixed budget) plus one loaded tile, whatever the input size.
//
// Ownership: a point belongs to exactly one tile, the one whose core contains
// it (half-open [min, min + tile) squares). It is also copied into the halo of
// every neighbouring tile whose extended square contains it; those copies are
// flagged `core = false` and only give context.
//
// Catalogs (infer/catalog.hpp): the plan is the whole catalog's grid, a
// window restricts the records to the tiles that own the points of one file,
// and the points of neighbouring files are added as context only (never
// owned, never written; kContextIndex).
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/point_cloud.hpp"
#include "data/tiles/voxel.hpp"

namespace terraseg {

// The points of one tile: core + halo, in metres, local to `cloud.origin`
// = (tile core corner x, y, z_ref). Columns: xyz, rgb (when kept).
struct TileBatch {
  int ix = 0, iy = 0;
  PointCloud cloud;
  std::vector<uint64_t> index;  // input record index of each point
  std::vector<uint8_t> core;    // 1 when this tile owns the point
  std::vector<uint8_t> ret;     // return_bits() per point (data/voxel.hpp), 0 without return information
  size_t num_core() const;
};

// A rectangle of tiles (inclusive indices) of a tiling.
struct TileWindow {
  int ix0 = 0, iy0 = 0, ix1 = -1, iy1 = -1;
  // World metres covered by the window's tiles grown by the halo.
  void extent(const Tiling& t, Eigen::Vector2d& lo, Eigen::Vector2d& hi) const;
};
// The tiles whose cores hold [min_m, max_m] (world metres), clamped to the grid.
TileWindow tiles_covering(const Tiling& t, const Eigen::Vector2d& min_m, const Eigen::Vector2d& max_m);

// Index of the context points (they belong to no record of the input).
constexpr uint64_t kContextIndex = ~uint64_t(0);

// Pass-1 sink: add() chunks in input order, then finish(), then load() tiles.
class TileBucketer {
 public:
  // temp_dir must exist; files "<temp_dir>/tile_<id>.bin" are created there
  // and removed by the destructor. buffer_bytes bounds the write buffers.
  // tiling: see data/voxel.hpp (make_tiling); points outside the grid go to
  // the nearest tile.
  TileBucketer(Tiling plan, double z_ref, std::string temp_dir, bool keep_rgb, size_t buffer_bytes = 64u << 20);
  ~TileBucketer();
  TileBucketer(const TileBucketer&) = delete;
  TileBucketer& operator=(const TileBucketer&) = delete;

  // Only tiles ix0..ix1 x iy0..iy1 (inclusive) get records; owners are
  // clamped into the window. Call before add(). Default: the whole plan.
  void set_window(const TileWindow& w);
  // chunk: x/y/z in metres (origin included); first_index = input index of chunk[0].
  // context: points of another file, copied into the (windowed) tiles whose
  // extended square contains them with core = 0 and index kContextIndex.
  void add(const PointCloud& chunk_metres, uint64_t first_index, bool context = false);
  void finish();
  // Number of records (core + halo) and of owned points of a tile.
  uint64_t records(int ix, int iy) const { return records_[id(ix, iy)]; }
  uint64_t owned(int ix, int iy) const { return owned_[id(ix, iy)]; }
  // World z (metres) the loaded tiles' z are relative to.
  double z_ref() const { return z_ref_; }
  uint64_t total_owned() const;
  // Records of context points (a point in two tiles' halos counts twice).
  uint64_t context_records() const { return context_records_; }
  TileBatch load(int ix, int iy) const;
  // Frees the disk space of a tile once processed.
  void remove(int ix, int iy);
  const Tiling& plan() const { return plan_; }
  uint64_t bytes_written() const { return bytes_written_; }

 private:
  struct Record {
    uint64_t index;
    float x, y, z;       // metres, relative to the tile's core corner (z: world z)
    uint16_t r, g, b;
    uint8_t core;
    uint8_t ret;  // return_bits() (data/voxel.hpp), 0 without return information
    uint8_t pad[4];
  };
  static_assert(sizeof(Record) == 32, "record layout");
  void flush_all();
  size_t id(int ix, int iy) const { return size_t(iy) * plan_.nx_tiles + ix; }
  void owner(double x, double y, int& ix, int& iy) const;
  std::string path(int id) const;

  Tiling plan_;
  std::string dir_;
  bool keep_rgb_;
  size_t budget_records_;
  size_t buffered_ = 0;
  std::vector<std::vector<Record>> buf_;
  std::vector<uint64_t> records_, owned_;
  std::vector<uint8_t> created_;
  int wx0_ = 0, wy0_ = 0, wx1_ = 0, wy1_ = 0;  // window (inclusive)
  uint64_t bytes_written_ = 0, context_records_ = 0;
  double z_ref_ = 0;  // world z (metres) subtracted before storing as float
  bool finished_ = false;
};

}  // namespace terraseg
