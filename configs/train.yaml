# training epochs in total
epochs: 60
# tiles per minibatch and process (the global minibatch is batch_size x world size)
batch_size: 6
# Adam learning rate
lr: 0.002
# Adam weight decay (L2)
weight_decay: 0.0001
# constant or cosine (decay to 5% of lr over the epochs)
lr_schedule: "cosine"
# seed of initialisation, shuffling, augmentation and dropout
seed: 1
# torch threads (0 = all cores)
threads: 0
# which networks train: ground (G), split (S) or both
stage: "both"
# none, or ground: keep model G fixed (fine-tuning S only)
freeze: "none"
# loss class weights from training voxel counts: none, inv_sqrt or inv
class_weighting: "inv_sqrt"
# what model S sees: all voxels, or only nonground ones (truth in training, G's output at inference); its loss is always on non-ground voxels only
split_input: "all"
# background threads reading and augmenting the next training tiles (0 = read in the training thread)
prefetch_workers: 1
# stop after this many epochs in this invocation (0 = never; to test --resume)
stop_after: 0
# use at most this many (shuffled) training tiles per epoch (0 = all)
max_tiles_per_epoch: 0
# train also on the rotated copies terraseg-prepare wrote
use_rotated_tiles: true
# metres per unit of the network's height channel (z * voxel_size / height_scale)
height_scale: 10
# tile features the networks never see (fed as 0, like a feature constant over the training data), e.g. [r, g, b, has_colour] for a colour-blind model trained on coloured synthetic data; names from the tile store
blind_features: []
# slices per minibatch and rank, whose gradients are summed (BatchNorm statistics and dropout per slice, as on that many ranks); must divide batch_size
micro_batches: 1
# how training tiles are read from the stores
data:
  # memory bound of the training tile loader per process, in MiB: tiles are read from the stores on demand and read ahead only within this bound (train/tile_stream.hpp)
  max_resident_mb: 1024
# architecture of model G (ground vs non-ground)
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
  z_out: 0
# architecture of model S (building vs tree on non-ground voxels)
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
  z_out: 0
# on-the-fly augmentation of training tiles
augment:
  # random 90-degree grid rotation of each training tile (exact, free)
  rot90: true
  # random mirror of each training tile
  flip: true
  # probability that a training tile is thinned (density augmentation)
  voxel_drop_prob: 0.3
  # a thinned tile keeps a uniform fraction in [voxel_keep_min, 1] of its voxels
  voxel_keep_min: 0.5
  # probability that a training tile loses its return features (multi_return, not_last_return, has_returns set to 0), so the model also works on captures without return information (photogrammetry, meshes)
  returns_drop_prob: 0.2
