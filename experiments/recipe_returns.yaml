# Return-aware variant of experiments/recipe.yaml (issue 13 experiment, 2026-12-18): the same recipe,
# but the networks see the return features (multi_return, not_last_return, has_returns); colour stays
# blind. returns_drop_prob (configs/train.yaml default 0.2) keeps a fifth of the training tiles
# without them, so that LiDAR without return numbers still works. Run:
#   CONFIG=experiments/recipe_returns.yaml EPOCHS=16 TILES=160 bash experiments/cross_region.sh OUT
# Result: experiments/logs/cross_region_recipes.md.
# Training recipe of experiments/cross_region.sh (every fold) and of the shipped models/default
# (experiments/train_default.sh, the same recipe with a larger budget): the 2.5D pillar U-Net pair
# of pretrain.yaml with the height-resolved gather (z_out 4), colour-blind and return-blind (colour
# and return numbers are absent from much of the data and from photogrammetric/mesh inputs: the
# model does not depend on them). The training data and the budget (epochs, max_tiles_per_epoch)
# are set by the scripts. Every other option: configs/train.yaml defaults (class_weighting inv_sqrt,
# on-the-fly rot90/flip and voxel thinning augmentation).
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
