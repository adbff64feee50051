// Step 1 of the post-processing: ground connected components and floating ground.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <unordered_map>

#include "data/core/error.hpp"
#include "data/geom/neighbors.hpp"
#include "data/geom/raster.hpp"
#include "infer/postprocess.hpp"

namespace terraseg {

namespace {

uint64_t cell_key(int x, int y, int z) {
  const uint64_t o = 1u << 20;
  return ((uint64_t(x + o) & 0x1FFFFF) << 42) | ((uint64_t(y + o) & 0x1FFFFF) << 21) | (uint64_t(z + o) & 0x1FFFFF);
}

// Building/tree decision for a point leaving the ground class: nearest
// non-ground point's label within ~3 cells, else model S.
void nearest_decision(const PointCloud& cloud, PointLabels& pl, const std::vector<size_t>& moved) {
  const double cs = 2.0;
  std::unordered_map<uint64_t, std::vector<uint32_t>> grid;
  for (size_t i = 0; i < pl.size(); ++i) {
    if (pl.label[i] != kBuilding && pl.label[i] != kTree) continue;
    const auto& p = cloud.xyz[i];
    grid[cell_key(int(std::floor(p.x() / cs)), int(std::floor(p.y() / cs)), int(std::floor(p.z() / cs)))]
        .push_back(static_cast<uint32_t>(i));
  }
  std::vector<uint8_t> decided(moved.size());
  for (size_t k = 0; k < moved.size(); ++k) {
    const auto& p = cloud.xyz[moved[k]];
    const int cx = int(std::floor(p.x() / cs)), cy = int(std::floor(p.y() / cs)), cz = int(std::floor(p.z() / cs));
    float best = std::numeric_limits<float>::max();
    uint8_t lab = pl.p_building.empty() ? kTree : (pl.p_building[moved[k]] >= 0.5f ? kBuilding : kTree);
    for (int r = 0; r <= 3 && best == std::numeric_limits<float>::max(); ++r)
      for (int dz = -r; dz <= r; ++dz)
        for (int dy = -r; dy <= r; ++dy)
          for (int dx = -r; dx <= r; ++dx) {
            if (std::max({std::abs(dx), std::abs(dy), std::abs(dz)}) != r) continue;
            auto it = grid.find(cell_key(cx + dx, cy + dy, cz + dz));
            if (it == grid.end()) continue;
            for (uint32_t j : it->second) {
              const float d = (cloud.xyz[j] - p).squaredNorm();
              if (d < best) {
                best = d;
                lab = pl.label[j];
              }
            }
          }
    decided[k] = lab;
  }
  for (size_t k = 0; k < moved.size(); ++k) pl.label[moved[k]] = decided[k];
}

// Connection cell size and minimum component size, scaled by the capture's
// density: points per m² of occupied 5 m cells (all points, so that a few
// stray ground points do not read as sparse ground).
struct Connectivity {
  double cell;
  int min_points;
};
Connectivity scaled_connectivity(const PointCloud& cloud, const GroundComponentsConfig& cfg) {
  Connectivity c{cfg.connect_m, cfg.min_points};
  if (cfg.reference_density > 0) {
    const double density = occupied_cell_density(cloud, 5.0);
    if (density < cfg.reference_density) {
      const double f = density / cfg.reference_density;
      c.cell = cfg.connect_m / std::sqrt(f);
      c.min_points = std::max(1, int(std::lround(cfg.min_points * f)));
    }
  }
  return c;
}

// The ground points being checked, whether each is still ground, and the
// points that leave the ground class (in the order they are found).
struct GroundSet {
  std::vector<size_t> index;
  std::vector<uint8_t> keep;
  std::vector<size_t> moved;
  void drop(size_t k) {
    keep[k] = 0;
    moved.push_back(index[k]);
  }
};

// Connected components of the occupied 3D cells (26-connected); the ground
// points of components with fewer than `min_points` points leave the ground.
void drop_small_components(const PointCloud& cloud, const Connectivity& conn, GroundSet& g,
                           PostprocessReport& rep) {
  std::vector<Eigen::Vector3f> pts(g.index.size());
  for (size_t k = 0; k < g.index.size(); ++k) pts[k] = cloud.xyz[g.index[k]];
  const std::vector<uint32_t> size = cell_cluster_sizes(pts, conn.cell);
  for (size_t k = 0; k < g.index.size(); ++k)
    if (size[k] < uint32_t(std::max(0, conn.min_points))) {
      g.drop(k);
      ++rep.ground_small;
    }
}

// A 2D raster over the kept ground points' xy extent.
struct GroundGrid {
  float minx, miny;
  double cell;
  int gx, gy;
  size_t index(const Eigen::Vector3f& p) const {
    const int ix = std::clamp(int((p.x() - minx) / cell), 0, gx - 1);
    const int iy = std::clamp(int((p.y() - miny) / cell), 0, gy - 1);
    return size_t(iy) * gx + ix;
  }
};

// The grid over the kept points; false when no point is kept.
bool kept_ground_grid(const PointCloud& cloud, const GroundSet& g, double cell, GroundGrid& grid) {
  float minx = std::numeric_limits<float>::max(), miny = minx, maxx = -minx, maxy = -minx;
  for (size_t k = 0; k < g.index.size(); ++k) {
    if (!g.keep[k]) continue;
    const auto& p = cloud.xyz[g.index[k]];
    minx = std::min(minx, p.x());
    miny = std::min(miny, p.y());
    maxx = std::max(maxx, p.x());
    maxy = std::max(maxy, p.y());
  }
  if (minx > maxx) return false;
  grid = {minx, miny, cell, int((maxx - minx) / cell) + 1, int((maxy - miny) / cell) + 1};
  return true;
}

// Per cell a low-but-robust ground height: the cell's `quantile` of its kept
// ground z (the minimum would follow low noise points); +infinity where empty.
std::vector<float> low_ground_heights(const PointCloud& cloud, const GroundSet& g, const GroundGrid& grid,
                                      double quantile) {
  std::vector<float> low(size_t(grid.gx) * grid.gy, std::numeric_limits<float>::infinity());
  std::vector<std::pair<uint32_t, float>> cz;
  cz.reserve(g.index.size());
  for (size_t k = 0; k < g.index.size(); ++k)
    if (g.keep[k]) cz.push_back({uint32_t(grid.index(cloud.xyz[g.index[k]])), cloud.xyz[g.index[k]].z()});
  std::sort(cz.begin(), cz.end());
  for (size_t a = 0; a < cz.size();) {
    size_t b = a;
    while (b < cz.size() && cz[b].first == cz[a].first) ++b;
    const size_t q = a + size_t(std::floor(quantile * double(b - a - 1)));
    low[cz[a].first] = cz[q].second;
    a = b;
  }
  return low;
}

// Floating ground: kept ground points more than `max_height` above the opened
// low-ground surface (opening over occupied cells only) leave the ground,
// unless the model is sure of them (p_ground >= floating_p_max).
void drop_floating(const PointCloud& cloud, const PointLabels& pl, const GroundComponentsConfig& cfg, GroundSet& g,
                   PostprocessReport& rep) {
  GroundGrid grid;
  if (!kept_ground_grid(cloud, g, cfg.dtm_cell, grid)) return;
  std::vector<float> surface = low_ground_heights(cloud, g, grid, cfg.cell_quantile);
  const float empty = std::numeric_limits<float>::infinity();
  const int radius = std::max(0, int(std::round(cfg.dtm_open / cfg.dtm_cell / 2)));
  if (cfg.floating_slope > 0)
    raster::opening_sloped(surface, grid.gx, grid.gy, radius, cfg.dtm_cell, cfg.floating_slope, &empty);
  else
    raster::opening(surface, grid.gx, grid.gy, radius, &empty);
  for (size_t k = 0; k < g.index.size(); ++k) {
    if (!g.keep[k]) continue;
    const auto& p = cloud.xyz[g.index[k]];
    const float s = surface[grid.index(p)];
    const bool unsure =
        pl.p_ground.empty() || cfg.floating_p_max >= 1.0 || pl.p_ground[g.index[k]] < cfg.floating_p_max;
    if (std::isfinite(s) && p.z() - s > cfg.max_height && unsure) {
      g.drop(k);
      ++rep.ground_floating;
    }
  }
}

// Building or tree for the points leaving the ground class.
void relabel_moved(const PointCloud& cloud, PointLabels& pl, const GroundComponentsConfig& cfg,
                   const std::vector<size_t>& moved) {
  if (moved.empty()) return;
  if (cfg.s_decision == "nearest" || pl.p_building.empty()) {
    for (size_t i : moved) pl.label[i] = kIgnore;  // not a candidate neighbour
    nearest_decision(cloud, pl, moved);
  } else {
    for (size_t i : moved) pl.label[i] = pl.p_building[i] >= 0.5f ? kBuilding : kTree;
  }
}

}  // namespace

void ground_components(const PointCloud& cloud, PointLabels& pl, const GroundComponentsConfig& cfg,
                       PostprocessReport& rep) {
  const double t0 = thread_cpu_seconds();
  const size_t n = cloud.size();
  if (pl.size() != n) throw Error("ground components", "labels do not match the points");
  GroundSet g;
  for (size_t i = 0; i < n; ++i)
    if (pl.label[i] == kGround) g.index.push_back(i);
  g.keep.assign(g.index.size(), 1);
  if (!g.index.empty()) {
    drop_small_components(cloud, scaled_connectivity(cloud, cfg), g, rep);
    if (cfg.floating) drop_floating(cloud, pl, cfg, g, rep);
  }
  relabel_moved(cloud, pl, cfg, g.moved);
  rep.seconds_ground += thread_cpu_seconds() - t0;
}

}  // namespace terraseg
