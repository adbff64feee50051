// Post-processing step 1b (infer/building_refine.hpp): building/tree refinement from
// planar roof segments and multi-return scatter, on synthetic tiles.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "data/core/classes.hpp"
#include "data/core/error.hpp"
#include "data/tiles/voxel.hpp"
#include "infer/building_refine.hpp"
#include "infer/postprocess.hpp"

using namespace terraseg;

namespace {

enum Part : uint8_t { kPartGround, kPartRoof, kPartTree, kPartLawn };

// A 40 x 40 m tile at `density` pts/m^2 of ground (the tile size of the shipped model with its halo):
// flat ground, a 14 x 14 m flat roof 8 m up (single returns), a tree crown (ellipsoid 4 m radius,
// 3 m half-height, 10 m up, points through its volume, multi-return) and, when `lawn`, a 10 x 10 m
// flat non-ground patch 0.2 m up (low vegetation).
struct Scene {
  PointCloud cloud;
  std::vector<uint8_t> part, ret;
};

Scene scene(double density, bool lawn = false, unsigned seed = 3) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(0.f, 1.f);
  std::normal_distribution<float> noise(0.f, 0.03f);
  Scene s;
  auto add = [&](float x, float y, float z, Part p, uint8_t ret) {
    s.cloud.xyz.emplace_back(x, y, z + noise(rng));
    s.part.push_back(p);
    s.ret.push_back(ret);
  };
  const size_t n = size_t(density * 1600);
  for (size_t i = 0; i < n; ++i) {
    const float x = 40 * u(rng), y = 40 * u(rng);
    if (x > 4 && x < 18 && y > 4 && y < 18) {
      add(x, y, 8.f, kPartRoof, 0);
    } else if (lawn && x > 4 && x < 14 && y > 26 && y < 36) {
      add(x, y, 0.2f, kPartLawn, 0);
    } else {
      add(x, y, 0.f, kPartGround, 0);
    }
  }
  // Crown centred at (29, 29, 10): more points than its footprint's density (volume sampling).
  const size_t crown = size_t(density * 3.1416 * 16 * 1.5);
  for (size_t i = 0; i < crown;) {
    const float dx = 2 * u(rng) - 1, dy = 2 * u(rng) - 1, dz = 2 * u(rng) - 1;
    if (dx * dx + dy * dy + dz * dz > 1) continue;
    add(29 + 4 * dx, 29 + 4 * dy, 10 + 3 * dz, kPartTree, u(rng) < 0.8f ? uint8_t(kMultiReturn | kNotLastReturn) : 0);
    ++i;
  }
  return s;
}

// Model S wrong on both objects: the roof called tree (P(building) 0.2), the crown called building (0.7);
// ground right.
PointLabels wrong_model(const Scene& s) {
  PointLabels pl;
  for (uint8_t p : s.part) {
    pl.label.push_back(p == kPartGround ? kGround : p == kPartTree ? kBuilding : kTree);
    pl.p_ground.push_back(p == kPartGround ? 0.9f : 0.1f);
    pl.p_building.push_back(p == kPartTree ? 0.7f : 0.2f);
  }
  return pl;
}

BuildingRefineConfig on() {
  BuildingRefineConfig c;
  c.enabled = true;
  return c;
}

// Fraction of the points of `part` labelled `label`.
double fraction(const Scene& s, const PointLabels& pl, Part part, uint8_t label) {
  size_t n = 0, k = 0;
  for (size_t i = 0; i < s.part.size(); ++i)
    if (s.part[i] == part) {
      ++n;
      k += pl.label[i] == label;
    }
  return n ? double(k) / n : 0.0;
}

}  // namespace

TEST(BuildingRefine, FlatRoofAndTreeBlobAreRightAtSeveralDensities) {
  for (double density : {30.0, 8.0, 2.0}) {
    SCOPED_TRACE(density);
    Scene s = scene(density);
    PointLabels pl = wrong_model(s);
    const BuildingRefineReport rep = building_refine(s.cloud, &s.ret, pl, on());
    EXPECT_EQ(rep.skipped_sparse, 0u);
    EXPECT_GE(rep.roof_segments, 1u);
    EXPECT_GT(fraction(s, pl, kPartRoof, kBuilding), 0.95);
    EXPECT_GT(fraction(s, pl, kPartTree, kTree), 0.9);
    EXPECT_EQ(fraction(s, pl, kPartGround, kGround), 1.0);  // ground points are not touched
    size_t fixed = 0;  // every roof and crown point starts wrong: each one put right is one change
    for (size_t i = 0; i < s.part.size(); ++i)
      fixed += (s.part[i] == kPartRoof && pl.label[i] == kBuilding) || (s.part[i] == kPartTree && pl.label[i] == kTree);
    EXPECT_EQ(rep.to_building + rep.to_tree, fixed);
    // Changed points carry the geometric decision into the CRF that follows.
    for (size_t i = 0; i < s.part.size(); ++i)
      if (s.part[i] == kPartRoof && pl.label[i] == kBuilding) {
        EXPECT_GE(pl.p_building[i], 0.95f);
      }
  }
}

