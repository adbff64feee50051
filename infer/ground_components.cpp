// Step 1 of the post-processing: ground connected components and floating ground.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <unordered_map>

#include "data/core/error.hpp"
#include "infer/postprocess.hpp"

namespace terraseg {

namespace {

uint64_t cell_key(int x, int y, int z) {
  const uint64_t o = 1u << 20;
  return ((uint64_t(x + o) & 0x1FFFFF) << 42) | ((uint64_t(y + o) & 0x1FFFFF) << 21) | (uint64_t(z + o) & 0x1FFFFF);
}

struct UnionFind {
  std::vector<int> p;
  explicit UnionFind(size_t n) : p(n) { std::iota(p.begin(), p.end(), 0); }
  int find(int a) {
    while (p[a] != a) a = p[a] = p[p[a]];
    return a;
  }
  void unite(int a, int b) {
    a = find(a);
    b = find(b);
    if (a != b) p[std::max(a, b)] = std::min(a, b);
  }
};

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

}  // namespace

void ground_components(const PointCloud& cloud, PointLabels& pl, const GroundComponentsConfig& cfg,
                       PostprocessReport& rep) {
  const double t0 = thread_cpu_seconds();
  const size_t n = cloud.size();
  if (pl.size() != n) throw Error("ground components", "labels do not match the points");
  std::vector<size_t> ground;
  for (size_t i = 0; i < n; ++i)
    if (pl.label[i] == kGround) ground.push_back(i);
  std::vector<size_t> moved;
  if (!ground.empty()) {
    // 0. Density scaling: the capture's points per m² of occupied 5 m cells
    //    (all points, so that a few stray ground points do not read as sparse ground).
    double cs = cfg.connect_m;
    int min_points = cfg.min_points;
    if (cfg.reference_density > 0) {
      const double density = occupied_cell_density(cloud, 5.0);
      if (density < cfg.reference_density) {
        const double f = density / cfg.reference_density;
        cs = cfg.connect_m / std::sqrt(f);
        min_points = std::max(1, int(std::lround(cfg.min_points * f)));
      }
    }
    // 1. Connected components of occupied cells.
    std::unordered_map<uint64_t, int> cell_of;
    cell_of.reserve(ground.size() / 4 + 16);
    std::vector<std::array<int, 3>> cells;
    std::vector<int> point_cell(ground.size());
    for (size_t k = 0; k < ground.size(); ++k) {
      const auto& p = cloud.xyz[ground[k]];
      const int cx = int(std::floor(p.x() / cs)), cy = int(std::floor(p.y() / cs)), cz = int(std::floor(p.z() / cs));
      auto [it, inserted] = cell_of.emplace(cell_key(cx, cy, cz), int(cells.size()));
      if (inserted) cells.push_back({cx, cy, cz});
      point_cell[k] = it->second;
    }
    UnionFind uf(cells.size());
    for (size_t c = 0; c < cells.size(); ++c)
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            if (!dx && !dy && !dz) continue;
            auto it = cell_of.find(cell_key(cells[c][0] + dx, cells[c][1] + dy, cells[c][2] + dz));
            if (it != cell_of.end()) uf.unite(int(c), it->second);
          }
    std::vector<int> comp_size(cells.size(), 0);
    for (size_t k = 0; k < ground.size(); ++k) ++comp_size[uf.find(point_cell[k])];
    std::vector<uint8_t> keep(ground.size(), 1);
    for (size_t k = 0; k < ground.size(); ++k)
      if (comp_size[uf.find(point_cell[k])] < min_points) {
        keep[k] = 0;
        moved.push_back(ground[k]);
        ++rep.ground_small;
      }
    // 2. Floating: height above the opened lowest-ground-point surface.
    if (cfg.floating) {
      float minx = std::numeric_limits<float>::max(), miny = minx, maxx = -minx, maxy = -minx;
      for (size_t k = 0; k < ground.size(); ++k) {
        if (!keep[k]) continue;
        const auto& p = cloud.xyz[ground[k]];
        minx = std::min(minx, p.x());
        miny = std::min(miny, p.y());
        maxx = std::max(maxx, p.x());
        maxy = std::max(maxy, p.y());
      }
      if (minx <= maxx) {
        const double c = cfg.dtm_cell;
        const int gx = int((maxx - minx) / c) + 1, gy = int((maxy - miny) / c) + 1;
        const float inf = std::numeric_limits<float>::infinity();
        std::vector<float> low(size_t(gx) * gy, inf);
        auto cidx = [&](const Eigen::Vector3f& p) {
          const int ix = std::clamp(int((p.x() - minx) / c), 0, gx - 1);
          const int iy = std::clamp(int((p.y() - miny) / c), 0, gy - 1);
          return size_t(iy) * gx + ix;
        };
        // Per cell a low-but-robust ground height: the cell's `cell_quantile`
        // of its ground z (the minimum would follow low noise points).
        {
          std::vector<std::pair<uint32_t, float>> cz;
          cz.reserve(ground.size());
          for (size_t k = 0; k < ground.size(); ++k)
            if (keep[k]) cz.push_back({uint32_t(cidx(cloud.xyz[ground[k]])), cloud.xyz[ground[k]].z()});
          std::sort(cz.begin(), cz.end());
          for (size_t a = 0; a < cz.size();) {
            size_t b = a;
            while (b < cz.size() && cz[b].first == cz[a].first) ++b;
            const size_t q = a + size_t(std::floor(cfg.cell_quantile * double(b - a - 1)));
            low[cz[a].first] = cz[q].second;
            a = b;
          }
        }
        // Opening = min filter then max filter, both over occupied cells only.
        const int r = std::max(0, int(std::round(cfg.dtm_open / c / 2)));
        auto filter = [&](const std::vector<float>& in, bool take_min) {
          std::vector<float> tmp(in.size()), out(in.size());
          // Separable: rows then columns.
          for (int y = 0; y < gy; ++y)
            for (int x = 0; x < gx; ++x) {
              float best = take_min ? inf : -inf;
              for (int k = std::max(0, x - r); k <= std::min(gx - 1, x + r); ++k) {
                const float v = in[size_t(y) * gx + k];
                if (std::isinf(v)) continue;
                best = take_min ? std::min(best, v) : std::max(best, v);
              }
              tmp[size_t(y) * gx + x] = best;
            }
          for (int y = 0; y < gy; ++y)
            for (int x = 0; x < gx; ++x) {
              float best = take_min ? inf : -inf;
              for (int k = std::max(0, y - r); k <= std::min(gy - 1, y + r); ++k) {
                const float v = tmp[size_t(k) * gx + x];
                if (std::isinf(v)) continue;
                best = take_min ? std::min(best, v) : std::max(best, v);
              }
              out[size_t(y) * gx + x] = best;
            }
          return out;
        };
        std::vector<float> eroded = filter(low, true);
        // Restrict the max filter to cells that held ground points.
        for (size_t i = 0; i < low.size(); ++i)
          if (std::isinf(low[i])) eroded[i] = inf;
        std::vector<float> opened = filter(eroded, false);
        for (size_t k = 0; k < ground.size(); ++k) {
          if (!keep[k]) continue;
          const auto& p = cloud.xyz[ground[k]];
          const float s = opened[cidx(p)];
          const bool unsure = pl.p_ground.empty() || cfg.floating_p_max >= 1.0 ||
                              pl.p_ground[ground[k]] < cfg.floating_p_max;
          if (std::isfinite(s) && p.z() - s > cfg.max_height && unsure) {
            keep[k] = 0;
            moved.push_back(ground[k]);
            ++rep.ground_floating;
          }
        }
      }
    }
  }
  // 3. Building or tree for the points leaving the ground class.
  if (!moved.empty()) {
    if (cfg.s_decision == "nearest" || pl.p_building.empty()) {
      for (size_t i : moved) pl.label[i] = kIgnore;  // not a candidate neighbour
      nearest_decision(cloud, pl, moved);
    } else {
      for (size_t i : moved) pl.label[i] = pl.p_building[i] >= 0.5f ? kBuilding : kTree;
    }
  }
  rep.seconds_ground += thread_cpu_seconds() - t0;
}

}  // namespace terraseg
