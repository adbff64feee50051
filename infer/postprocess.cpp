#include "infer/postprocess.hpp"

#include <time.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <unordered_map>
#include <unordered_set>

#include "data/core/error.hpp"

namespace terraseg {

PostprocessConfig post_for_input(const PostprocessConfig& cfg, bool sampled_from_mesh) {
  PostprocessConfig post = cfg;
  if (sampled_from_mesh && !post.ground_components.floating_on_meshes) post.ground_components.floating = false;
  return post;
}

double thread_cpu_seconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

void PointLabels::relabel_from_probs() {
  for (size_t i = 0; i < label.size(); ++i) {
    if (label[i] == kIgnore) continue;
    if (!p_ground.empty() && p_ground[i] >= 0.5f)
      label[i] = kGround;
    else
      label[i] = (!p_building.empty() && p_building[i] >= 0.5f) ? kBuilding : kTree;
  }
}

void PostprocessReport::add(const PostprocessReport& o) {
  ground_hybrid += o.ground_hybrid;
  ground_small += o.ground_small;
  ground_floating += o.ground_floating;
  refine_to_building += o.refine_to_building;
  refine_to_tree += o.refine_to_tree;
  refine_tiles += o.refine_tiles;
  refine_skipped_sparse += o.refine_skipped_sparse;
  crf_changed += o.crf_changed;
  clean_changed += o.clean_changed;
  clean_region += o.clean_region;
  clean_skipped_no_rgb = clean_skipped_no_rgb || o.clean_skipped_no_rgb;
  seconds_hybrid += o.seconds_hybrid;
  seconds_ground += o.seconds_ground;
  seconds_refine += o.seconds_refine;
  seconds_crf += o.seconds_crf;
  seconds_clean += o.seconds_clean;
  sparse_to_tree += o.sparse_to_tree;
  sparse_tiles += o.sparse_tiles;
  seconds_sparse += o.seconds_sparse;
}

namespace {

// Runs a 2-label (building, tree) CRF on the points `idx`, updating
// p_building and label; returns the number of labels changed.
uint64_t crf_on_subset(const PointCloud& cloud, const std::vector<size_t>& idx, bool use_rgb, double rgb_scale,
                       PointLabels& pl, const DenseCrfParams& params) {
  if (idx.size() < 2) return 0;
  std::vector<Eigen::Vector3f> xyz(idx.size());
  std::vector<std::array<float, 3>> rgb;
  if (use_rgb) rgb.resize(idx.size());
  std::vector<float> prob(idx.size() * 2);
  for (size_t k = 0; k < idx.size(); ++k) {
    const size_t i = idx[k];
    xyz[k] = cloud.xyz[i];
    if (use_rgb)
      for (int c = 0; c < 3; ++c) rgb[k][c] = static_cast<float>(cloud.rgb[i][c] * rgb_scale);
    float pb = pl.p_building.empty() ? (pl.label[i] == kBuilding ? 0.8f : 0.2f) : pl.p_building[i];
    prob[2 * k] = pb;
    prob[2 * k + 1] = 1.0f - pb;
  }
  dense_crf(xyz, use_rgb ? rgb.data() : nullptr, 2, prob, params);
  uint64_t changed = 0;
  if (pl.p_building.empty()) pl.p_building.assign(pl.size(), 0.5f);
  for (size_t k = 0; k < idx.size(); ++k) {
    const size_t i = idx[k];
    pl.p_building[i] = prob[2 * k];
    const uint8_t lab = prob[2 * k] >= prob[2 * k + 1] ? kBuilding : kTree;
    if (lab != pl.label[i]) ++changed;
    pl.label[i] = lab;
  }
  return changed;
}

}  // namespace

uint64_t crf_smooth(const PointCloud& cloud, bool use_rgb, double rgb_scale, PointLabels& pl, const CrfConfig& cfg) {
  std::vector<size_t> idx;
  for (size_t i = 0; i < pl.size(); ++i)
    if (pl.label[i] == kBuilding || pl.label[i] == kTree) idx.push_back(i);
  return crf_on_subset(cloud, idx, use_rgb && cloud.has_rgb(), rgb_scale, pl, cfg.params());
}

uint64_t building_clean(const PointCloud& cloud, double rgb_scale, PointLabels& pl, const BuildingCleanConfig& cfg,
                        uint64_t* region_points) {
  if (!cloud.has_rgb()) throw Error("building clean", "needs RGB");
  const double cs = cfg.radius;
  auto key = [&](const Eigen::Vector3f& p, int dx, int dy, int dz) {
    const int64_t x = int64_t(std::floor(p.x() / cs)) + dx + (1 << 20), y = int64_t(std::floor(p.y() / cs)) + dy + (1 << 20),
                  z = int64_t(std::floor(p.z() / cs)) + dz + (1 << 20);
    return (uint64_t(x) << 42) | (uint64_t(y) << 21) | uint64_t(z);
  };
  // Cells holding both building and tree points: the interface.
  std::unordered_map<uint64_t, uint8_t> cell_classes;  // bit 0 building, bit 1 tree
  for (size_t i = 0; i < pl.size(); ++i) {
    if (pl.label[i] == kBuilding) cell_classes[key(cloud.xyz[i], 0, 0, 0)] |= 1;
    if (pl.label[i] == kTree) cell_classes[key(cloud.xyz[i], 0, 0, 0)] |= 2;
  }
  std::unordered_set<uint64_t> mixed;
  for (const auto& [k, v] : cell_classes)
    if (v == 3) mixed.insert(k);
  if (region_points) *region_points = 0;
  if (mixed.empty()) return 0;
  std::vector<size_t> idx;
  for (size_t i = 0; i < pl.size(); ++i) {
    if (pl.label[i] != kBuilding && pl.label[i] != kTree) continue;
    bool near = false;
    for (int dz = -1; dz <= 1 && !near; ++dz)
      for (int dy = -1; dy <= 1 && !near; ++dy)
        for (int dx = -1; dx <= 1 && !near; ++dx) near = mixed.count(key(cloud.xyz[i], dx, dy, dz)) > 0;
    if (near) idx.push_back(i);
  }
  if (region_points) *region_points = idx.size();
  DenseCrfParams p;
  p.iterations = cfg.iterations;
  p.w_appearance = cfg.w_colour;
  p.sigma_pos = cfg.sigma_pos;
  p.sigma_colour = cfg.sigma_colour;
  p.w_smooth = 0;
  return crf_on_subset(cloud, idx, true, rgb_scale, pl, p);
}

PostprocessReport postprocess(const PointCloud& cloud, bool use_rgb, double rgb_scale, PointLabels& pl,
                              const PostprocessConfig& cfg, const PmfRaster* whole_ground,
                              const std::vector<uint8_t>* returns) {
  PostprocessReport rep;
  if (pl.size() != cloud.size()) throw Error("postprocess", "labels do not match the points");
  bool hybrid = false;
  if (cfg.ground_hybrid.enabled) {
    const double t0 = thread_cpu_seconds();
    hybrid = ground_hybrid(cloud, pl, cfg.ground_hybrid, whole_ground, &rep.ground_hybrid);
    rep.seconds_hybrid = thread_cpu_seconds() - t0;
  }
  if (cfg.ground_components.enabled) {
    GroundComponentsConfig gc = cfg.ground_components;
    if (hybrid) gc.floating = false;
    ground_components(cloud, pl, gc, rep);
  }
  if (cfg.building_refine.enabled) {
    const double t0 = thread_cpu_seconds();
    const BuildingRefineReport r = building_refine(cloud, returns, pl, cfg.building_refine);
    rep.refine_to_building = r.to_building;
    rep.refine_to_tree = r.to_tree;
    rep.refine_tiles = r.skipped_sparse ? 0 : 1;
    rep.refine_skipped_sparse = r.skipped_sparse;
    rep.seconds_refine = thread_cpu_seconds() - t0;
  }
  if (cfg.crf.enabled) {
    const double t0 = thread_cpu_seconds();
    rep.crf_changed = crf_smooth(cloud, use_rgb, rgb_scale, pl, cfg.crf);
    rep.seconds_crf = thread_cpu_seconds() - t0;
  }
  if (cfg.building_clean.enabled) {
    if (!use_rgb || !cloud.has_rgb()) {
      rep.clean_skipped_no_rgb = true;
    } else {
      const double t0 = thread_cpu_seconds();
      rep.clean_changed = building_clean(cloud, rgb_scale, pl, cfg.building_clean, &rep.clean_region);
      rep.seconds_clean = thread_cpu_seconds() - t0;
    }
  }
  if (cfg.sparse_vegetation.enabled) {
    const double t0 = thread_cpu_seconds();
    const SparseVegetationReport r = sparse_vegetation(cloud, returns, pl, cfg.sparse_vegetation);
    rep.sparse_to_tree = r.to_tree;
    rep.sparse_tiles = r.ran ? 1 : 0;
    rep.seconds_sparse = thread_cpu_seconds() - t0;
  }
  return rep;
}

}  // namespace terraseg
