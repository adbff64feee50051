// On-demand tile loading with a bounded read-ahead. See tile_stream.hpp.
#include "train/tile_stream.hpp"

#include <algorithm>
#include <cmath>
#include <condition_variable>
#include <exception>
#include <mutex>

#include "data/core/error.hpp"

namespace terraseg {
namespace {

template <class T>
size_t vec_bytes(const std::vector<T>& v) {
  return v.capacity() * sizeof(T);
}

// Bytes of a tile with `voxels` voxels, `features` features and an nxy*nxy anchor.
size_t planned_bytes(size_t voxels, size_t features, size_t nxy, const std::vector<std::string>& names) {
  size_t b = sizeof(VoxelTile) + voxels * (sizeof(std::array<int16_t, 3>) + features * sizeof(float) +
                                           sizeof(uint8_t) + sizeof(uint32_t));
  b += nxy * nxy * sizeof(float);
  for (const auto& n : names) b += sizeof(std::string) + n.capacity();
  return b;
}

class StoreSource : public TileSource {
 public:
  explicit StoreSource(const std::vector<std::string>& paths) {
    if (paths.empty()) throw Error("training data", "no tile store given");
    for (const auto& p : paths) {
      readers_.push_back(std::make_unique<TileStoreReader>(p));
      const TileStoreReader& r = *readers_.back();
      const TileStoreMeta& m0 = readers_.front()->meta();
      // Voxel sizes may differ (multi-scale training, TrainData::voxel_scales); the grid may not.
      const VoxelConfig &v = r.meta().voxel, &v0 = m0.voxel;
      if (v.tile_xy != v0.tile_xy || v.halo != v0.halo || v.tile_z != v0.tile_z)
        throw Error(p, "voxel grid (tile_xy, halo, tile_z) differs from " + paths.front());
      if (r.meta().feature_names != m0.feature_names) throw Error(p, "feature list differs from " + paths.front());
      for (size_t i = 0; i < r.size(); ++i) refs_.push_back({readers_.size() - 1, i});
    }
  }
  size_t size() const override { return refs_.size(); }
  int rotation(size_t i) const override { return info(i).rotation; }
  size_t num_voxels(size_t i) const override { return info(i).num_voxels(); }
  VoxelTile read(size_t i) const override { return readers_[refs_.at(i).first]->read(refs_[i].second); }
  std::vector<uint8_t> read_labels(size_t i) const override {
    return readers_[refs_.at(i).first]->read_labels(refs_[i].second);
  }
  size_t estimate_bytes(size_t i) const override {
    const TileStoreMeta& m = readers_[refs_.at(i).first]->meta();
    return planned_bytes(num_voxels(i), m.feature_names.size(), size_t(m.voxel.tile_nxy()), m.feature_names);
  }
  const TileStoreMeta* store_meta() const override { return &readers_.front()->meta(); }
  std::vector<std::string> feature_names() const override { return readers_.front()->meta().feature_names; }

 private:
  const TileInfo& info(size_t i) const { return readers_[refs_.at(i).first]->info(refs_[i].second); }
  std::vector<std::unique_ptr<TileStoreReader>> readers_;
  std::vector<std::pair<size_t, size_t>> refs_;  // (store, tile in store)
};

class MemorySource : public TileSource {
 public:
  explicit MemorySource(std::vector<VoxelTile> tiles) : tiles_(std::move(tiles)) {}
  size_t size() const override { return tiles_.size(); }
  int rotation(size_t i) const override { return tiles_.at(i).rotation; }
  size_t num_voxels(size_t i) const override { return tiles_.at(i).num_voxels(); }
  VoxelTile read(size_t i) const override { return tiles_.at(i); }
  std::vector<uint8_t> read_labels(size_t i) const override { return tiles_.at(i).labels; }
  size_t estimate_bytes(size_t i) const override { return tile_resident_bytes(tiles_.at(i)); }
  std::vector<std::string> feature_names() const override {
    return tiles_.empty() ? std::vector<std::string>{} : tiles_.front().feature_names;
  }

 private:
  std::vector<VoxelTile> tiles_;
};

}  // namespace

size_t tile_resident_bytes(const VoxelTile& t) {
  size_t b = sizeof(VoxelTile) + vec_bytes(t.coords) + vec_bytes(t.features) + vec_bytes(t.labels) +
             vec_bytes(t.point_count) + vec_bytes(t.column_anchor);
  for (const auto& n : t.feature_names) b += sizeof(std::string) + n.capacity();
  return b;
}

std::shared_ptr<TileSource> TileSource::open_stores(const std::vector<std::string>& paths) {
  return std::make_shared<StoreSource>(paths);
}
std::shared_ptr<TileSource> TileSource::in_memory(std::vector<VoxelTile> tiles) {
  return std::make_shared<MemorySource>(std::move(tiles));
}

void ResidentCounter::add(size_t n) {
  const size_t now = current += n;
  size_t p = peak.load();
  while (now > p && !peak.compare_exchange_weak(p, now)) {
  }
}

// Positions [delivered, claimed) are being read or wait in `ready`.
struct TileStream::State {
  std::shared_ptr<const TileSource> source;
  std::vector<size_t> sequence;
  Transform transform;
  size_t max_bytes = 0;
  std::shared_ptr<ResidentCounter> counter;
  std::mutex m;
  std::condition_variable cv;
  size_t claimed = 0, delivered = 0;
  std::vector<std::shared_ptr<const VoxelTile>> ready;  // by position; reset once delivered
  std::exception_ptr error;
  bool stop = false;

