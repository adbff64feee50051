// The G/S model pair and its inference API (no torch in this header).
//
//   auto h = terraseg::Hierarchy::load("models/default");
//   terraseg::TilePrediction p = h.predict(tile);   // per occupied voxel
//
// Model G separates ground from non-ground; model S separates building from
// tree and is used on the voxels G calls non-ground. Probabilities are
// P(ground) = G0, P(building) = G1 * S0, P(tree) = G1 * S1.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "data/tiles/voxel.hpp"
#include "model/checkpoint.hpp"

namespace terraseg {

struct TilePrediction {
  std::vector<uint8_t> labels;  // per voxel of the tile: kGround, kBuilding or kTree
  std::vector<float> probs;     // per voxel 3 values (ground, building, tree), row-major
};

namespace net {
struct HierarchyImpl;  // torch modules (model/net.hpp)
}

class Hierarchy {
 public:
  // Fresh, randomly initialised networks for `meta` (seeded; deterministic), in eval mode.
  explicit Hierarchy(CheckpointMeta meta, uint64_t seed = 1);
  // Loads a checkpoint folder (model.yaml, ground.pt, split.pt); Error naming the folder on failure.
  static Hierarchy load(const std::string& dir);
  // Writes a checkpoint folder atomically (temp folder, then rename).
  void save(const std::string& dir) const;
  // Same, and `extra(temp_dir)` adds files to the folder before it appears (e.g. optimizer state).
  void save(const std::string& dir, const std::function<void(const std::string&)>& extra) const;

  // Per-voxel classes and probabilities of one tile. The tile's features are
  // matched by name to the checkpoint's feature list (Error when one is missing).
  // Thread-safe (networks are in eval mode, no autograd).
  TilePrediction predict(const VoxelTile& tile) const;
  // Several tiles of equal nx/ny in one forward pass each for G and S.
  // tta > 1: test-time augmentation, probabilities averaged over the first `tta`
  // of the 8 symmetries of the square x/y grid (1 = as is, 2 = + mirror in x,
  // 4 = + mirror in y and both, 8 = + the four with x and y swapped; the swapped
  // ones need nx == ny and are skipped otherwise). Costs tta forward passes.
  // voxel_scale: the tiles were voxelized at the checkpoint's voxel size times this
  // (density-adapted inference, infer/density_adapt.hpp); 1 = the checkpoint's.
  std::vector<TilePrediction> predict(const std::vector<const VoxelTile*>& tiles, int tta = 1,
                                      double voxel_scale = 1.0) const;

  // Sets to 0 the first-layer weights of G and S that read these features (indices into
  // meta().norm): the outputs stop depending on them, exactly as for a feature fed as 0.
  void zero_feature_inputs(const std::vector<size_t>& features);

  const CheckpointMeta& meta() const;
  CheckpointMeta& meta();
  // Weights size in bytes (float32), both networks.
  size_t num_parameters() const;

  std::shared_ptr<net::HierarchyImpl> impl() const { return impl_; }

 private:
  Hierarchy() = default;
  std::shared_ptr<net::HierarchyImpl> impl_;
};

// Torch intra-op threads; n <= 0 means all cores.
void set_model_threads(int n);

}  // namespace terraseg
