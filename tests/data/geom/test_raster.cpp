// Tests of the raster window min/max and opening (data/geom/raster.hpp),
// against a direct square-window reference.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "data/geom/raster.hpp"

using namespace terraseg;

namespace {

// Direct (2r+1)^2 window, clipped, skipping `skip` cells.
std::vector<float> direct(const std::vector<float>& g, int cols, int rows, int r, raster::Extreme op,
                          const float* skip) {
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> out(g.size());
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) {
      float best = op == raster::Extreme::min ? inf : -inf;
      for (int b = std::max(0, y - r); b <= std::min(rows - 1, y + r); ++b)
        for (int a = std::max(0, x - r); a <= std::min(cols - 1, x + r); ++a) {
          const float v = g[size_t(b) * cols + a];
          if (skip && v == *skip) continue;
          best = op == raster::Extreme::min ? std::min(best, v) : std::max(best, v);
        }
      out[size_t(y) * cols + x] = best;
    }
  return out;
}

std::vector<float> random_raster(int cols, int rows, uint32_t seed, float empty_fraction) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> z(-5.f, 20.f), u(0.f, 1.f);
  std::vector<float> g(size_t(cols) * rows);
  for (float& v : g) v = u(rng) < empty_fraction ? std::numeric_limits<float>::infinity() : z(rng);
  return g;
}

}  // namespace

TEST(Raster, WindowMinMaxMatchDirectSquareOnNonSquareRaster) {
  const int cols = 13, rows = 7;
  const std::vector<float> g = random_raster(cols, rows, 3, 0.f);
  for (int r : {1, 2, 5})
    for (auto op : {raster::Extreme::min, raster::Extreme::max}) {
      std::vector<float> got = g;
      raster::window_extreme(got, cols, rows, r, op);
      EXPECT_EQ(got, direct(g, cols, rows, r, op, nullptr)) << "radius " << r;
    }
}

TEST(Raster, RadiusZeroWithoutSkipLeavesTheRaster) {
  std::vector<float> g = random_raster(5, 4, 1, 0.f), before = g;
  raster::window_extreme(g, 5, 4, 0, raster::Extreme::min);
  raster::opening(g, 5, 4, 0);
  EXPECT_EQ(g, before);
}

TEST(Raster, SkippedCellsAreLeftOutOfTheWindows) {
  const int cols = 11, rows = 9;
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<float> g = random_raster(cols, rows, 7, 0.4f);
  std::vector<float> got = g;
  raster::window_extreme(got, cols, rows, 2, raster::Extreme::max, &inf);
  EXPECT_EQ(got, direct(g, cols, rows, 2, raster::Extreme::max, &inf));
  // A window of skipped cells only gives -inf for max.
  std::vector<float> all_empty(12, inf);
  raster::window_extreme(all_empty, 4, 3, 1, raster::Extreme::max, &inf);
  for (float v : all_empty) EXPECT_EQ(v, -inf);
}

TEST(Raster, OpeningRemovesNarrowPeaksAndKeepsWideOnes) {
  // 1 cell spike on a flat floor goes; a 5 x 5 plateau stays (radius 1).
  const int n = 12;
  std::vector<double> g(size_t(n) * n, 0.0);
  g[size_t(2) * n + 2] = 9.0;
  for (int y = 5; y < 10; ++y)
    for (int x = 5; x < 10; ++x) g[size_t(y) * n + x] = 4.0;
  raster::opening(g, n, n, 1);
  EXPECT_EQ(g[size_t(2) * n + 2], 0.0);
  for (int y = 5; y < 10; ++y)
    for (int x = 5; x < 10; ++x) EXPECT_EQ(g[size_t(y) * n + x], 4.0) << x << "," << y;
}

