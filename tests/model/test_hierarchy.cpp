// Model API: checkpoint folder round trip (identical outputs), atomic
// replacement, clear errors for bad checkpoints and tiles, probability layout.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "../train/synth_tiles.hpp"
#include "model/checkpoint.hpp"
#include "model/hierarchy.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace terraseg;

namespace {
CheckpointMeta small_meta(const std::vector<VoxelTile>& tiles, const std::string& arch = "pillar2d") {
  CheckpointMeta m;
  m.voxel = test::tiny_voxel_config();
  m.norm = FeatureNorm::fit(tiles);
  for (NetConfig* n : {&m.ground_net, &m.split_net}) {
    n->arch = arch == "pillar2d_zout" ? "pillar2d" : arch;
    n->z_out = arch == "pillar2d_zout" ? 2 : 0;
    n->base_channels = 4;
    n->depth = 2;
    n->point_channels = 4;
    n->head_channels = 8;
    n->unet3d_z_max = 16;
  }
  return m;
}
}  // namespace

TEST(Hierarchy, SaveLoadGivesIdenticalOutputsAndMetadata) {
  set_model_threads(1);
  auto tiles = test::synth_tiles(2, 3);
  for (const char* arch : {"pillar2d", "unet3d", "pillar2d_zout"}) {
    test::TempDir tmp;
    CheckpointMeta m = small_meta(tiles, arch);
    m.data_digest = digest_files({});
    m.git_revision = "abc1234";
    m.class_map.tree = {4, 5};
    Hierarchy h(m, 7);
    h.save(tmp.file("ckpt"));
    Hierarchy g = Hierarchy::load(tmp.file("ckpt"));
    TilePrediction a = h.predict(tiles[0]), b = g.predict(tiles[0]);
    ASSERT_EQ(a.labels.size(), tiles[0].num_voxels());
    EXPECT_EQ(a.probs, b.probs) << arch;
    EXPECT_EQ(a.labels, b.labels);
    for (size_t i = 0; i < a.labels.size(); ++i) {
      float s = a.probs[3 * i] + a.probs[3 * i + 1] + a.probs[3 * i + 2];
      EXPECT_NEAR(s, 1.0f, 1e-5f);
      int best = 0;
      if (a.probs[3 * i] < 0.5f) best = a.probs[3 * i + 1] >= a.probs[3 * i + 2] ? 1 : 2;
      EXPECT_EQ(a.labels[i], best);
    }
    const CheckpointMeta& r = g.meta();
    EXPECT_EQ(r.ground_net.arch, m.ground_net.arch);
    EXPECT_EQ(r.ground_net.z_out, m.ground_net.z_out);
    EXPECT_EQ(r.norm.names, m.norm.names);
    EXPECT_EQ(r.norm.mean, m.norm.mean);
    EXPECT_EQ(r.voxel.tile_z, m.voxel.tile_z);
    EXPECT_DOUBLE_EQ(r.voxel.dtm_open, m.voxel.dtm_open);
    EXPECT_EQ(r.class_map.tree, (std::vector<int>{4, 5}));
    EXPECT_EQ(r.git_revision, "abc1234");
    EXPECT_EQ(r.data_digest, m.data_digest);
    // Batched prediction equals one-by-one prediction.
    auto both = g.predict(std::vector<const VoxelTile*>{&tiles[0], &tiles[1]});
    EXPECT_EQ(both[1].labels, g.predict(tiles[1]).labels);
  }
}

TEST(Hierarchy, SaveReplacesAtomicallyAndLeavesNoTemp) {
  test::TempDir tmp;
  auto tiles = test::synth_tiles(1, 4);
  Hierarchy a(small_meta(tiles), 1), b(small_meta(tiles), 2);
  a.save(tmp.file("ck"));
  b.save(tmp.file("ck"));
  Hierarchy c = Hierarchy::load(tmp.file("ck"));
  EXPECT_EQ(c.predict(tiles[0]).probs, b.predict(tiles[0]).probs);
  int entries = 0;
  for (const auto& e : fs::directory_iterator(tmp.path())) {
    (void)e;
    ++entries;
  }
  EXPECT_EQ(entries, 1);
}

TEST(Hierarchy, BadCheckpointsAndTilesAreClearErrors) {
  test::TempDir tmp;
  auto tiles = test::synth_tiles(1, 5);
  EXPECT_THROW(Hierarchy::load(tmp.file("nothing")), Error);
  Hierarchy h(small_meta(tiles), 1);
  h.save(tmp.file("ck"));
  fs::remove(tmp.file("ck/split.pt"));
  try {
    Hierarchy::load(tmp.file("ck"));
    FAIL() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("split.pt"), std::string::npos);
  }
  {
    std::ofstream f(tmp.file("ck/model.yaml"));
    f << "format_version: [";
  }
  EXPECT_THROW(read_meta(tmp.file("ck/model.yaml")), Error);
  // A tile without a feature the model needs.
  VoxelTile t = tiles[0];
  t.feature_names[3] = "something_else";
  EXPECT_THROW(h.predict(t), Error);
  // A tile voxelized at another voxel size.
  VoxelTile u = tiles[0];
  u.voxel_size = 1.0;
  EXPECT_THROW(h.predict(u), Error);
  // A checkpoint trained on 1x and 2x voxel sizes accepts 2x tiles (and records its scales), not 3x.
  {
    CheckpointMeta m2 = h.meta();
    m2.voxel_scales = {1.0, 2.0};
    Hierarchy h2(m2, 3);
    VoxelTile w = tiles[0];
    w.voxel_size = 2 * m2.voxel.voxel_size;
    EXPECT_EQ(h2.predict(w).labels.size(), w.num_voxels());
    w.voxel_size = 3 * m2.voxel.voxel_size;
    EXPECT_THROW(h2.predict(w), Error);
    h2.save(tmp.file("ck2"));
    EXPECT_EQ(read_meta(tmp.file("ck2/model.yaml")).voxel_scales, (std::vector<double>{1.0, 2.0}));
  }
  // Empty tile: empty prediction.
  VoxelTile e = tiles[0];
  e.coords.clear();
  e.features.clear();
  e.labels.clear();
  EXPECT_TRUE(h.predict(e).labels.empty());
}