TEST(BuildingRefine, ModelIsKeptWhereItIsRight) {
  Scene s = scene(10.0);
  PointLabels pl = wrong_model(s);
  for (size_t i = 0; i < s.part.size(); ++i) {  // model right on both objects
    if (s.part[i] == kPartRoof) pl.label[i] = kBuilding, pl.p_building[i] = 0.8f;
    if (s.part[i] == kPartTree) pl.label[i] = kTree, pl.p_building[i] = 0.3f;
  }
  const PointLabels before = pl;
  const BuildingRefineReport rep = building_refine(s.cloud, &s.ret, pl, on());
  EXPECT_EQ(rep.to_building + rep.to_tree, 0u);
  EXPECT_EQ(pl.label, before.label);
}

TEST(BuildingRefine, ConfidentModelIsNotOverruled) {
  Scene s = scene(10.0);
  PointLabels pl = wrong_model(s);
  for (size_t i = 0; i < s.part.size(); ++i) {
    if (s.part[i] == kPartRoof) pl.p_building[i] = 0.01f;  // below p_floor 0.02
    if (s.part[i] == kPartTree) pl.p_building[i] = 0.99f;  // above p_ceiling 0.98
  }
  const BuildingRefineReport rep = building_refine(s.cloud, &s.ret, pl, on());
  EXPECT_EQ(rep.to_building + rep.to_tree, 0u);
  EXPECT_EQ(fraction(s, pl, kPartRoof, kTree), 1.0);
}

TEST(BuildingRefine, LowFlatVegetationIsNotARoof) {
  Scene s = scene(10.0, true);
  PointLabels pl = wrong_model(s);
  building_refine(s.cloud, &s.ret, pl, on());
  EXPECT_EQ(fraction(s, pl, kPartLawn, kTree), 1.0);  // planar and large, but 0.2 m above the ground
  EXPECT_GT(fraction(s, pl, kPartRoof, kBuilding), 0.95);
}

TEST(BuildingRefine, WithoutReturnsOnlyRoofsChange) {
  Scene s = scene(10.0);
  PointLabels pl = wrong_model(s);
  const BuildingRefineReport rep = building_refine(s.cloud, nullptr, pl, on());
  EXPECT_EQ(rep.to_tree, 0u);
  EXPECT_EQ(fraction(s, pl, kPartTree, kBuilding), 1.0);
  EXPECT_GT(fraction(s, pl, kPartRoof, kBuilding), 0.95);
}

TEST(BuildingRefine, TooSparseTilesAndDisabledStepChangeNothing) {
  Scene s = scene(0.2);  // spacing 2.2 m: radius 4 x 2.2 > max_radius 6 m
  PointLabels pl = wrong_model(s);
  const PointLabels before = pl;
  BuildingRefineReport rep = building_refine(s.cloud, &s.ret, pl, on());
  EXPECT_EQ(rep.skipped_sparse, 1u);
  EXPECT_EQ(pl.label, before.label);
  Scene d = scene(10.0);
  PointLabels pd = wrong_model(d);
  const PointLabels bd = pd;
  BuildingRefineConfig off = on();
  off.enabled = false;
  rep = building_refine(d.cloud, &d.ret, pd, off);
  EXPECT_EQ(pd.label, bd.label);
  EXPECT_EQ(pd.p_building, bd.p_building);
}

TEST(BuildingRefine, RunsAsStepOneBOfThePostProcessing) {
  Scene s = scene(10.0);
  PointLabels pl = wrong_model(s);
  PostprocessConfig cfg;
  cfg.ground_components.enabled = false;
  cfg.crf.enabled = false;
  cfg.building_clean.enabled = false;
  cfg.building_refine.enabled = true;
  const PostprocessReport rep = postprocess(s.cloud, false, 1.0, pl, cfg, nullptr, &s.ret);
  EXPECT_EQ(rep.refine_tiles, 1u);
  EXPECT_GT(rep.refine_to_building, 0u);
  EXPECT_GT(rep.refine_to_tree, 0u);
  EXPECT_GT(fraction(s, pl, kPartRoof, kBuilding), 0.95);
}

TEST(BuildingRefine, OptionValidation) {
  const std::vector<std::pair<std::string, std::function<void(BuildingRefineConfig&)>>> bad = {
      {"radius_spacing", [](BuildingRefineConfig& c) { c.radius_spacing = 0.5; }},
      {"min_radius", [](BuildingRefineConfig& c) { c.min_radius = 0; }},
      {"min_neighbors", [](BuildingRefineConfig& c) { c.min_neighbors = 2; }},
      {"max_l3", [](BuildingRefineConfig& c) { c.max_l3 = 1.5; }},
      {"max_slope_deg", [](BuildingRefineConfig& c) { c.max_slope_deg = 95; }},
      {"min_area", [](BuildingRefineConfig& c) { c.min_area = -1; }},
      {"p_floor", [](BuildingRefineConfig& c) { c.p_floor = -0.1; }},
      {"p_ceiling", [](BuildingRefineConfig& c) { c.p_ceiling = 2; }},
  };
  EXPECT_NO_THROW(config::validate(BuildingRefineConfig(), "test"));
  for (const auto& [key, set] : bad) {
    BuildingRefineConfig c;
    set(c);
    try {
      config::validate(c, "test");
      ADD_FAILURE() << key << ": accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
    }
  }
  // Inconsistent radii are refused when the step runs.
  Scene s = scene(10.0);
  PointLabels pl = wrong_model(s);
  BuildingRefineConfig c = on();
  c.min_radius = 8;
  c.max_radius = 4;
  EXPECT_THROW(building_refine(s.cloud, &s.ret, pl, c), Error);
  PointLabels short_labels;
  EXPECT_THROW(building_refine(s.cloud, &s.ret, short_labels, on()), Error);
}
