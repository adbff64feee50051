// Trainer: loss drops on a tiny synthetic set, the checkpoint reloads with
// identical outputs, same seed + 1 thread gives identical loss curves, and a
// stopped run resumed with --resume continues exactly like an uninterrupted one.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "data/tiles/tiles_h5.hpp"
#include "model/hierarchy.hpp"
#include "synth_tiles.hpp"
#include "test_support.hpp"
#include "train/augment.hpp"
#include "train/trainer.hpp"

namespace fs = std::filesystem;
using namespace terraseg;

namespace {
TrainData tiny_data(int n_train = 8, int n_val = 3) {
  TrainData d;
  d.train = test::synth_tiles(n_train, 11);
  d.val = test::synth_tiles(n_val, 99);
  d.voxel = test::tiny_voxel_config();
  d.digest = "test";
  return d;
}
TrainConfig tiny_config(int epochs) {
  TrainConfig c;
  c.epochs = epochs;
  c.batch_size = 2;
  c.threads = 1;
  c.lr = 3e-3;
  c.lr_schedule = "constant";
  for (NetConfig* n : {&c.ground_net, &c.split_net}) {
    n->base_channels = 8;
    n->depth = 2;
    n->point_channels = 8;
    n->head_channels = 16;
    n->dropout = 0.0;
  }
  return c;
}
std::vector<double> losses(const TrainSummary& s) {
  std::vector<double> l;
  for (const auto& r : s.history) l.push_back(r.loss);
  return l;
}
}  // namespace

TEST(Trainer, LossDropsAndCheckpointReloadsIdentically) {
  test::TempDir tmp;
  TrainRequest req;
  req.output = tmp.file("run");
  TrainData data = tiny_data();
  std::vector<VoxelTile> val = data.val;
  TrainSummary s = train(std::move(data), tiny_config(6), req);
  ASSERT_EQ(s.history.size(), 6u);
  EXPECT_LT(s.history.back().loss, 0.8 * s.history.front().loss);
  for (const char* f : {"best/model.yaml", "best/ground.pt", "best/split.pt", "last/optimizer.pt",
                        "last/trainer_state.yaml", "log.csv", "curves.png", "config.yaml"})
    EXPECT_TRUE(fs::exists(req.output + "/" + f)) << f;
  // The reloaded best checkpoint reproduces the validation score it was saved with.
  Hierarchy h = Hierarchy::load(req.output + "/best");
  Metrics m = evaluate_voxels(h, val, 2);
  const auto& rec = s.history[static_cast<size_t>(s.best_epoch - 1)];
  EXPECT_DOUBLE_EQ(m.weighted.f1, rec.val_weighted_f1);
  EXPECT_DOUBLE_EQ(h.meta().val_weighted_f1, rec.val_weighted_f1);
  EXPECT_GT(m.weighted.f1, 0.5);  // far better than chance on this easy scene
  // Two loads give bit-identical probabilities.
  Hierarchy h2 = Hierarchy::load(req.output + "/best");
  TilePrediction a = h.predict(val[0]), b = h2.predict(val[0]);
  ASSERT_EQ(a.probs.size(), val[0].num_voxels() * 3);
  EXPECT_EQ(a.probs, b.probs);
  EXPECT_EQ(a.labels, b.labels);
  // The CSV has a header plus one row per epoch.
  std::ifstream csv(req.output + "/log.csv");
  int lines = 0;
  for (std::string l; std::getline(csv, l);) ++lines;
  EXPECT_EQ(lines, 7);
}

TEST(Trainer, SameSeedOneThreadGivesIdenticalLossCurves) {
  test::TempDir tmp;
  TrainRequest r1, r2;
  r1.output = tmp.file("a");
  r2.output = tmp.file("b");
  TrainSummary a = train(tiny_data(), tiny_config(3), r1);
  TrainSummary b = train(tiny_data(), tiny_config(3), r2);
  EXPECT_EQ(losses(a), losses(b));
  TrainConfig other = tiny_config(3);
  other.seed = 2;
  TrainRequest r3;
  r3.output = tmp.file("c");
  TrainSummary c = train(tiny_data(), other, r3);
  EXPECT_NE(losses(a), losses(c));
}

TEST(Trainer, StoppedRunResumesExactlyFromLastEpoch) {
  test::TempDir tmp;
  TrainRequest full;
  full.output = tmp.file("full");
  TrainConfig cfg = tiny_config(4);
  cfg.lr_schedule = "cosine";
  cfg.ground_net.dropout = cfg.split_net.dropout = 0.1;
  TrainSummary ref = train(tiny_data(), cfg, full);

  TrainRequest part;
  part.output = tmp.file("part");
  TrainConfig stop = cfg;
  stop.stop_after = 2;
  TrainSummary first = train(tiny_data(), stop, part);
  EXPECT_TRUE(first.stopped_early);
  ASSERT_EQ(first.history.size(), 2u);
  part.resume = true;
  TrainSummary rest = train(tiny_data(), cfg, part);
  ASSERT_EQ(rest.history.size(), 4u);
  EXPECT_EQ(rest.history[2].epoch, 3);
  EXPECT_EQ(losses(rest), losses(ref));
  EXPECT_EQ(rest.best_epoch, ref.best_epoch);
}

