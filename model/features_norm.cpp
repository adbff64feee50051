#include "model/features_norm.hpp"

#include <cmath>

#include "data/core/error.hpp"

namespace terraseg {

FeatureNorm FeatureNorm::fit(const std::vector<VoxelTile>& tiles) {
  FeatureMoments m;
  for (const auto& t : tiles) m.add(t);
  return m.finish();
}

void FeatureMoments::add(const VoxelTile& t) {
  if (names.empty() && count == 0) names = t.feature_names;
  if (sum.size() != names.size()) sum.assign(names.size(), 0.0), sq.assign(names.size(), 0.0);
  const size_t c = names.size();
  if (t.feature_names != names)
    throw Error("training data", "tiles have different feature lists (tile " + std::to_string(t.tile_ix) + "," +
                                     std::to_string(t.tile_iy) + ")");
  if (t.features.size() != t.num_voxels() * c)
    throw Error("training data", "tile feature array size does not match voxels x features");
  for (size_t i = 0; i < t.num_voxels(); ++i)
    for (size_t j = 0; j < c; ++j) {
      double v = t.features[i * c + j];
      sum[j] += v;
      sq[j] += v * v;
    }
  count += static_cast<double>(t.num_voxels());
}

FeatureNorm FeatureMoments::finish() const {
  if (names.empty() && count == 0) throw Error("training data", "no tiles to fit the feature normalisation on");
  FeatureNorm n;
  n.names = names;
  const size_t c = names.size();
  n.mean.resize(c);
  n.std.resize(c);
  for (size_t j = 0; j < c; ++j) {
    double m = count > 0 ? sum[j] / count : 0.0;
    double var = count > 0 ? sq[j] / count - m * m : 1.0;
    n.mean[j] = static_cast<float>(m);
    // A feature constant over the training data (e.g. colour in uncoloured
    // LiDAR) taught the network nothing: std 0 marks it, apply() feeds 0.
    n.std[j] = var > 1e-10 ? static_cast<float>(std::sqrt(var)) : 0.0f;
  }
  return n;
}

std::vector<int> FeatureNorm::columns_in(const VoxelTile& tile, const std::string& where) const {
  std::vector<int> cols(names.size(), -1);
  for (size_t j = 0; j < names.size(); ++j) {
    for (size_t k = 0; k < tile.feature_names.size(); ++k)
      if (tile.feature_names[k] == names[j]) cols[j] = static_cast<int>(k);
    if (cols[j] < 0) throw Error(where, "tile lacks feature '" + names[j] + "' that the model needs");
  }
  return cols;
}

std::vector<float> FeatureNorm::apply(const VoxelTile& tile, const std::string& where) const {
  const size_t c = names.size(), tc = tile.num_features(), n = tile.num_voxels();
  if (tile.features.size() != n * tc) throw Error(where, "tile feature array size does not match voxels x features");
  std::vector<int> cols = columns_in(tile, where);
  std::vector<float> out(n * c);
  for (size_t i = 0; i < n; ++i)
    for (size_t j = 0; j < c; ++j) {
      float v = tile.features[i * tc + static_cast<size_t>(cols[j])];
      float z = std[j] > kConstantStd ? (v - mean[j]) / std[j] : 0.0f;
      if (!std::isfinite(z)) z = 0.0f;
      out[i * c + j] = std::max(-8.0f, std::min(8.0f, z));
    }
  return out;
}

}  // namespace terraseg
