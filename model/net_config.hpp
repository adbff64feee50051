// Architecture hyper-parameters of one segmentation network (model G or S).
// Plain struct with visit(): YAML-configurable, stored in checkpoints. No torch here.
#pragma once
#include <string>

#include "data/core/config.hpp"

namespace terraseg {

struct NetConfig {
  // "pillar2d": 2.5D U-Net. Each occupied voxel is embedded by a small MLP; the
  //   embeddings are pooled per (x, y) column and per coarse z bin (z becomes
  //   channels), a 2D U-Net runs over x/y, and a per-voxel head combines the
  //   voxel's own embedding, its height and the U-Net output of its column.
  //   Cost grows with occupied voxels + nx*ny, not with nx*ny*nz.
  // "unet3d": a genuine dense 3D U-Net over the tile (z cropped to unet3d_z_max).
  std::string arch = "pillar2d";
  int depth = 3;                // down-sampling levels of the U-Net
  int base_channels = 16;       // channels at full resolution (doubles per level)
  std::string norm = "batch";   // batch | group | none
  double dropout = 0.1;         // dropout in the per-voxel head (and U-Net bottleneck)
  int point_channels = 16;      // per-voxel embedding width (pillar2d)
  int z_bin = 4;                // voxels per z bin when z becomes channels (pillar2d)
  int z_embed = 4;              // channels per z bin (pillar2d)
  int head_channels = 32;       // hidden width of the per-voxel head
  int unet3d_z_max = 48;        // dense vertical extent of unet3d (higher voxels are clamped)
  int z_out = 0;                // pillar2d: U-Net output channels per z bin gathered per voxel (0 = off)

  template <class V>
  void visit(V& v) {
    v("arch", arch, "network: pillar2d (2.5D: z as channels, 2D U-Net over x/y) or unet3d (dense 3D U-Net)",
      config::one_of({"pillar2d", "unet3d"}));
    v("depth", depth, "U-Net down-sampling levels", config::in_range<int>(1, 6));
    v("base_channels", base_channels, "U-Net channels at full resolution (doubled per level)",
      config::in_range<int>(2, 256));
    v("norm", norm, "normalisation layers: batch, group or none", config::one_of({"batch", "group", "none"}));
    v("dropout", dropout, "dropout probability in the head and bottleneck", config::in_range<double>(0.0, 0.9));
    v("point_channels", point_channels, "per-voxel embedding width (pillar2d)", config::in_range<int>(2, 256));
    v("z_bin", z_bin, "voxels per vertical bin when z becomes channels (pillar2d)", config::in_range<int>(1, 64));
    v("z_embed", z_embed, "channels per vertical bin (pillar2d)", config::in_range<int>(1, 64));
    v("head_channels", head_channels, "hidden width of the per-voxel classification head",
      config::in_range<int>(2, 512));
    v("unet3d_z_max", unet3d_z_max, "dense vertical extent in voxels of unet3d; higher voxels are clamped",
      config::in_range<int>(4, 512));
    v("z_out", z_out,
      "pillar2d: the 2D U-Net also outputs z_out channels per height bin (nz/z_bin * z_out maps); each voxel "
      "gathers those of its own bin (height-resolved column context); 0 = off",
      config::in_range<int>(0, 64));
  }
};

}  // namespace terraseg
