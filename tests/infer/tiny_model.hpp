// A tiny untrained G/S pair for inference tests: depth 2, 8 channels, 32-voxel
// tiles with a 4-voxel halo (16 m tiles at 0.5 m, so file borders cut tiles).
#pragma once
#include "model/checkpoint.hpp"

namespace terraseg::test {

inline CheckpointMeta tiny_meta(int tile_z = VoxelConfig{}.tile_z) {
  CheckpointMeta m;
  m.norm.names = voxel_feature_names();
  m.norm.mean.assign(m.norm.names.size(), 0.f);
  m.norm.std.assign(m.norm.names.size(), 1.f);
  for (NetConfig* net : {&m.ground_net, &m.split_net}) {
    net->depth = 2;
    net->base_channels = 8;
    net->point_channels = 8;
    net->head_channels = 8;
  }
  m.voxel.tile_xy = 32;
  m.voxel.halo = 4;
  m.voxel.tile_z = tile_z;
  return m;
}

}  // namespace terraseg::test
