// Tile augmentation (no torch): exact 90-degree grid rotations and flips (the
// voxel features are invariant to rotations about z), and voxel dropout that
// mimics sparser captures, and return-feature dropout that mimics captures
// without return information.
#pragma once
#include <cstdint>

#include "data/core/config.hpp"
#include "data/tiles/voxel.hpp"

namespace terraseg {

struct AugmentConfig {
  bool rot90 = true;               // random multiple of 90 degrees (square tiles)
  bool flip = true;                // random mirror
  double voxel_drop_prob = 0.3;    // probability that a tile is thinned
  double voxel_keep_min = 0.5;     // thinned tiles keep a uniform fraction in [keep_min, 1] of their voxels
  double returns_drop_prob = 0.2;  // probability that a tile's return features are cleared
  template <class V>
  void visit(V& v) {
    v("rot90", rot90, "random 90-degree grid rotation of each training tile (exact, free)");
    v("flip", flip, "random mirror of each training tile");
    v("voxel_drop_prob", voxel_drop_prob, "probability that a training tile is thinned (density augmentation)",
      config::in_range<double>(0.0, 1.0));
    v("voxel_keep_min", voxel_keep_min, "a thinned tile keeps a uniform fraction in [voxel_keep_min, 1] of its voxels",
      config::in_range<double>(0.05, 1.0));
    v("returns_drop_prob", returns_drop_prob,
      "probability that a training tile loses its return features (multi_return, not_last_return, has_returns "
      "set to 0), so the model also works on captures without return information (photogrammetry, meshes)",
      config::in_range<double>(0.0, 1.0));
  }
};

// Applies dihedral transform k in [0, 8): k & 3 quarter turns, then mirror x if k & 4.
// Coordinates, column_anchor and nx/ny are transformed; features are unchanged.
void dihedral_transform(VoxelTile& t, int k);

// Random augmentation of a copy of `t`, fully determined by `seed`.
VoxelTile augment_tile(const VoxelTile& t, const AugmentConfig& cfg, uint64_t seed);

}  // namespace terraseg
