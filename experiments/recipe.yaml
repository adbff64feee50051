# Training recipe of experiments/cross_region.sh (every fold) and of the shipped models/default
# (experiments/train_default.sh, the same recipe with a larger budget): the 2.5D pillar U-Net pair
# of pretrain.yaml with the height-resolved gather (z_out 4), colour-blind (colour is absent from
# much of the data; coloured photogrammetry and meshes get models/colour) and return-aware: the
# networks see multi_return, not_last_return and has_returns. returns_drop_prob (configs/train.yaml
# default 0.2) trains a fifth of the tiles without them, so that LiDAR without return numbers still
# works. Return-aware since 2026-12-18 evening: over the 16 held-out units of cross_region.sh it
# scored 0.835 / 0.810 on two training seeds, against 0.828 / 0.807 for the return-blind recipe it
# replaced (experiments/recipe_return_blind.yaml; experiments/logs/cross_region_recipes.md, where
# this file ran as experiments/recipe_returns.yaml). The training data and the budget (epochs,
# max_tiles_per_epoch) are set by the scripts. Every other option: configs/train.yaml defaults
# (class_weighting inv_sqrt, on-the-fly rot90/flip and voxel thinning augmentation).
epochs: 10
max_tiles_per_epoch: 120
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
