// Post step 4: building -> tree among multi-return pulses on sparse inputs (infer/sparse_vegetation.hpp).
#include <gtest/gtest.h>

#include <random>

#include "data/core/classes.hpp"
#include "data/core/error.hpp"
#include "data/tiles/voxel.hpp"
#include "infer/postprocess.hpp"
#include "infer/sparse_vegetation.hpp"

using namespace terraseg;

namespace {
// 60 x 60 m at 1 pt/m^2: ground (single returns), a 10 x 10 m roof at 6 m (single returns) and an
// 8 x 8 m crown at 8 m whose returns are one of several. Model S called both building.
struct Scene {
  PointCloud cloud;
  PointLabels pl;
  std::vector<uint8_t> returns;
  size_t roof_begin = 0, crown_begin = 0;
};
Scene sparse_scene(uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  Scene s;
  auto add = [&](float x0, float y0, float side, float z, uint8_t label, uint8_t ret) {
    for (int i = 0; i < int(side * side); ++i) {
      s.cloud.xyz.emplace_back(x0 + side * u(rng), y0 + side * u(rng), z + 0.3f * u(rng));
      s.pl.label.push_back(label);
      s.pl.p_ground.push_back(label == kGround ? 0.9f : 0.1f);
      s.pl.p_building.push_back(0.8f);
      s.returns.push_back(ret);
    }
  };
  add(0, 0, 60, 0, kGround, return_bits(1, 1));
  s.roof_begin = s.cloud.size();
  add(5, 5, 10, 6, kBuilding, return_bits(1, 1));
  s.crown_begin = s.cloud.size();
  add(40, 40, 8, 8, kBuilding, return_bits(1, 3));
  return s;
}
size_t count(const PointLabels& pl, size_t from, size_t to, uint8_t label) {
  size_t n = 0;
  for (size_t i = from; i < to; ++i) n += pl.label[i] == label;
  return n;
}
}  // namespace

TEST(SparseVegetation, BuildingAmongMultiReturnPulsesBecomesTreeAndRoofsStay) {
  Scene s = sparse_scene(1);
  const SparseVegetationReport r = sparse_vegetation(s.cloud, &s.returns, s.pl, SparseVegetationConfig{});
  EXPECT_TRUE(r.ran);
  const size_t n = s.cloud.size();
  EXPECT_EQ(count(s.pl, s.crown_begin, n, kTree), n - s.crown_begin);
  EXPECT_EQ(r.to_tree, n - s.crown_begin);
  EXPECT_EQ(count(s.pl, s.roof_begin, s.crown_begin, kBuilding), s.crown_begin - s.roof_begin);
  EXPECT_EQ(count(s.pl, 0, s.roof_begin, kGround), s.roof_begin);
  for (size_t i = s.crown_begin; i < n; ++i) ASSERT_LT(s.pl.p_building[i], 0.5f);  // the probabilities agree
}

TEST(SparseVegetation, DenseInputsAreLeftToTheModel) {
  Scene s = sparse_scene(2);
  const PointLabels before = s.pl;
  SparseVegetationConfig cfg;
  cfg.input_density = 20;  // the runner measured a dense file
  EXPECT_FALSE(sparse_vegetation(s.cloud, &s.returns, s.pl, cfg).ran);
  EXPECT_EQ(s.pl.label, before.label);
  cfg.input_density = -1;  // the tile's own density (1 pt/m^2) is below a raised bar only
  cfg.max_density = 0.5;
  EXPECT_FALSE(sparse_vegetation(s.cloud, &s.returns, s.pl, cfg).ran);
  EXPECT_EQ(s.pl.label, before.label);
}

TEST(SparseVegetation, WithoutReturnInformationNothingChanges) {
  Scene s = sparse_scene(3);
  const PointLabels before = s.pl;
  EXPECT_FALSE(sparse_vegetation(s.cloud, nullptr, s.pl, SparseVegetationConfig{}).ran);
  std::vector<uint8_t> single(s.cloud.size(), return_bits(1, 1));  // a single-return sensor
  EXPECT_FALSE(sparse_vegetation(s.cloud, &single, s.pl, SparseVegetationConfig{}).ran);
  std::vector<uint8_t> short_returns(3, return_bits(1, 2));  // not one per point
  EXPECT_FALSE(sparse_vegetation(s.cloud, &short_returns, s.pl, SparseVegetationConfig{}).ran);
  EXPECT_EQ(s.pl.label, before.label);
}

TEST(SparseVegetation, RunsAsTheLastPostStepAndCanBeTurnedOff) {
  Scene s = sparse_scene(4);
  PostprocessConfig post;
  post.ground_hybrid.enabled = post.ground_components.enabled = post.crf.enabled = false;
  post.building_clean.enabled = false;
  PointLabels off = s.pl;
  post.sparse_vegetation.enabled = false;
  EXPECT_EQ(postprocess(s.cloud, false, 1.0, off, post, nullptr, &s.returns).sparse_to_tree, 0u);
  EXPECT_EQ(off.label, s.pl.label);
  post.sparse_vegetation.enabled = true;
  const PostprocessReport rep = postprocess(s.cloud, false, 1.0, s.pl, post, nullptr, &s.returns);
  EXPECT_EQ(rep.sparse_to_tree, s.cloud.size() - s.crown_begin);
  EXPECT_EQ(rep.sparse_tiles, 1u);
}

TEST(SparseVegetation, OptionsAreValidated) {
  SparseVegetationConfig cfg;
  EXPECT_THROW(config::apply(cfg, YAML::Load("neighbors: 0"), "bad.yaml"), Error);
  EXPECT_THROW(config::apply(cfg, YAML::Load("min_multi_return: 1.5"), "bad.yaml"), Error);
  EXPECT_THROW(config::apply(cfg, YAML::Load("max_density: -1"), "bad.yaml"), Error);
  EXPECT_THROW(config::apply(cfg, YAML::Load("input_density: 3"), "bad.yaml"), Error);  // not an option
}
