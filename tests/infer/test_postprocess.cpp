// Post-processing steps on synthetic point sets: the permutohedral filter
// against brute force, CRF smoothing, ground components, building cleaning.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "infer/crf.hpp"
#include "infer/permutohedral.hpp"
#include "infer/postprocess.hpp"

using namespace terraseg;

namespace {

// Normalised brute-force Gaussian filter.
std::vector<float> brute(const std::vector<float>& f, int d, const std::vector<float>& v) {
  const size_t n = v.size();
  std::vector<float> out(n);
  for (size_t i = 0; i < n; ++i) {
    double s = 0, w = 0;
    for (size_t j = 0; j < n; ++j) {
      double d2 = 0;
      for (int k = 0; k < d; ++k) d2 += (f[i * d + k] - f[j * d + k]) * (f[i * d + k] - f[j * d + k]);
      const double g = std::exp(-0.5 * d2);
      s += g * v[j];
      w += g;
    }
    out[i] = static_cast<float>(s / w);
  }
  return out;
}

double corr(const std::vector<float>& a, const std::vector<float>& b) {
  double ma = 0, mb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    ma += a[i];
    mb += b[i];
  }
  ma /= a.size();
  mb /= b.size();
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

}  // namespace

TEST(Permutohedral, ApproximatesGaussianFilter) {
  for (int d : {2, 3, 5}) {
    std::mt19937 rng(7 + d);
    std::uniform_real_distribution<float> U(0, 6);
    const size_t n = 800;
    std::vector<float> f(n * d), v(n);
    for (auto& x : f) x = U(rng);
    // A smooth signal plus noise: filtering must recover the smooth part.
    for (size_t i = 0; i < n; ++i) v[i] = std::sin(f[i * d]) + 0.3f * (U(rng) - 3.0f);
    PermutohedralLattice lat;
    lat.init(f.data(), d, n);
    EXPECT_GT(lat.num_lattice_points(), 0u);
    std::vector<float> out(n);
    lat.filter_normalized(v.data(), out.data(), 1);
    const auto ref = brute(f, d, v);
    EXPECT_GT(corr(out, ref), 0.9) << "d=" << d;
    // Filtering a constant gives the constant back.
    std::vector<float> ones(n, 2.5f), o2(n);
    lat.filter_normalized(ones.data(), o2.data(), 1);
    for (float x : o2) EXPECT_NEAR(x, 2.5f, 1e-3);
  }
}

TEST(Permutohedral, FarApartPointsDoNotInteract) {
  std::vector<float> f = {0, 0, 0, 0.1f, 100, 100, 100.1f, 100};
  std::vector<float> v = {1, 1, 0, 0}, out(4);
  PermutohedralLattice lat;
  lat.init(f.data(), 2, 4);
  lat.filter_normalized(v.data(), out.data(), 1);
  EXPECT_NEAR(out[0], 1.f, 1e-4);
  EXPECT_NEAR(out[1], 1.f, 1e-4);
  EXPECT_NEAR(out[2], 0.f, 1e-4);
  EXPECT_NEAR(out[3], 0.f, 1e-4);
}

