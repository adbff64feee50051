// Tiny synthetic labelled voxel tiles for the model/train tests: a sloped
// ground plane, one box building and one round tree per tile, sampled as
// points and voxelized by the real voxelizer (so the features are genuine).
#pragma once
#include <cmath>
#include <random>
#include <vector>

#include "data/tiles/voxel.hpp"

namespace terraseg::test {

inline VoxelConfig tiny_voxel_config() {
  VoxelConfig c;
  c.voxel_size = 0.5;
  c.tile_xy = 16;
  c.halo = 4;
  c.tile_z = 32;
  c.dtm_open = 8.0;
  c.dtm_smooth = 2.0;
  return c;
}

inline VoxelTile synth_tile(const VoxelConfig& cfg, int index, unsigned seed, double density = 6.0) {
  std::mt19937 rng(seed * 7919u + static_cast<unsigned>(index));
  std::uniform_real_distribution<float> u(0.f, 1.f);
  const float lo = -static_cast<float>(cfg.halo_m()), ext = static_cast<float>(cfg.tile_size_m() + 2 * cfg.halo_m());
  std::vector<float> x, y, z;
  std::vector<uint8_t> cls;
  auto add = [&](float px, float py, float pz, uint8_t c) {
    x.push_back(px);
    y.push_back(py);
    z.push_back(pz);
    cls.push_back(c);
  };
  const float slope = 0.05f * (u(rng) - 0.5f);
  auto ground_z = [&](float px, float py) { return slope * (px + py) + 0.05f * (u(rng) - 0.5f); };
  // Building: box [bx, bx+bw] x [by, by+bw], height bh; tree: crown centre, radius.
  const float bw = 3.0f + 2.0f * u(rng), bh = 3.0f + 4.0f * u(rng);
  const float bx = lo + 1.0f + (ext * 0.5f - bw - 1.0f) * u(rng), by = lo + 1.0f + (ext - bw - 2.0f) * u(rng);
  const float tr = 1.5f + u(rng), tx = lo + ext * 0.55f + (ext * 0.45f - 2 * tr) * u(rng) + tr,
              ty = lo + tr + (ext - 2 * tr) * u(rng), th = 3.0f + 3.0f * u(rng);
  const int n_ground = static_cast<int>(density * ext * ext);
  for (int i = 0; i < n_ground; ++i) {
    float px = lo + ext * u(rng), py = lo + ext * u(rng);
    bool under_building = px > bx && px < bx + bw && py > by && py < by + bw;
    if (under_building) {
      add(px, py, ground_z(bx, by) + bh + 0.03f * u(rng), 1);  // roof
    } else {
      add(px, py, ground_z(px, py), 0);
    }
  }
  const int n_wall = static_cast<int>(density * 4 * bw * bh * 0.3);
  for (int i = 0; i < n_wall; ++i) {
    float t = bw * u(rng), h = bh * u(rng);
    int side = static_cast<int>(u(rng) * 4) % 4;
    float px = side == 0 ? bx + t : side == 1 ? bx + bw : side == 2 ? bx + t : bx;
    float py = side == 0 ? by : side == 1 ? by + t : side == 2 ? by + bw : by + t;
    add(px, py, ground_z(bx, by) + h, 1);
  }
  const int n_tree = static_cast<int>(density * 6 * tr * tr);
  for (int i = 0; i < n_tree; ++i) {
    float a = 6.2831853f * u(rng), r = tr * std::sqrt(u(rng)), dz = tr * (2 * u(rng) - 1) * 0.8f;
    add(tx + r * std::cos(a), ty + r * std::sin(a), ground_z(tx, ty) + th + dz, 2);
  }
  for (int i = 0; i < static_cast<int>(density * 2); ++i) add(tx + 0.1f * u(rng), ty, ground_z(tx, ty) + th * u(rng), 2);
  TilePoints pts;
  pts.n = x.size();
  pts.x = x.data();
  pts.y = y.data();
  pts.z = z.data();
  pts.cls = cls.data();
  VoxelTile t = voxelize_points(pts, cfg, Eigen::Vector2d(100.0 * index, 0.0), 50.0);
  t.tile_ix = index;
  return t;
}

inline std::vector<VoxelTile> synth_tiles(int n, unsigned seed, double density = 6.0) {
  std::vector<VoxelTile> out;
  VoxelConfig cfg = tiny_voxel_config();
  for (int i = 0; i < n; ++i) out.push_back(synth_tile(cfg, i, seed, density));
  return out;
}

}  // namespace terraseg::test
