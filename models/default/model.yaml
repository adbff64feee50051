# terraseg checkpoint: everything inference needs besides ground.pt / split.pt
format_version: 1
ground_net:
  # network: pillar2d (2.5D: z as channels, 2D U-Net over x/y) or unet3d (dense 3D U-Net)
  arch: "pillar2d"
  # U-Net down-sampling levels
  depth: 3
  # U-Net channels at full resolution (doubled per level)
  base_channels: 16
  # normalisation layers: batch, group or none
  norm: "batch"
  # dropout probability in the head and bottleneck
  dropout: 0.1
  # per-voxel embedding width (pillar2d)
  point_channels: 16
  # voxels per vertical bin when z becomes channels (pillar2d)
  z_bin: 4
  # channels per vertical bin (pillar2d)
  z_embed: 4
  # hidden width of the per-voxel classification head
  head_channels: 32
  # dense vertical extent in voxels of unet3d; higher voxels are clamped
  unet3d_z_max: 48
  # pillar2d: the 2D U-Net also outputs z_out channels per height bin (nz/z_bin * z_out maps); each voxel gathers those of its own bin (height-resolved column context); 0 = off
  z_out: 4
split_net:
  # network: pillar2d (2.5D: z as channels, 2D U-Net over x/y) or unet3d (dense 3D U-Net)
  arch: "pillar2d"
  # U-Net down-sampling levels
  depth: 3
  # U-Net channels at full resolution (doubled per level)
  base_channels: 16
  # normalisation layers: batch, group or none
  norm: "batch"
  # dropout probability in the head and bottleneck
  dropout: 0.1
  # per-voxel embedding width (pillar2d)
  point_channels: 16
  # voxels per vertical bin when z becomes channels (pillar2d)
  z_bin: 4
  # channels per vertical bin (pillar2d)
  z_embed: 4
  # hidden width of the per-voxel classification head
  head_channels: 32
  # dense vertical extent in voxels of unet3d; higher voxels are clamped
  unet3d_z_max: 48
  # pillar2d: the 2D U-Net also outputs z_out channels per height bin (nz/z_bin * z_out maps); each voxel gathers those of its own bin (height-resolved column context); 0 = off
  z_out: 4
voxel:
  # voxel edge in metres (all of x, y, z)
  voxel_size: 0.5
  # tile core footprint in voxels per side (core side = tile_xy * voxel_size metres)
  tile_xy: 64
  # voxels of overlap added on every side of the core (context; labels are owned by the core)
  halo: 8
  # vertical voxels per tile: tile_z * voxel_size metres above the anchor fit (48 m default)
  tile_z: 96
  # what voxel layer 0 is anchored to: 'ground' = terrain-following (per column: coarse DTM of the tile minus z_margin, so voxel z encodes height above ground and tall buildings fit on slopes) or 'tile_min' = one flat anchor per tile (tile_min_percentile of z minus z_margin); points outside the vertical range are clamped to the first/last layer
  z_anchor: "ground"
  # metres below the anchor surface that still fit in the grid (layer 0 = anchor - z_margin)
  z_margin: 3
  # metres: DTM cell size (lowest point per cell) for z_anchor ground
  dtm_cell: 2
  # metres: width of the DTM's morphological opening (removes objects narrower than this)
  dtm_open: 20
  # metres: width of the box smoothing applied to the opened DTM (0 = none)
  dtm_smooth: 6
  # percent: low z percentile of a tile used by z_anchor tile_min and by the z_tile feature
  tile_min_percentile: 1
  # voxels: geometric features (linearity, planarity, sphericity, verticality, roughness) use the covariance of the (2r+1)^3 voxel neighbourhood, from per-voxel moment sums, each occupied voxel weighted equally
  geom_radius: 1
  # metres: roughness feature = min(1, sqrt(smallest covariance eigenvalue) / roughness_scale)
  roughness_scale: 0.25
  # metres: depth feature = min(1, (top of column - voxel z) / depth_scale)
  depth_scale: 10
class_map:
  # ASPRS codes that are ground
  ground: [2]
  # ASPRS codes that are building
  building: [6]
  # ASPRS codes that are tree (vegetation)
  tree: [3, 4, 5]
  # ASPRS code written for ground
  out_ground: 2
  # ASPRS code written for building
  out_building: 6
  # ASPRS code written for tree
  out_tree: 5
  # ASPRS code written for a point no step could label
  out_unlabelled: 1
