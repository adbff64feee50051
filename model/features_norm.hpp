// Per-feature normalisation of voxel features, fitted on training tiles and
// stored in the checkpoint, so inference normalises exactly like training.
#pragma once
#include <string>
#include <vector>

#include "data/tiles/voxel.hpp"

namespace terraseg {

struct FeatureNorm {
  std::vector<std::string> names;  // feature order the network expects
  std::vector<float> mean, std;    // per feature; std <= kConstantStd marks a feature that was
                                   // constant in training: it is fed as 0 whatever its value
  static constexpr float kConstantStd = 1.5e-6f;

  size_t size() const { return names.size(); }
  // Fits mean/std over every voxel of the tiles (which must share one feature list).
  static FeatureNorm fit(const std::vector<VoxelTile>& tiles);
  // For each of our names, its column in `tile` (Error naming `where` and the feature when missing).
  std::vector<int> columns_in(const VoxelTile& tile, const std::string& where) const;
  // Normalised features of `tile` in our order: num_voxels * size(), row-major;
  // (v - mean) / std clamped to [-8, 8], 0 for constant features and non-finite values.
  std::vector<float> apply(const VoxelTile& tile, const std::string& where) const;
};

// Running sums behind FeatureNorm::fit, for tiles that arrive one at a time
// (streamed stores) or in shares (one per rank: add the sums, then finish()).
struct FeatureMoments {
  std::vector<std::string> names;   // from the first tile added
  std::vector<double> sum, sq;      // per feature
  double count = 0;                 // voxels
  void add(const VoxelTile& tile);  // Error when its feature list differs
  FeatureNorm finish() const;       // Error when no tile was added
};

}  // namespace terraseg
