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
  names: [occupancy, count, z_rel, hag, z_tile, z_in_voxel, linearity, planarity, sphericity, verticality, roughness, depth, r, g, b, has_colour]
  mean: [1, 0.442805558, 0.175198436, 0.339694142, 0.117469758, 0.494196981, 0.388154089, 0.475395203, 0.115012407, 0.25663802, 0.457594246, 0.233527422, 0.0919675529, 0.103225462, 0.0706721172, 0.229396448]
  std: [0, 0.165831149, 0.125440627, 0.259111732, 0.127054751, 0.282747924, 0.239033237, 0.268392265, 0.147970423, 0.312526643, 0.359160393, 0.336976409, 0, 0, 0, 0]
split_input: all
height_scale: 10
stages_trained: [ground, split]
data_digest: fnv1a64:f2e40ecf5f4f43d0
git_revision: 32c7bd0116a818caac009b3040f38e16cf6f10fa
created_utc: 2026-12-12T17:58:45Z
command: /tmp/s2/bin/terraseg-train --data /tmp/s2/pre/train_dense_mnx_bat.h5 --data /tmp/s2/pre/train_dense_mnx_bridge.h5 --data /tmp/s2/pre/train_dense_mnx_crop_1.h5 --data /tmp/s2/pre/train_dense_mnx_crop_2.h5 --data /tmp/s2/pre/train_montpellier.h5 --data /tmp/s2/pre/train_stbarth.h5 --data /tmp/s2/pre/train_synth_air.h5 --data /tmp/s2/pre/train_synth_uav.h5 --val /tmp/s2/pre/val_montpellier_77055_627760.h5 --output /tmp/s2/pre/run --config experiments/pretrain.yaml --set threads=1
epoch: 48
val_weighted_f1: 0.93065794357334031
val_f1: [0.95925769717418818, 0.92406007720504746, 0.9057948632659365]
val_iou: [0.9217053006970336, 0.85883984563434634, 0.82781083076388584]
