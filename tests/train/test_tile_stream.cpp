// Streamed training tiles: the loader reads tiles on demand from an HDF5 store
// larger than its memory bound, its own count of resident bytes stays under
// the bound, a seeded run gives the same loss curve whatever the bound and the
// number of read-ahead workers, and a bound too small for a minibatch is an Error.
#include <gtest/gtest.h>

#include "data/core/error.hpp"
#include "data/tiles/tiles_h5.hpp"
#include "synth_tiles.hpp"
#include "test_support.hpp"
#include "train/tile_stream.hpp"
#include "train/trainer.hpp"

using namespace terraseg;

namespace {

// A store of n synthetic tiles; returns the bytes they take once all read.
size_t write_store(const std::string& path, int n) {
  TileStoreMeta meta;
  meta.voxel = test::tiny_voxel_config();
  TileStoreWriter w(path, meta);
  size_t bytes = 0;
  for (const auto& t : test::synth_tiles(n, 21)) {
    w.write(t);
    bytes += tile_resident_bytes(t);
  }
  w.close();
  return bytes;
}

TrainConfig tiny_config(double max_mb, int workers) {
  TrainConfig c;
  c.epochs = 2;
  c.batch_size = 2;
  c.threads = 1;
  c.lr_schedule = "constant";
  c.prefetch_workers = workers;
  c.data.max_resident_mb = max_mb;
  for (NetConfig* n : {&c.ground_net, &c.split_net}) {
    n->base_channels = 4;
    n->depth = 2;
    n->point_channels = 4;
    n->head_channels = 8;
  }
  return c;
}

TrainSummary train_on(const std::string& store, const std::string& out, const TrainConfig& cfg) {
  TrainData d;
  d.train_stores = {store};
  d.voxel = test::tiny_voxel_config();
  d.digest = "test";
  TrainRequest req;
  req.output = out;
  return train(std::move(d), cfg, req);
}

}  // namespace

TEST(TileStream, HandsOutTheSequenceInOrderAndReleasesEveryByte) {
  test::TempDir tmp;
  write_store(tmp.file("s.h5"), 12);
  auto src = TileSource::open_stores({tmp.file("s.h5")});
  std::vector<size_t> seq{5, 1, 11, 0, 5, 7};
  auto counter = std::make_shared<ResidentCounter>();
  {
    TileStream stream(src, seq, [](VoxelTile t, size_t i) {
      t.tile_ix = int(i);  // marks which tile the transform saw
      return t;
    }, size_t(1) << 30, 3, counter);
    for (size_t i : seq) {
      auto t = stream.next();
      ASSERT_TRUE(t);
      EXPECT_EQ(t->tile_ix, int(i));
      EXPECT_EQ(t->num_voxels(), src->num_voxels(i));
      EXPECT_LE(tile_resident_bytes(*t), src->estimate_bytes(i) + 64);
    }
    EXPECT_FALSE(stream.next());
  }
  EXPECT_EQ(counter->current.load(), 0u);
  EXPECT_GT(counter->peak.load(), 0u);
}

TEST(TileStream, TrainingStaysUnderTheBoundOnALargerStore) {
  test::TempDir tmp;
  const size_t store_bytes = write_store(tmp.file("big.h5"), 40);
  const double bound_mb = double(store_bytes) / 8.0 / 1048576.0;  // an eighth of the store
  TrainSummary s = train_on(tmp.file("big.h5"), tmp.file("run"), tiny_config(bound_mb, 2));
  ASSERT_EQ(s.history.size(), 2u);
  EXPECT_GT(s.loader_peak_bytes, 0u);
  EXPECT_LE(double(s.loader_peak_bytes), bound_mb * 1048576.0);
  EXPECT_LT(double(s.loader_peak_bytes), 0.2 * double(store_bytes));
}

TEST(TileStream, LossCurveDoesNotDependOnTheBoundOrTheWorkers) {
  test::TempDir tmp;
  const size_t store_bytes = write_store(tmp.file("s.h5"), 16);
  const double tight = double(store_bytes) / 4.0 / 1048576.0, ample = 1024;
  TrainSummary a = train_on(tmp.file("s.h5"), tmp.file("a"), tiny_config(tight, 0));
  TrainSummary b = train_on(tmp.file("s.h5"), tmp.file("b"), tiny_config(ample, 3));
  ASSERT_EQ(a.history.size(), b.history.size());
  for (size_t i = 0; i < a.history.size(); ++i) {
    EXPECT_EQ(a.history[i].loss, b.history[i].loss) << "epoch " << i + 1;  // bit for bit
    EXPECT_EQ(a.history[i].voxels, b.history[i].voxels);
  }
  EXPECT_LT(a.loader_peak_bytes, b.loader_peak_bytes);  // the tight run held less
}

TEST(TileStream, BoundTooSmallForAMinibatchIsAnError) {
  test::TempDir tmp;
  write_store(tmp.file("s.h5"), 6);
  for (int workers : {0, 2}) {
    try {
      train_on(tmp.file("s.h5"), tmp.file("run" + std::to_string(workers)), tiny_config(0.01, workers));
      ADD_FAILURE() << "no error with " << workers << " workers";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("max_resident_mb"), std::string::npos) << e.what();
    }
  }
}