namespace {
// A flat roof (building, z = 6) next to a tree blob (z ~ 5..9), 10% of labels
// flipped at random, probabilities mildly confident.
struct Scene {
  PointCloud cloud;
  std::vector<uint8_t> truth;
  PointLabels pl;
};
Scene make_scene(bool colour, double flip = 0.12) {
  Scene s;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> U(0, 1);
  auto add = [&](Eigen::Vector3f p, uint8_t cls, std::array<uint16_t, 3> c) {
    s.cloud.xyz.push_back(p);
    if (colour) s.cloud.rgb.push_back(c);
    s.truth.push_back(cls);
  };
  for (float x = 0; x < 12; x += 0.35f)
    for (float y = 0; y < 12; y += 0.35f) add({x, y, 6.0f + 0.02f * U(rng)}, kBuilding, {200, 60, 50});
  for (int i = 0; i < 1500; ++i) {
    float a = 6.283f * U(rng), r = 3.5f * std::sqrt(U(rng));
    add({16.f + r * std::cos(a), 6.f + r * std::sin(a), 5.f + 4.f * U(rng)}, kTree, {40, 140, 40});
  }
  const size_t n = s.cloud.size();
  s.pl.label.resize(n);
  s.pl.p_ground.assign(n, 0.05f);
  s.pl.p_building.resize(n);
  for (size_t i = 0; i < n; ++i) {
    const bool wrong = U(rng) < flip;
    const uint8_t lab = wrong ? (s.truth[i] == kBuilding ? kTree : kBuilding) : s.truth[i];
    s.pl.label[i] = lab;
    s.pl.p_building[i] = lab == kBuilding ? 0.6f + 0.1f * U(rng) : 0.3f + 0.1f * U(rng);
  }
  return s;
}
size_t errors(const Scene& s) {
  size_t e = 0;
  for (size_t i = 0; i < s.truth.size(); ++i) e += s.pl.label[i] != s.truth[i];
  return e;
}
}  // namespace

TEST(Crf, SmoothsNoisyBuildingTreeLabels) {
  for (bool colour : {false, true}) {
    Scene s = make_scene(colour);
    const size_t before = errors(s);
    CrfConfig cfg;
    const uint64_t changed = crf_smooth(s.cloud, colour, 1.0, s.pl, cfg);
    const size_t after = errors(s);
    EXPECT_GT(changed, 0u);
    EXPECT_LT(after, before / 4) << "colour=" << colour << " before " << before << " after " << after;
    // Ground points are not touched by the CRF.
    for (size_t i = 0; i < s.pl.size(); ++i) EXPECT_NE(s.pl.label[i], kGround);
  }
}

TEST(Crf, DenseCrfKeepsConfidentUnaries) {
  // With zero pairwise weights the marginals equal the unaries.
  std::vector<Eigen::Vector3f> xyz = {{0, 0, 0}, {0.1f, 0, 0}, {0.2f, 0, 0}};
  std::vector<float> prob = {0.9f, 0.1f, 0.2f, 0.8f, 0.7f, 0.3f};
  DenseCrfParams p;
  p.w_appearance = 0;
  p.w_smooth = 0;
  auto q = prob;
  dense_crf(xyz, nullptr, 2, q, p);
  for (size_t i = 0; i < q.size(); ++i) EXPECT_NEAR(q[i], prob[i], 1e-4);
}

TEST(GroundComponents, SmallAndFloatingGroundBecomeNonGround) {
  PointCloud c;
  PointLabels pl;
  std::vector<uint8_t> truth;
  auto add = [&](Eigen::Vector3f p, uint8_t lab, uint8_t t, float pb) {
    c.xyz.push_back(p);
    pl.label.push_back(lab);
    pl.p_ground.push_back(lab == kGround ? 0.8f : 0.1f);
    pl.p_building.push_back(pb);
    truth.push_back(t);
  };
  // Ground plane 40 x 40 m, gently sloped.
  for (float x = 0; x < 40; x += 0.5f)
    for (float y = 0; y < 40; y += 0.5f) add({x, y, 0.05f * x}, kGround, kGround, 0.5f);
  // A roof 8 x 8 m at 7 m, mislabelled ground (large component, floating).
  for (float x = 10; x < 18; x += 0.4f)
    for (float y = 10; y < 18; y += 0.4f) add({x, y, 0.05f * x + 7.0f}, kGround, kBuilding, 0.9f);
  // A tiny isolated ground cluster in a tree crown (small component), S says tree.
  for (int i = 0; i < 20; ++i) add({30.f + 0.1f * (i % 5), 30.f + 0.1f * (i / 5), 1.5f + 5.0f}, kGround, kTree, 0.1f);
  // Model G's P(ground) is 0.8 everywhere: at the default floating_p_max (0.7) it is sure of the roof, which then
  // stays ground; the floating test below is the one of a G that is not sure (floating_p_max 0.95).
  {
    PointLabels sure = pl;
    PostprocessReport r;
    ground_components(c, sure, GroundComponentsConfig(), r);
    EXPECT_EQ(r.ground_floating, 0u);
  }
  GroundComponentsConfig cfg;
  cfg.floating_p_max = 0.95;
  PostprocessReport rep;
  ground_components(c, pl, cfg, rep);
  size_t wrong = 0;
  for (size_t i = 0; i < truth.size(); ++i) wrong += pl.label[i] != truth[i];
  EXPECT_EQ(rep.ground_small, 20u);
  size_t roof = 0;
  for (uint8_t t : truth) roof += t == kBuilding;
  EXPECT_EQ(rep.ground_floating, roof);
  EXPECT_EQ(wrong, 0u);
  // Without the floating test the roof (a large component) stays ground.
  GroundComponentsConfig off = cfg;
  off.floating = false;
  PointLabels pl2 = pl;
  for (size_t i = 0; i < truth.size(); ++i) pl2.label[i] = kGround;
  PostprocessReport rep2;
  ground_components(c, pl2, off, rep2);
  EXPECT_EQ(rep2.ground_small, 20u);
  EXPECT_EQ(rep2.ground_floating, 0u);
  size_t roof_ground = 0;
  for (size_t i = 0; i < truth.size(); ++i) roof_ground += truth[i] == kBuilding && pl2.label[i] == kGround;
  EXPECT_EQ(roof_ground, roof);
}

