// Training tiles read on demand: a source over HDF5 tile stores (hyperslab
// reads of one tile at a time, data/tiles/tiles_h5.hpp) or over tiles already
// in memory, and a stream that hands out the tiles of a given sequence in
// order while worker threads read and transform the next ones ahead.
//
// Memory: the stream counts the bytes of every tile it holds or has handed out
// and that is still alive (a tile is released when the last shared_ptr to it
// goes). A tile is read ahead only while that count plus the tile's estimate
// (twice its size: the raw tile and its transformed copy exist together while
// it is prepared) stays within the bound; so the bound, not the store size,
// limits the loader's memory. A bound too small for what the consumer holds at
// once (one minibatch slice) is an Error, not a deadlock.
//
// Order: the stream never reorders. The shuffle is a full permutation of tile
// indices drawn by the trainer (8 bytes per tile), so the tiles a seeded run
// sees, and their order, do not depend on the bound or the number of workers.
#pragma once
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "data/core/classes.hpp"
#include "data/tiles/tiles_h5.hpp"
#include "data/tiles/voxel.hpp"

namespace terraseg {

// Bytes a tile occupies in memory (its arrays' capacities plus the struct).
size_t tile_resident_bytes(const VoxelTile& t);

class TileSource {
 public:
  // Tiles of the HDF5 stores, in store order (no tile is read here). The stores
  // must share voxel size, tile_z and feature names (Error naming the file).
  static std::shared_ptr<TileSource> open_stores(const std::vector<std::string>& paths);
  // Tiles already in memory (tests, benchmarks).
  static std::shared_ptr<TileSource> in_memory(std::vector<VoxelTile> tiles);
  virtual ~TileSource() = default;
  virtual size_t size() const = 0;
  virtual int rotation(size_t i) const = 0;
  virtual size_t num_voxels(size_t i) const = 0;
  virtual VoxelTile read(size_t i) const = 0;
  virtual std::vector<uint8_t> read_labels(size_t i) const = 0;
  // Resident bytes of tile i once read (exact up to vector growth slack).
  virtual size_t estimate_bytes(size_t i) const = 0;
  // Store metadata when the source is stores, else nullptr.
  virtual const TileStoreMeta* store_meta() const { return nullptr; }
  virtual std::vector<std::string> feature_names() const = 0;
};

// Current and peak resident bytes of the streams sharing it (thread-safe).
struct ResidentCounter {
  std::atomic<size_t> current{0}, peak{0};
  void add(size_t n);
  void sub(size_t n) { current -= n; }
};

class TileStream {
 public:
  // Turns raw tile `index` into the tile handed out (e.g. augmentation).
  using Transform = std::function<VoxelTile(VoxelTile raw, size_t index)>;
  // Streams source tiles sequence[0], sequence[1], ... in that order.
  // workers = 0: each tile is read in next(), in the calling thread.
  TileStream(std::shared_ptr<const TileSource> source, std::vector<size_t> sequence, Transform transform,
             size_t max_resident_bytes, int workers, std::shared_ptr<ResidentCounter> counter);
  ~TileStream();  // stops and joins the workers
  TileStream(const TileStream&) = delete;
  TileStream& operator=(const TileStream&) = delete;
  // The next tile, or nullptr after the last. Rethrows a worker's Error.
  std::shared_ptr<const VoxelTile> next();
  size_t remaining() const;

 private:
  struct State;
  std::shared_ptr<State> state_;
  std::vector<std::thread> workers_;
};

}  // namespace terraseg