  size_t reserve_of(size_t pos) const { return 2 * source->estimate_bytes(sequence[pos]); }
  bool fits(size_t pos) const { return counter->current.load() + reserve_of(pos) <= max_bytes; }

  // Reads and transforms position pos (its reservation already counted) and
  // settles the count to the tile's actual size; the tile gives it back when freed.
  std::shared_ptr<const VoxelTile> load(size_t pos, const std::shared_ptr<State>& self) {
    const size_t reserved = reserve_of(pos);
    VoxelTile* t = nullptr;
    try {
      const size_t index = sequence[pos];
      t = new VoxelTile(transform(source->read(index), index));
    } catch (...) {
      counter->sub(reserved);
      throw;
    }
    const size_t actual = tile_resident_bytes(*t);
    if (actual > reserved) counter->add(actual - reserved);  // settle the reservation to the tile's size
    else counter->sub(reserved - actual);
    return std::shared_ptr<const VoxelTile>(t, [self, actual](const VoxelTile* p) {
      delete p;
      self->counter->sub(actual);
      std::lock_guard<std::mutex> lock(self->m);
      self->cv.notify_all();
    });
  }

  void too_small(size_t pos) const {
    throw Error("data.max_resident_mb",
                std::to_string(double(max_bytes) / 1048576.0) + " MB cannot hold the next training tile (" +
                    std::to_string(double(reserve_of(pos)) / 1048576.0) + " MB while prepared) besides the " +
                    std::to_string(double(counter->current.load()) / 1048576.0) +
                    " MB of the minibatch in use; raise the bound");
  }
};

TileStream::TileStream(std::shared_ptr<const TileSource> source, std::vector<size_t> sequence, Transform transform,
                       size_t max_resident_bytes, int workers, std::shared_ptr<ResidentCounter> counter)
    : state_(std::make_shared<State>()) {
  State& s = *state_;
  s.source = std::move(source);
  s.sequence = std::move(sequence);
  s.transform = std::move(transform);
  s.max_bytes = max_resident_bytes;
  s.counter = counter ? std::move(counter) : std::make_shared<ResidentCounter>();
  s.ready.resize(s.sequence.size());
  for (int w = 0; w < workers; ++w)
    workers_.emplace_back([st = state_]() {
      std::unique_lock<std::mutex> lock(st->m);
      while (true) {
        st->cv.wait(lock, [&] {
          return st->stop || st->error || st->claimed >= st->sequence.size() || st->fits(st->claimed);
        });
        if (st->stop || st->error || st->claimed >= st->sequence.size()) return;
        const size_t pos = st->claimed++;
        st->counter->add(st->reserve_of(pos));
        lock.unlock();
        std::shared_ptr<const VoxelTile> tile;
        std::exception_ptr err;
        try {
          tile = st->load(pos, st);
        } catch (...) {
          err = std::current_exception();
        }
        lock.lock();
        if (err && !st->error) st->error = err;
        st->ready[pos] = std::move(tile);
        st->cv.notify_all();
      }
    });
}

TileStream::~TileStream() {
  {
    std::lock_guard<std::mutex> lock(state_->m);
    state_->stop = true;
    state_->cv.notify_all();
  }
  for (auto& w : workers_) w.join();
}

size_t TileStream::remaining() const {
  std::lock_guard<std::mutex> lock(state_->m);
  return state_->sequence.size() - state_->delivered;
}

std::shared_ptr<const VoxelTile> TileStream::next() {
  State& s = *state_;
  std::unique_lock<std::mutex> lock(s.m);
  if (s.delivered >= s.sequence.size()) return nullptr;
  const size_t pos = s.delivered;
  if (workers_.empty()) {  // synchronous
    if (!s.fits(pos)) s.too_small(pos);
    s.claimed = pos + 1;
    s.counter->add(s.reserve_of(pos));
    lock.unlock();
    auto tile = s.load(pos, state_);
    lock.lock();
    s.delivered++;
    return tile;
  }
  s.cv.wait(lock, [&] { return s.error || s.ready[pos] || (s.claimed == pos && !s.fits(pos)); });
  if (s.error) std::rethrow_exception(s.error);
  if (!s.ready[pos]) s.too_small(pos);  // nothing ahead of us holds memory: only the consumer's tiles do
  auto tile = std::move(s.ready[pos]);
  s.delivered++;
  return tile;
}

}  // namespace terraseg
