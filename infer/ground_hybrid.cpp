// Step 0 of the post-processing: classical ground filter on sparse tiles.
#include "infer/ground_hybrid.hpp"

#include <cmath>
#include <unordered_set>

#include "data/core/classes.hpp"
#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "infer/postprocess.hpp"

namespace terraseg {

namespace {
uint64_t cell_key(double x, double y, double cell) {
  const auto cx = uint64_t(uint32_t(int32_t(std::floor(x / cell))));
  const auto cy = uint64_t(uint32_t(int32_t(std::floor(y / cell))));
  return cx << 32 | cy;
}
}  // namespace

double occupied_cell_density(const PointCloud& cloud, double cell) {
  if (cloud.empty()) return 0.0;
  std::unordered_set<uint64_t> occupied;
  occupied.reserve(cloud.size() / 64 + 16);
  for (const auto& p : cloud.xyz) occupied.insert(cell_key(p.x(), p.y(), cell));
  return double(cloud.size()) / (double(occupied.size()) * cell * cell);
}

double point_spacing(const PointCloud& cloud) { return 1.0 / std::sqrt(occupied_cell_density(cloud, 5.0)); }

bool wants_whole_cloud_pmf(const GroundHybridConfig& cfg, uint64_t points, const Eigen::Vector3d& bmin,
                           const Eigen::Vector3d& bmax, double mxy) {
  if (!cfg.enabled) return false;
  const double w = (bmax.x() - bmin.x()) * mxy, h = (bmax.y() - bmin.y()) * mxy;
  if (double(points) / std::max(1.0, w * h) >= cfg.max_density) return false;
  const double cells = (std::floor(w / cfg.pmf.cell_size) + 1) * (std::floor(h / cfg.pmf.cell_size) + 1);
  return cells <= double(cfg.whole_cloud_max_cells);
}

WholeCloudPmf stream_pmf_raster(PointReader& reader, const Eigen::Vector3d& bmin, const Eigen::Vector3d& bmax,
                                double mxy, double mz, const GroundHybridConfig& cfg, size_t chunk_points) {
  const double cell = cfg.pmf.cell_size;
  WholeCloudPmf w{PmfRaster(bmin.x() * mxy, bmin.y() * mxy, cell, bmax.x() * mxy, bmax.y() * mxy), 0.0};
  std::unordered_set<uint64_t> occupied;  // 5 m cells, as occupied_cell_density
  uint64_t points = 0;
  PointCloud chunk;
  while (reader.read(chunk, chunk_points) > 0)
    for (size_t i = 0; i < chunk.size(); ++i) {
      const Eigen::Vector3d p = chunk.world(i);
      w.raster.add(p.x() * mxy, p.y() * mxy, p.z() * mz);
      occupied.insert(cell_key(p.x() * mxy, p.y() * mxy, 5.0));
      ++points;
    }
  reader.rewind();
  if (!occupied.empty()) w.density = double(points) / (double(occupied.size()) * 25.0);
  if (w.density >= cfg.min_density) w.raster.to_thresholds(cfg.pmf);  // else the runner drops it unused
  return w;
}

double rejected_fraction(const PointLabels& pl, const std::vector<uint8_t>& pmf) {
  uint64_t filter_ground = 0, rejected = 0;
  for (size_t i = 0; i < pl.size(); ++i) {
    if (pl.label[i] == kIgnore || !pmf[i]) continue;
    ++filter_ground;
    rejected += pl.label[i] != kGround;
  }
  return filter_ground > 0 ? double(rejected) / double(filter_ground) : 0.0;
}

bool ground_hybrid(const PointCloud& cloud, PointLabels& pl, const GroundHybridConfig& cfg, const PmfRaster* whole,
                   uint64_t* changed_out) {
  if (pl.size() != cloud.size()) throw Error("ground hybrid", "labels do not match the points");
  if (changed_out) *changed_out = 0;
  if (!cfg.enabled || cloud.empty()) return false;
  const double density = occupied_cell_density(cloud, 5.0);
  if (density >= cfg.max_density || (!whole && density < cfg.min_density)) return false;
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
  const double p_reject = rejected_fraction(pl, pmf) <= cfg.veto_max_rejected ? cfg.p_reject : 0.0;
  uint64_t changed = 0;
  for (size_t i = 0; i < pl.size(); ++i) {
    const uint8_t old = pl.label[i];
    if (old == kIgnore) continue;
    const float pg = pl.p_ground[i];
    const bool ground = (pmf[i] && pg >= p_reject) || (old == kGround && pg >= cfg.p_keep);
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
