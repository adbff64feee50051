# The dense 3D U-Net baseline of experiments/compare_arch.sh: same data, seed,
# learning rate and schedule as experiments/pretrain.yaml, trained for about the
# same wall-clock time on the 2-core machine (a dense 3D step costs ~11x a pillar
# step there: 0.32 against 3.47 tiles/s, one torch thread each, run side by side).
epochs: 10
max_tiles_per_epoch: 96
batch_size: 6
lr: 0.003
lr_schedule: "cosine"
threads: 1
seed: 1
blind_features: [r, g, b, has_colour]
ground_net:
  arch: "unet3d"
  base_channels: 8
split_net:
  arch: "unet3d"
  base_channels: 8
