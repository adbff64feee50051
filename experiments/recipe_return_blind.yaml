# The return-blind recipe: experiments/cross_region.sh's and models/default's until 2026-12-18
# evening (every cross-region run logged before then that says "the recipe" used it, as
# experiments/recipe.yaml). It is experiments/recipe.yaml with the return features blind too. Colour
# and return numbers were left out because they are absent from much of the data and from
# photogrammetric and mesh inputs. It was replaced by the return-aware recipe, which scored higher on
# both training seeds (experiments/logs/cross_region_recipes.md). Run it with
#   CONFIG=experiments/recipe_return_blind.yaml bash experiments/cross_region.sh OUT
epochs: 10
max_tiles_per_epoch: 120
batch_size: 6
lr: 0.003
lr_schedule: "cosine"
threads: 1
seed: 1
blind_features: [r, g, b, has_colour, multi_return, not_last_return, has_returns]
ground_net:
  z_out: 4
split_net:
  z_out: 4