TEST(Hierarchy, NongroundSplitInputUsesOnlyGroundFreeVoxels) {
  auto tiles = test::synth_tiles(1, 6);
  CheckpointMeta m = small_meta(tiles);
  m.split_input = "nonground";
  Hierarchy h(m, 3);
  TilePrediction p = h.predict(tiles[0]);
  ASSERT_EQ(p.labels.size(), tiles[0].num_voxels());
  for (size_t i = 0; i < p.labels.size(); ++i) {
    if (p.probs[3 * i] >= 0.5f) {
      // S did not run on this voxel: building/tree split is the neutral 50/50 of P(non-ground).
      EXPECT_NEAR(p.probs[3 * i + 1], p.probs[3 * i + 2], 1e-6f);
      EXPECT_EQ(p.labels[i], kGround);
    }
  }
}

namespace {
// The tile with its x/y grid mirrored in x (and optionally x and y swapped).
VoxelTile mirrored(VoxelTile t, bool swap_xy) {
  for (auto& c : t.coords) {
    c[0] = static_cast<int16_t>(t.nx - 1 - c[0]);
    if (swap_xy) std::swap(c[0], c[1]);
  }
  if (swap_xy) std::swap(t.nx, t.ny);
  return t;
}
float max_abs_diff(const std::vector<float>& a, const std::vector<float>& b) {
  float d = 0;
  for (size_t i = 0; i < a.size(); ++i) d = std::max(d, std::abs(a[i] - b[i]));
  return d;
}
}  // namespace

TEST(Hierarchy, TestTimeAugmentationIsInvariantToTheAveragedSymmetries) {
  set_model_threads(1);
  auto tiles = test::synth_tiles(1, 8);
  ASSERT_EQ(tiles[0].nx, tiles[0].ny);
  for (const char* arch : {"pillar2d", "pillar2d_zout", "unet3d"}) {
    Hierarchy h(small_meta(tiles, arch), 5);
    const VoxelTile& t = tiles[0];
    const VoxelTile m = mirrored(t, false), ms = mirrored(t, true);
    // Without augmentation a mirrored tile gets other probabilities (the nets are not symmetric);
    // with the mirror averaged in, the same ones, voxel for voxel, up to float rounding.
    const float asym = max_abs_diff(h.predict(t).probs, h.predict(m).probs);
    auto p2 = h.predict({&t}, 2).front(), m2 = h.predict({&m}, 2).front();
    ASSERT_EQ(p2.probs.size(), 3 * t.num_voxels());
    const float inv2 = max_abs_diff(p2.probs, m2.probs);
    EXPECT_GT(asym, 1e-6f) << arch;
    EXPECT_LT(inv2, 1e-6f) << arch;
    EXPECT_LT(100 * inv2, asym) << arch;
    EXPECT_GT(max_abs_diff(p2.probs, h.predict(t).probs), 1e-6f) << arch;
    // All 8 symmetries: invariant to mirror + swap as well; 4 are not.
    auto p8 = h.predict({&t}, 8).front(), s8 = h.predict({&ms}, 8).front();
    const float inv8 = max_abs_diff(p8.probs, s8.probs);
    const float asym4 = max_abs_diff(h.predict({&t}, 4).front().probs, h.predict({&ms}, 4).front().probs);
    EXPECT_LT(inv8, 1e-6f) << arch;
    EXPECT_LT(100 * inv8, asym4) << arch;
    for (size_t i = 0; i < p8.labels.size(); ++i)
      EXPECT_NEAR(p8.probs[3 * i] + p8.probs[3 * i + 1] + p8.probs[3 * i + 2], 1.0f, 1e-5f);
  }
  Hierarchy h(small_meta(tiles), 5);
  EXPECT_THROW(h.predict({&tiles[0]}, 0), Error);
  EXPECT_THROW(h.predict({&tiles[0]}, 9), Error);
}

TEST(FeatureNorm, FitsMeanAndStdAndReordersByName) {
  auto tiles = test::synth_tiles(2, 8);
  FeatureNorm n = FeatureNorm::fit(tiles);
  ASSERT_EQ(n.size(), tiles[0].num_features());
  const int r = voxel_feature_index("r"), hag = voxel_feature_index("hag");
  EXPECT_EQ(n.std[size_t(r)], 0.0f);  // no colour in training: constant
  EXPECT_GT(n.std[size_t(hag)], 0.0f);
  {
    // A feature constant in training is fed as 0 at inference, whatever its value.
    VoxelTile c = tiles[0];
    for (size_t i = 0; i < c.num_voxels(); ++i) c.features[i * c.num_features() + size_t(r)] = 0.7f;
    std::vector<float> out = n.apply(c, "c");
    for (size_t i = 0; i < c.num_voxels(); ++i) EXPECT_EQ(out[i * n.size() + size_t(r)], 0.0f);
  }
  VoxelTile t = tiles[0];
  // Swap two feature columns and their names: normalised output must not change.
  std::vector<float> before = n.apply(t, "t");
  const size_t f = t.num_features();
  std::swap(t.feature_names[0], t.feature_names[2]);
  for (size_t i = 0; i < t.num_voxels(); ++i) std::swap(t.features[i * f], t.features[i * f + 2]);
  EXPECT_EQ(n.apply(t, "t"), before);
}