features:
  names: [occupancy, count, z_rel, hag, z_tile, z_in_voxel, linearity, planarity, sphericity, verticality, roughness, depth, r, g, b, has_colour, multi_return, not_last_return, has_returns]
  mean: [1, 0.454708785, 0.147904396, 0.337186068, 0.101573996, 0.492713869, 0.359771997, 0.436739534, 0.106318772, 0.273579806, 0.451759875, 0.225739703, 0.180337787, 0.201973021, 0.142589331, 0.441234827, 0.280279219, 0.186027288, 0.603319883]
  std: [0, 0.150476709, 0.126153916, 0.271306783, 0.12431331, 0.276959717, 0.257205963, 0.284750581, 0.155936018, 0.339511544, 0.39163512, 0.341672212, 0, 0, 0, 0, 0.431655794, 0.37709254, 0.489208549]
split_input: all
height_scale: 10
voxel_scales: [1, 2, 4]
stages_trained: [ground, split]
data_digest: fnv1a64:b5f98441c4339b98
git_revision: 24b1be1d6e5f72da7c556168fadd1af9c53daa56
created_utc: 2026-12-18T19:25:32Z
command: /tmp/lp/s9t/bin/terraseg-train --data experiments/out/xr_ret_all/stores/montpellier5.h5 --data experiments/out/xr_ret_all/stores/fr_bat.h5 --data experiments/out/xr_ret_all/stores/fr_centre.h5 --data experiments/out/xr_ret_all/stores/fr_bridge.h5 --data experiments/out/xr_ret_all/stores/toronto.h5 --data experiments/out/xr_ret_all/stores/stbarth.h5 --data experiments/out/xr_ret_all/stores/delft.h5 --data experiments/out/xr_ret_all/stores/rgb_sample_c.h5 --data experiments/out/xr_ret_all/stores/rgb_lidarprod.h5 --data experiments/out/xr_ret_all/stores/sparse_west.h5 --data experiments/out/xr_ret_all/stores/savoie.h5 --data experiments/out/xr_ret_all/stores/corsica.h5 --data experiments/out/xr_ret_all/stores/pyrenees.h5 --data experiments/out/xr_ret_all/stores/warsaw.h5 --data experiments/out/xr_ret_all/stores/synth_air.h5 --data experiments/out/xr_ret_all/stores/synth_uav.h5 --data experiments/out/xr_ret_all/stores/montpellier5_v1.0.h5 --data experiments/out/xr_ret_all/stores/montpellier5_v2.0.h5 --data experiments/out/xr_ret_all/stores/fr_bat_v1.0.h5 --data experiments/out/xr_ret_all/stores/fr_bat_v2.0.h5 --data experiments/out/xr_ret_all/stores/fr_centre_v1.0.h5 --data experiments/out/xr_ret_all/stores/fr_centre_v2.0.h5 --data experiments/out/xr_ret_all/stores/fr_bridge_v1.0.h5 --data experiments/out/xr_ret_all/stores/fr_bridge_v2.0.h5 --data experiments/out/xr_ret_all/stores/toronto_v1.0.h5 --data experiments/out/xr_ret_all/stores/toronto_v2.0.h5 --data experiments/out/xr_ret_all/stores/stbarth_v1.0.h5 --data experiments/out/xr_ret_all/stores/stbarth_v2.0.h5 --data experiments/out/xr_ret_all/stores/delft_v1.0.h5 --data experiments/out/xr_ret_all/stores/delft_v2.0.h5 --data experiments/out/xr_ret_all/stores/rgb_sample_c_v1.0.h5 --data experiments/out/xr_ret_all/stores/rgb_sample_c_v2.0.h5 --data experiments/out/xr_ret_all/stores/rgb_lidarprod_v1.0.h5 --data experiments/out/xr_ret_all/stores/rgb_lidarprod_v2.0.h5 --data experiments/out/xr_ret_all/stores/sparse_west_v1.0.h5 --data experiments/out/xr_ret_all/stores/sparse_west_v2.0.h5 --data experiments/out/xr_ret_all/stores/savoie_v1.0.h5 --data experiments/out/xr_ret_all/stores/savoie_v2.0.h5 --data experiments/out/xr_ret_all/stores/corsica_v1.0.h5 --data experiments/out/xr_ret_all/stores/corsica_v2.0.h5 --data experiments/out/xr_ret_all/stores/pyrenees_v1.0.h5 --data experiments/out/xr_ret_all/stores/pyrenees_v2.0.h5 --data experiments/out/xr_ret_all/stores/warsaw_v1.0.h5 --data experiments/out/xr_ret_all/stores/warsaw_v2.0.h5 --data experiments/out/xr_ret_all/stores/synth_air_v1.0.h5 --data experiments/out/xr_ret_all/stores/synth_air_v2.0.h5 --data experiments/out/xr_ret_all/stores/synth_uav_v1.0.h5 --data experiments/out/xr_ret_all/stores/synth_uav_v2.0.h5 --output experiments/out/xr_ret_all/foldall/run --config experiments/recipe_returns.yaml --set epochs=48 --set max_tiles_per_epoch=240 --set threads=2 --quiet
epoch: 48
val_weighted_f1: -1
val_f1: []
val_iou: []