TEST(Raster, OpeningOverOccupiedCellsMatchesMinThenResetThenMax) {
  const int cols = 10, rows = 8;
  const float inf = std::numeric_limits<float>::infinity();
  const std::vector<float> g = random_raster(cols, rows, 11, 0.3f);
  std::vector<float> eroded = direct(g, cols, rows, 1, raster::Extreme::min, &inf);
  for (size_t k = 0; k < g.size(); ++k)
    if (g[k] == inf) eroded[k] = inf;
  const std::vector<float> want = direct(eroded, cols, rows, 1, raster::Extreme::max, &inf);
  std::vector<float> got = g;
  raster::opening(got, cols, rows, 1, &inf);
  EXPECT_EQ(got, want);
}

TEST(Raster, SlopedOpeningKeepsTerrainUpToItsSlopeAndCutsNarrowBlocks) {
  // A ramp of 0.4 m per metre (cells 2 m apart), a 3 x 3 cell block 6 m high on it.
  const int cols = 20, rows = 12;
  const double cell = 2.0;
  std::vector<double> ramp(size_t(cols) * rows);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) ramp[size_t(y) * cols + x] = 0.4 * cell * x;
  // Cone of 0.5 per metre: the ramp is kept everywhere, its upslope border included.
  std::vector<double> got = ramp;
  raster::opening_sloped(got, cols, rows, 4, cell, 0.5, static_cast<const double*>(nullptr));
  for (size_t k = 0; k < got.size(); ++k) EXPECT_NEAR(got[k], ramp[k], 1e-9) << "cell " << k;
  // The flat opening cuts the upslope border down by up to slope * radius.
  std::vector<double> flat = ramp;
  raster::opening(flat, cols, rows, 4);
  EXPECT_NEAR(flat[size_t(5) * cols + cols - 1], ramp[size_t(5) * cols + cols - 1] - 0.4 * cell * 4, 1e-9);
  // The block is cut down to within slope * its half-width (plus the ramp) of the terrain.
  std::vector<double> block = ramp;
  for (int y = 4; y < 7; ++y)
    for (int x = 8; x < 11; ++x) block[size_t(y) * cols + x] += 6.0;
  raster::opening_sloped(block, cols, rows, 4, cell, 0.5, static_cast<const double*>(nullptr));
  const size_t centre = size_t(5) * cols + 9;
  EXPECT_LT(block[centre] - ramp[centre], 0.5 * cell * 2 + 1e-9);
  EXPECT_GT(block[centre] - ramp[centre], 0.0);
  // A steeper ramp than the cone is cut like by a flat opening at the border.
  std::vector<double> steep(size_t(cols) * rows);
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x) steep[size_t(y) * cols + x] = 1.0 * cell * x;
  std::vector<double> s2 = steep;
  raster::opening_sloped(s2, cols, rows, 4, cell, 0.5, static_cast<const double*>(nullptr));
  EXPECT_LT(s2[size_t(5) * cols + cols - 1], steep[size_t(5) * cols + cols - 1] - 1.0);
}

TEST(Raster, SlopedOpeningLeavesSkippedCellsOut) {
  const float inf = std::numeric_limits<float>::infinity();
  // Two flat patches at 0 and 10 m separated by empty cells: neither pulls the other down (as in
  // opening(), the skipped cells come out with the max pass's values: nobody reads them).
  const int cols = 9, rows = 3;
  std::vector<float> g(size_t(cols) * rows, inf);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < 3; ++x) g[size_t(y) * cols + x] = 0.f;
    for (int x = 6; x < 9; ++x) g[size_t(y) * cols + x] = 10.f;
  }
  std::vector<float> got = g;
  raster::opening_sloped(got, cols, rows, 2, 1.0, 1.0, &inf);
  for (int y = 0; y < rows; ++y) {
    for (int x = 0; x < 3; ++x) EXPECT_FLOAT_EQ(got[size_t(y) * cols + x], 0.f);
  }
  // The higher patch is not pulled down by the lower one (out of its reach past the empty cells).
  for (int y = 0; y < rows; ++y)
    for (int x = 6; x < 9; ++x) EXPECT_FLOAT_EQ(got[size_t(y) * cols + x], 10.f);
}
