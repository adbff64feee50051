// Step 0 of the post-processing: classical ground filter on sparse tiles.
#include "infer/ground_hybrid.hpp"

#include <cmath>
#include <unordered_set>

#include "data/core/classes.hpp"
#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "infer/postprocess.hpp"

namespace terraseg {

double occupied_cell_density(const PointCloud& cloud, double cell) {
  if (cloud.empty()) return 0.0;
  std::unordered_set<uint64_t> occupied;
  occupied.reserve(cloud.size() / 64 + 16);
  for (const auto& p : cloud.xyz) {
    const auto cx = uint64_t(uint32_t(int32_t(std::floor(p.x() / cell))));
    const auto cy = uint64_t(uint32_t(int32_t(std::floor(p.y() / cell))));
    occupied.insert(cx << 32 | cy);
  }
  return double(cloud.size()) / (double(occupied.size()) * cell * cell);
}

bool wants_whole_cloud_pmf(const GroundHybridConfig& cfg, uint64_t points, const Eigen::Vector3d& bmin,
                           const Eigen::Vector3d& bmax, double mxy) {
  if (!cfg.enabled) return false;
  const double w = (bmax.x() - bmin.x()) * mxy, h = (bmax.y() - bmin.y()) * mxy;
  if (double(points) / std::max(1.0, w * h) >= cfg.max_density) return false;
  const double cells = (std::floor(w / cfg.pmf.cell_size) + 1) * (std::floor(h / cfg.pmf.cell_size) + 1);
  return cells <= double(cfg.whole_cloud_max_cells);
}

PmfRaster stream_pmf_raster(PointReader& reader, const Eigen::Vector3d& bmin, const Eigen::Vector3d& bmax, double mxy,
                            double mz, const PmfConfig& cfg, size_t chunk_points) {
  PmfRaster r(bmin.x() * mxy, bmin.y() * mxy, cfg.cell_size, bmax.x() * mxy, bmax.y() * mxy);
  PointCloud chunk;
  while (reader.read(chunk, chunk_points) > 0)
    for (size_t i = 0; i < chunk.size(); ++i) {
      const Eigen::Vector3d p = chunk.world(i);
      r.add(p.x() * mxy, p.y() * mxy, p.z() * mz);
    }
  reader.rewind();
  r.to_thresholds(cfg);
  return r;
}

bool ground_hybrid(const PointCloud& cloud, PointLabels& pl, const GroundHybridConfig& cfg, const PmfRaster* whole,
                   uint64_t* changed_out) {
  if (pl.size() != cloud.size()) throw Error("ground hybrid", "labels do not match the points");
  if (changed_out) *changed_out = 0;
  if (!cfg.enabled || cloud.empty() || occupied_cell_density(cloud, 5.0) >= cfg.max_density) return false;
  std::vector<uint8_t> pmf;
  if (whole) {
    pmf.resize(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
      const Eigen::Vector3d p = cloud.world(i);
      pmf[i] = whole->ground(p.x(), p.y(), p.z());
    }
  } else {
    pmf = pmf_ground(cloud.xyz, cfg.pmf);
  }
  uint64_t changed = 0;
  for (size_t i = 0; i < pl.size(); ++i) {
    const uint8_t old = pl.label[i];
    if (old == kIgnore) continue;
    const float pg = pl.p_ground[i];
    const bool ground = (pmf[i] && pg >= cfg.p_reject) || (old == kGround && pg >= cfg.p_keep);
    const uint8_t now = ground ? uint8_t(kGround)
                               : (old != kGround ? old : (pl.p_building[i] >= 0.5f ? uint8_t(kBuilding) : uint8_t(kTree)));
    if (now != old) {
      pl.label[i] = now;
      ++changed;
    }
  }
  if (changed_out) *changed_out = changed;
  return true;
}

}  // namespace terraseg