TEST(GroundComponents, NearestDecisionUsesNonGroundNeighbours) {
  PointCloud c;
  PointLabels pl;
  // A tree crown (tree) with a few points inside wrongly labelled ground; model S
  // (p_building) says building for them, the nearest neighbours say tree.
  for (int i = 0; i < 200; ++i) {
    c.xyz.push_back({float(i % 10) * 0.3f, float(i / 10) * 0.3f, 8.0f});
    pl.label.push_back(i % 20 == 0 ? kGround : kTree);
    pl.p_ground.push_back(0.5f);
    pl.p_building.push_back(0.9f);
  }
  GroundComponentsConfig cfg;
  cfg.s_decision = "nearest";
  cfg.floating = false;
  PostprocessReport rep;
  ground_components(c, pl, cfg, rep);
  EXPECT_EQ(rep.ground_small, 10u);
  for (uint8_t l : pl.label) EXPECT_EQ(l, kTree);
}

TEST(BuildingClean, ColourGathersBuildingPoints) {
  // Roof edge points mislabelled tree but with the roof's colour, beside a
  // real tree with foliage colour: the local colour CRF must give the edge
  // back to the building and leave the tree alone.
  Scene s = make_scene(true, 0.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> U(0, 1);
  size_t edge = 0;
  for (size_t i = 0; i < s.cloud.size(); ++i)
    if (s.truth[i] == kBuilding && s.cloud.xyz[i].x() > 10.5f) {
      s.pl.label[i] = kTree;
      s.pl.p_building[i] = 0.4f;
      ++edge;
    }
  ASSERT_GT(edge, 50u);
  const size_t before = errors(s);
  BuildingCleanConfig cfg;
  uint64_t region = 0;
  building_clean(s.cloud, 1.0, s.pl, cfg, &region);
  EXPECT_GT(region, edge);
  EXPECT_LT(errors(s), before / 3) << "before " << before << " after " << errors(s);
}

TEST(Postprocess, SkipsBuildingCleanWithoutRgb) {
  Scene s = make_scene(false);
  PostprocessConfig cfg;
  auto rep = postprocess(s.cloud, false, 1.0, s.pl, cfg);
  EXPECT_TRUE(rep.clean_skipped_no_rgb);
  EXPECT_EQ(rep.clean_changed, 0u);
}

TEST(GroundComponents, SparseGroundIsNotBrokenIntoSmallComponents) {
  // Ground at about 0.3 pts/m² (one point per ~1.8 m), like aircraft city data:
  // with fixed 1 m connectivity cells every point is its own component.
  PointCloud c;
  PointLabels pl;
  for (float x = 0; x < 100; x += 1.8f)
    for (float y = 0; y < 100; y += 1.8f) {
      c.xyz.push_back({x, y, 0.02f * x});
      pl.label.push_back(kGround);
      pl.p_ground.push_back(0.9f);
      pl.p_building.push_back(0.2f);
    }
  GroundComponentsConfig cfg;  // density-adaptive by default
  cfg.floating = false;
  PointLabels a = pl;
  PostprocessReport ra;
  ground_components(c, a, cfg, ra);
  EXPECT_EQ(ra.ground_small, 0u);
  for (uint8_t l : a.label) EXPECT_EQ(l, kGround);
  // Without the scaling the same ground is rejected almost entirely.
  cfg.reference_density = 0;
  PointLabels b = pl;
  PostprocessReport rb;
  ground_components(c, b, cfg, rb);
  EXPECT_GT(rb.ground_small, c.size() * 9 / 10);
}

TEST(GroundComponents, MeshSamplesSkipTheFloatingTestUnlessAsked) {
  PostprocessConfig cfg;
  ASSERT_TRUE(cfg.ground_components.floating);
  EXPECT_TRUE(post_for_input(cfg, false).ground_components.floating);
  EXPECT_FALSE(post_for_input(cfg, true).ground_components.floating);
  EXPECT_TRUE(post_for_input(cfg, true).ground_components.enabled) << "the small-component test stays";
  cfg.ground_components.floating_on_meshes = true;
  EXPECT_TRUE(post_for_input(cfg, true).ground_components.floating);
  cfg.ground_components.floating = false;
  EXPECT_FALSE(post_for_input(cfg, false).ground_components.floating);
}

TEST(GroundComponents, SlopedOpeningKeepsASteepSlopeButNotARoof) {
  // Ground rising 0.3 m per metre over a 40 x 40 m tile, a roof 8 x 8 m at 7 m on it (called ground).
  PointCloud c;
  PointLabels pl;
  std::vector<uint8_t> truth;
  auto add = [&](Eigen::Vector3f p, uint8_t t) {
    c.xyz.push_back(p);
    pl.label.push_back(kGround);
    pl.p_ground.push_back(0.8f);
    pl.p_building.push_back(t == kBuilding ? 0.9f : 0.5f);
    truth.push_back(t);
  };
  for (float x = 0; x < 40; x += 0.5f)
    for (float y = 0; y < 40; y += 0.5f) add({x, y, 0.3f * x}, kGround);
  for (float x = 10; x < 18; x += 0.4f)
    for (float y = 10; y < 18; y += 0.4f) add({x, y, 0.3f * x + 7.0f}, kBuilding);
  auto run = [&](double slope, size_t& slope_floating, size_t& roof_floating) {
    GroundComponentsConfig cfg;
    cfg.floating_slope = slope;
    cfg.floating_p_max = 0.95;  // P(ground) 0.8: G unsure enough for the test to apply
    PointLabels q = pl;
    PostprocessReport rep;
    ground_components(c, q, cfg, rep);
    slope_floating = roof_floating = 0;
    for (size_t i = 0; i < truth.size(); ++i)
      if (q.label[i] != kGround) (truth[i] == kGround ? slope_floating : roof_floating)++;
  };
  size_t roof = 0;
  for (uint8_t t : truth) roof += t == kBuilding;
  size_t flat_slope, flat_roof, cone_slope, cone_roof;
  run(0.0, flat_slope, flat_roof);
  run(0.5, cone_slope, cone_roof);
  // The flat 16 m opening cuts the upslope border of the tile down by up to 0.3 x 8 m: that ground floats.
  EXPECT_GT(flat_slope, 500u);
  EXPECT_EQ(flat_roof, roof);
  // The cone of 0.5 m per metre keeps the whole slope and still takes the roof off the ground.
  EXPECT_EQ(cone_slope, 0u);
  EXPECT_EQ(cone_roof, roof);
}