TEST(Trainer, FineTuneWithGroundFrozenKeepsG) {
  test::TempDir tmp;
  TrainRequest r;
  r.output = tmp.file("pre");
  train(tiny_data(), tiny_config(2), r);
  TrainRequest ft;
  ft.output = tmp.file("ft");
  ft.init = r.output + "/best";
  TrainConfig cfg = tiny_config(2);
  cfg.freeze = "ground";
  TrainData d = tiny_data();
  std::vector<VoxelTile> val = d.val;
  train(std::move(d), cfg, ft);
  Hierarchy before = Hierarchy::load(r.output + "/best"), after = Hierarchy::load(ft.output + "/last");
  TilePrediction pb = before.predict(val[0]), pa = after.predict(val[0]);
  ASSERT_EQ(pb.probs.size(), pa.probs.size());
  bool s_changed = false;
  for (size_t i = 0; i < val[0].num_voxels(); ++i) {
    EXPECT_FLOAT_EQ(pb.probs[3 * i], pa.probs[3 * i]);  // P(ground) comes from G only
    if (pb.probs[3 * i + 1] != pa.probs[3 * i + 1]) s_changed = true;
  }
  EXPECT_TRUE(s_changed);
}

TEST(Trainer, Unet3dVariantTrains) {
  test::TempDir tmp;
  TrainRequest r;
  r.output = tmp.file("u3");
  TrainConfig cfg = tiny_config(3);
  cfg.ground_net.arch = cfg.split_net.arch = "unet3d";
  cfg.ground_net.base_channels = cfg.split_net.base_channels = 4;
  cfg.ground_net.unet3d_z_max = cfg.split_net.unet3d_z_max = 24;
  TrainSummary s = train(tiny_data(4, 2), cfg, r);
  EXPECT_LT(s.history.back().loss, s.history.front().loss);
  Hierarchy h = Hierarchy::load(r.output + "/best");
  EXPECT_EQ(h.meta().ground_net.arch, "unet3d");
}

TEST(Trainer, BlindFeaturesAreNeverSeen) {
  test::TempDir tmp;
  TrainRequest r;
  r.output = tmp.file("blind");
  TrainConfig cfg = tiny_config(1);
  cfg.blind_features = {"hag", "linearity"};
  TrainData data = tiny_data(4, 2);
  VoxelTile probe = data.val[0];
  const FeatureNorm plain = FeatureNorm::fit(data.train);
  train(std::move(data), cfg, r);
  Hierarchy h = Hierarchy::load(r.output + "/best");
  const auto& names = h.meta().norm.names;
  std::vector<size_t> blind;
  for (size_t j = 0; j < names.size(); ++j) {
    const bool is_blind = names[j] == "hag" || names[j] == "linearity";
    EXPECT_EQ(h.meta().norm.std[j], is_blind ? 0.0f : plain.std[j]) << names[j];
    if (is_blind) EXPECT_GT(plain.std[j], 0.0f) << names[j] << " varies in the training data";
    if (is_blind) blind.push_back(j);
  }
  ASSERT_EQ(blind.size(), 2u);
  // Scrambling the blind features leaves every probability as it was; another feature does not.
  VoxelTile scrambled = probe, other = probe;
  const size_t c = probe.num_features();
  for (size_t i = 0; i < probe.num_voxels(); ++i) {
    for (size_t j : blind) scrambled.features[i * c + j] = float(i % 7) * 3.0f;
    other.features[i * c + 1] += float(i % 5);
  }
  EXPECT_EQ(h.predict(probe).probs, h.predict(scrambled).probs);
  EXPECT_NE(h.predict(probe).probs, h.predict(other).probs);

  cfg.blind_features = {"no_such_feature"};
  TrainRequest r2;
  r2.output = tmp.file("bad");
  try {
    train(tiny_data(4, 2), cfg, r2);
    FAIL() << "expected an error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("no_such_feature"), std::string::npos) << e.what();
  }
}

