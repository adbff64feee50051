#include "infer/density_adapt.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include "data/io/io.hpp"

namespace terraseg {

double voxel_scale_for(double density, const DensityAdaptConfig& cfg) {
  if (!cfg.enabled) return 1.0;
  if (cfg.scale > 0) return cfg.scale;
  if (!(density > 0) || density >= cfg.reference_density) return 1.0;
  const double raw = std::sqrt(cfg.reference_density / density);
  const double s = std::floor(raw / cfg.step + 1e-9) * cfg.step;
  return std::clamp(s, 1.0, cfg.max_scale);
}

double stream_occupied_density(PointReader& reader, const Eigen::Vector3d& bmin, const Eigen::Vector3d& bmax,
                               double mxy, double cell, size_t chunk_points) {
  const double cu = cell / mxy;  // cell in input units
  const int64_t nx = std::max<int64_t>(1, int64_t(std::floor((bmax.x() - bmin.x()) / cu)) + 1);
  const int64_t ny = std::max<int64_t>(1, int64_t(std::floor((bmax.y() - bmin.y()) / cu)) + 1);
  std::vector<uint8_t> occ(size_t(nx * ny), 0);
  PointCloud chunk;
  uint64_t points = 0, cells = 0;
  while (reader.read(chunk, chunk_points) > 0) {
    for (const auto& p : chunk.xyz) {
      const double x = chunk.origin.x() + p.x(), y = chunk.origin.y() + p.y();
      const int64_t ix = std::clamp<int64_t>(int64_t(std::floor((x - bmin.x()) / cu)), 0, nx - 1);
      const int64_t iy = std::clamp<int64_t>(int64_t(std::floor((y - bmin.y()) / cu)), 0, ny - 1);
      uint8_t& o = occ[size_t(iy * nx + ix)];
      cells += o == 0;
      o = 1;
    }
    points += chunk.size();
  }
  reader.rewind();
  return cells ? double(points) / (double(cells) * cell * cell) : 0.0;
}

DensityAdapt adapt_voxel_size(PointReader& reader, const CloudHeader& hdr, const Eigen::Vector3d& bmin,
                              const Eigen::Vector3d& bmax, double mxy, const DensityAdaptConfig& cfg,
                              size_t chunk_points, const std::vector<double>& trained_scales) {
  DensityAdapt d;
  const double area = std::max(1.0, (bmax.x() - bmin.x()) * (bmax.y() - bmin.y()) * mxy * mxy);
  d.bbox_density = double(hdr.point_count) / area;
  if (!cfg.enabled) return d;
  if (cfg.scale > 0) {
    d.scale = cfg.scale;
    return d;
  }
  if (d.bbox_density >= cfg.reference_density) return d;
  d.density = stream_occupied_density(reader, bmin, bmax, mxy, cfg.cell, chunk_points);
  d.measured = true;
  d.scale = voxel_scale_for(d.density, cfg);
  if (d.scale != 1.0 && trained_scales.size() < 2) {  // trained at one grid: other grids are not what it learned
    d.scale = 1.0;
    d.single_scale_checkpoint = true;
  }
  return d;
}

}  // namespace terraseg
