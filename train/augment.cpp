#include "train/augment.hpp"

#include <random>

namespace terraseg {

void dihedral_transform(VoxelTile& t, int k) {
  const int turns = k & 3;
  const bool mirror = (k & 4) != 0;
  for (int r = 0; r < turns; ++r) {
    // (x, y) -> (ny - 1 - y, x): a quarter turn; dims swap.
    const int nx = t.nx, ny = t.ny;
    for (auto& c : t.coords) {
      int16_t x = c[0], y = c[1];
      c[0] = static_cast<int16_t>(ny - 1 - y);
      c[1] = x;
    }
    if (t.column_anchor.size() == size_t(nx) * size_t(ny)) {
      std::vector<float> a(t.column_anchor.size());
      for (int x = 0; x < nx; ++x)
        for (int y = 0; y < ny; ++y) a[size_t(ny - 1 - y) * nx + x] = t.column_anchor[size_t(x) * ny + y];
      t.column_anchor.swap(a);
    }
    t.nx = ny;
    t.ny = nx;
  }
  if (mirror) {
    for (auto& c : t.coords) c[0] = static_cast<int16_t>(t.nx - 1 - c[0]);
    if (t.column_anchor.size() == size_t(t.nx) * size_t(t.ny)) {
      std::vector<float> a(t.column_anchor.size());
      for (int x = 0; x < t.nx; ++x)
        for (int y = 0; y < t.ny; ++y) a[size_t(t.nx - 1 - x) * t.ny + y] = t.column_anchor[size_t(x) * t.ny + y];
      t.column_anchor.swap(a);
    }
  }
}

VoxelTile augment_tile(const VoxelTile& src, const AugmentConfig& cfg, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  VoxelTile t = src;
  int k = 0;
  if (cfg.rot90 && t.nx == t.ny) k |= static_cast<int>(rng() % 4);
  if (cfg.flip && (rng() & 1)) k |= 4;
  if (k) dihedral_transform(t, k);
  if (u(rng) < cfg.voxel_drop_prob && t.num_voxels() > 16) {
    const double keep = cfg.voxel_keep_min + (1.0 - cfg.voxel_keep_min) * u(rng);
    const size_t n = t.num_voxels(), f = t.num_features();
    size_t w = 0;
    for (size_t i = 0; i < n; ++i) {
      if (u(rng) >= keep) continue;
      t.coords[w] = t.coords[i];
      for (size_t j = 0; j < f; ++j) t.features[w * f + j] = t.features[i * f + j];
      if (!t.labels.empty()) t.labels[w] = t.labels[i];
      if (!t.point_count.empty()) t.point_count[w] = t.point_count[i];
      ++w;
    }
    if (w >= 2) {
      t.coords.resize(w);
      t.features.resize(w * f);
      if (!t.labels.empty()) t.labels.resize(w);
      if (!t.point_count.empty()) t.point_count.resize(w);
    } else {
      t = src;  // never thin a tile to nothing
      if (k) dihedral_transform(t, k);
    }
  }
  if (cfg.returns_drop_prob > 0 && u(rng) < cfg.returns_drop_prob) {
    const size_t f = t.num_features();
    for (size_t j = 0; j < f; ++j) {
      const std::string& name = t.feature_names[j];
      if (name != "multi_return" && name != "not_last_return" && name != "has_returns") continue;
      for (size_t i = 0; i < t.num_voxels(); ++i) t.features[i * f + j] = 0.f;
    }
  }
  return t;
}

}  // namespace terraseg
