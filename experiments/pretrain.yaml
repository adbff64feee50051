# Pre-training settings of experiments/pretrain.sh (the shipped models/default):
# the 2.5D pillar U-Net with the height-resolved gather (z_out 4), colour-blind,
# 48 epochs of 180 tiles (4101 s of training with one torch thread on the shared 2-core machine, 2026-12-12).
# Every other option: configs/train.yaml defaults.
epochs: 48
max_tiles_per_epoch: 180
batch_size: 6
lr: 0.003
lr_schedule: "cosine"
threads: 1
seed: 1
blind_features: [r, g, b, has_colour]
ground_net:
  z_out: 4
split_net:
  z_out: 4
