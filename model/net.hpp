// Internal: the torch modules behind Hierarchy, and the batch builder the
// trainer shares with inference. Include only from model/*.cpp and
// train/*.cpp (torch headers compile slowly).
#pragma once
#include <torch/torch.h>

#include <string>
#include <vector>

#include "data/tiles/voxel.hpp"
#include "model/checkpoint.hpp"
#include "model/net_config.hpp"

namespace terraseg::net {

// Batch/group/no normalisation for 1D ([N, C]), 2D or 3D feature maps.
struct NormImpl : torch::nn::Module {
  NormImpl(const std::string& kind, int channels, int dim);
  torch::Tensor forward(const torch::Tensor& x);
  torch::nn::BatchNorm1d bn1{nullptr};
  torch::nn::BatchNorm2d bn2{nullptr};
  torch::nn::BatchNorm3d bn3{nullptr};
  torch::nn::GroupNorm gn{nullptr};
};
TORCH_MODULE(Norm);

// Two (conv 3 -> norm -> ReLU) in 2D or 3D.
struct ConvBlockImpl : torch::nn::Module {
  ConvBlockImpl(int dim, int in, int out, const std::string& norm);
  torch::Tensor forward(torch::Tensor x);
  int dim;
  torch::nn::Conv2d c2a{nullptr}, c2b{nullptr};
  torch::nn::Conv3d c3a{nullptr}, c3b{nullptr};
  Norm na{nullptr}, nb{nullptr};
};
TORCH_MODULE(ConvBlock);

// Encoder-decoder with skip connections, 2D or 3D; output has `base` channels
// at input resolution. Inputs are zero-padded to a multiple of 2^depth.
struct UNetImpl : torch::nn::Module {
  UNetImpl(int dim, int in, int base, int depth, const std::string& norm, double dropout);
  torch::Tensor forward(torch::Tensor x);
  int dim, depth;
  double dropout;
  std::vector<ConvBlock> enc, dec;
  std::vector<torch::nn::ConvTranspose2d> up2;
  std::vector<torch::nn::ConvTranspose3d> up3;
};
TORCH_MODULE(UNet);

// The tensors of a minibatch of tiles (all with the same nx, ny).
struct Batch {
  int64_t B = 0, nx = 0, ny = 0;
  torch::Tensor feats;  // [N, C+1] float: normalised features + height channel (last)
  torch::Tensor col;    // [N] long: b*nx*ny + x*ny + y
  torch::Tensor z;      // [N] long: voxel z (clamped to [0, tile_z))
  torch::Tensor label;  // [N] long: Class per voxel (kIgnore when unknown)
  std::vector<int64_t> offsets;  // first voxel of each tile, plus total
  std::vector<std::vector<int64_t>> voxel_ids;  // per tile: which tile voxels are in the batch (subset when masked)
};
// masks: optional per tile a keep flag per voxel (empty = keep all).
Batch make_batch(const std::vector<const VoxelTile*>& tiles, const CheckpointMeta& meta,
                 const std::vector<std::vector<uint8_t>>* masks = nullptr);

// One segmentation network (G or S): per-voxel logits [N, 2].
struct SegNetImpl : torch::nn::Module {
  SegNetImpl(const NetConfig& cfg, int in_features, int tile_z, int num_classes = 2);
  torch::Tensor forward(const Batch& b);
  // Zeroes the first-layer weights that read input feature columns `cols` (p1 for pillar2d; the
  // first 3D convolution and the head for unet3d): the output no longer depends on those features.
  void zero_feature_inputs(const std::vector<int64_t>& cols);
  NetConfig cfg;
  int in_features, tile_z, nzb = 1, zc = 1;
  // pillar2d
  torch::nn::Linear p1{nullptr}, p2{nullptr}, zproj{nullptr};
  Norm pn1{nullptr}, pn2{nullptr};
  torch::nn::Conv2d stem{nullptr};  // 1x1: z-profile channels -> base (keeps the first 3x3 conv cheap)
  Norm stem_norm{nullptr};
  torch::nn::Conv2d zout{nullptr};  // 1x1: base -> nzb * z_out (when z_out > 0)
  // both
  UNet unet{nullptr};
  torch::nn::Linear h1{nullptr}, h2{nullptr};
  torch::nn::Dropout hdrop{nullptr};
};
TORCH_MODULE(SegNet);

struct HierarchyImpl {
  CheckpointMeta meta;
  SegNet ground{nullptr}, split{nullptr};
};

// Targets of the two stages from voxel labels: G 0 ground / 1 non-ground,
// S 0 building / 1 tree; -100 where not a target (ignored).
torch::Tensor ground_target(const torch::Tensor& label);
torch::Tensor split_target(const torch::Tensor& label);
constexpr int64_t kIgnoreIndex = -100;

}  // namespace terraseg::net
