#include "infer/sparse_vegetation.hpp"

#include <algorithm>

#include "data/core/classes.hpp"
#include "data/geom/neighbors.hpp"
#include "data/tiles/voxel.hpp"
#include "infer/ground_hybrid.hpp"
#include "infer/postprocess.hpp"

namespace terraseg {

SparseVegetationReport sparse_vegetation(const PointCloud& cloud, const std::vector<uint8_t>* returns,
                                         PointLabels& pl, const SparseVegetationConfig& cfg) {
  SparseVegetationReport rep;
  if (!returns || returns->size() != cloud.size() || cloud.size() == 0) return rep;
  if (std::none_of(returns->begin(), returns->end(), [](uint8_t r) { return (r & kMultiReturn) != 0; })) return rep;
  const double density = cfg.input_density >= 0 ? cfg.input_density : occupied_cell_density(cloud, cfg.cell);
  if (density >= cfg.max_density) return rep;
  std::vector<Eigen::Vector3f> non_ground;
  std::vector<uint32_t> index;
  bool any_building = false;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (pl.label[i] != kBuilding && pl.label[i] != kTree) continue;
    non_ground.push_back(cloud.xyz[i]);
    index.push_back(uint32_t(i));
    any_building = any_building || pl.label[i] == kBuilding;
  }
  rep.ran = true;
  if (!any_building) return rep;
  const PointKdTree<3, Eigen::Vector3f> tree(non_ground);
  const size_t k = std::min(size_t(cfg.neighbors), non_ground.size());
  std::vector<size_t> nb(k);
  std::vector<float> d2(k);
  // The counts read only the returns of the non-ground set fixed above, so relabelling in place
  // decides every point as if from the labels before the step.
  for (size_t j = 0; j < index.size(); ++j) {
    const uint32_t i = index[j];
    if (pl.label[i] != kBuilding) continue;
    const size_t found = tree.knn(non_ground[j], k, nb.data(), d2.data());
    size_t multi = 0;
    for (size_t q = 0; q < found; ++q) multi += ((*returns)[index[nb[q]]] & kMultiReturn) ? 1 : 0;
    const double f = found ? double(multi) / double(found) : 0.0;
    if (f < cfg.min_multi_return) continue;
    pl.label[i] = kTree;
    if (!pl.p_building.empty()) pl.p_building[i] = std::min(pl.p_building[i], std::min(1.0f - float(f), 0.49f));
    ++rep.to_tree;
  }
  return rep;
}

}  // namespace terraseg
