# Sourced by the training experiments (pretrain.sh, train_default.sh, mesh_colour.sh), from the
# repository root: install_checkpoint SRC NAME copies the checkpoint folder SRC (model.yaml, ground.pt,
# split.pt) to models/NAME through models/NAME.tmp, so that a failed copy leaves the old one in place.
install_checkpoint() {
  local src=$1 dst=models/$2
  rm -rf "$dst.tmp" && mkdir -p "$dst.tmp"
  cp "$src/model.yaml" "$src/ground.pt" "$src/split.pt" "$dst.tmp/"
  rm -rf "$dst" && mv "$dst.tmp" "$dst"
  echo "installed $src as $dst"
}