// Fine-tuning a blind checkpoint with fewer blind features (as colour after a colour-blind
// pre-training): the unblinded feature gets the training store's normalisation, its input weights
// start at 0, so the model starts exactly as the blind one; after one step it is in the checkpoint.
TEST(Trainer, FineTuneUnblindsFeaturesStartingFromTheBlindModel) {
  test::TempDir tmp;
  TrainConfig cfg = tiny_config(1);
  for (NetConfig* n : {&cfg.ground_net, &cfg.split_net}) n->norm = "none";  // no BatchNorm statistics moving
  cfg.blind_features = {"hag", "linearity"};
  TrainRequest pre;
  pre.output = tmp.file("pre");
  TrainData data = tiny_data(4, 2);
  VoxelTile probe = data.val[0];
  const FeatureNorm plain = FeatureNorm::fit(data.train);
  TileStoreMeta store_meta;
  store_meta.voxel = data.voxel;
  TileStoreWriter w(tmp.file("store.h5"), store_meta);
  for (const auto& t : data.train) w.write(t);
  w.close();
  train(std::move(data), cfg, pre);

  Hierarchy blind = Hierarchy::load(pre.output + "/best"), h = Hierarchy::load(pre.output + "/best");
  const auto& names = h.meta().norm.names;
  const size_t hag = size_t(std::find(names.begin(), names.end(), "hag") - names.begin());
  const size_t lin = size_t(std::find(names.begin(), names.end(), "linearity") - names.begin());
  ASSERT_LT(std::max(hag, lin), names.size());
  EXPECT_EQ(unblind_features(h, plain, {"linearity"}), std::vector<std::string>{"hag"});
  EXPECT_EQ(h.meta().norm.std[hag], plain.std[hag]);
  EXPECT_EQ(h.meta().norm.mean[hag], plain.mean[hag]);
  EXPECT_EQ(h.meta().norm.std[lin], 0.0f);
  EXPECT_EQ(h.predict(probe).probs, blind.predict(probe).probs);  // step 0: exactly the blind model
  VoxelTile scrambled = probe;
  for (size_t i = 0; i < probe.num_voxels(); ++i) scrambled.features[i * probe.num_features() + hag] += float(i % 5);
  EXPECT_EQ(h.predict(scrambled).probs, blind.predict(probe).probs);

  // The trainer does the same on --init from a store: one step at a tiny learning rate.
  TrainData ft_data;
  ft_data.train_stores = {tmp.file("store.h5")};
  ft_data.voxel = test::tiny_voxel_config();
  ft_data.digest = "test";
  TrainRequest ft;
  ft.output = tmp.file("ft");
  ft.init = pre.output + "/best";
  cfg.blind_features = {"linearity"};
  cfg.max_tiles_per_epoch = cfg.batch_size;
  cfg.lr = 1e-7;
  train(std::move(ft_data), cfg, ft);
  Hierarchy tuned = Hierarchy::load(ft.output + "/last");
  EXPECT_EQ(tuned.meta().norm.std[hag], plain.std[hag]);
  EXPECT_EQ(tuned.meta().norm.std[lin], 0.0f);
  const auto p0 = blind.predict(probe).probs, p1 = tuned.predict(probe).probs;
  ASSERT_EQ(p0.size(), p1.size());
  double worst = 0;
  for (size_t i = 0; i < p0.size(); ++i) worst = std::max(worst, double(std::abs(p0[i] - p1[i])));
  EXPECT_LT(worst, 1e-3) << "the fine-tuned model did not start from the blind one";
  EXPECT_NE(tuned.predict(scrambled).probs, p1) << "the unblinded feature is not an input after a step";
}

TEST(Augment, QuarterTurnsComposeToIdentityAndKeepLabels) {
  VoxelTile t = test::synth_tiles(1, 5)[0];
  VoxelTile r = t;
  dihedral_transform(r, 1);
  EXPECT_NE(r.coords, t.coords);
  for (int i = 0; i < 3; ++i) dihedral_transform(r, 1);
  EXPECT_EQ(r.coords, t.coords);
  EXPECT_EQ(r.column_anchor, t.column_anchor);
  VoxelTile m = t;
  dihedral_transform(m, 4);
  dihedral_transform(m, 4);
  EXPECT_EQ(m.coords, t.coords);
  AugmentConfig a;
  a.voxel_drop_prob = 1.0;
  a.voxel_keep_min = 0.5;
  VoxelTile d = augment_tile(t, a, 3);
  EXPECT_LT(d.num_voxels(), t.num_voxels());
  EXPECT_EQ(d.labels.size(), d.num_voxels());
  EXPECT_EQ(d.features.size(), d.num_voxels() * d.num_features());
  VoxelTile d2 = augment_tile(t, a, 3);
  EXPECT_EQ(d.coords, d2.coords);  // deterministic in the seed
}

TEST(Augment, ReturnDropoutClearsOnlyTheReturnFeatures) {
  VoxelTile t = test::synth_tiles(1, 5)[0];
  const size_t f = t.num_features();
  std::vector<size_t> ret;
  for (const char* n : {"multi_return", "not_last_return", "has_returns"})
    ret.push_back(size_t(voxel_feature_index(n)));
  for (size_t i = 0; i < t.num_voxels(); ++i)
    for (size_t j : ret) t.features[i * f + j] = 0.5f;
  AugmentConfig a;
  a.rot90 = a.flip = false;
  a.voxel_drop_prob = 0.0;
  a.returns_drop_prob = 1.0;
  VoxelTile d = augment_tile(t, a, 1);
  ASSERT_EQ(d.features.size(), t.features.size());
  for (size_t i = 0; i < t.num_voxels(); ++i)
    for (size_t j = 0; j < f; ++j) {
      const bool is_ret = std::find(ret.begin(), ret.end(), j) != ret.end();
      EXPECT_EQ(d.features[i * f + j], is_ret ? 0.f : t.features[i * f + j]);
    }
  a.returns_drop_prob = 0.0;
  EXPECT_EQ(augment_tile(t, a, 1).features, t.features);
}
