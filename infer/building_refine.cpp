// Post-processing step: building/tree refinement from planar roof segments and multi-return scatter.
#include "infer/building_refine.hpp"

#include <algorithm>
#include <cmath>
#include <memory>
#include <unordered_set>

#include "data/core/classes.hpp"
#include "data/core/error.hpp"
#include "data/geom/features.hpp"
#include "data/geom/neighbors.hpp"
#include "data/tiles/voxel.hpp"
#include "infer/ground_hybrid.hpp"
#include "infer/postprocess.hpp"

namespace terraseg {

namespace {

constexpr double kPi = 3.14159265358979323846;

// The tile's non-ground points and their local shape.
struct Shape {
  std::vector<size_t> idx;              // cloud index of each non-ground point
  std::vector<Eigen::Vector3f> pts;     // their positions (metres)
  std::vector<uint8_t> multi;           // 1 = one of several returns
  Features f;
  std::vector<uint8_t> roof_like;       // a flat, smooth surface, not too steep
  float l3(size_t k) const { return f.eigenvalues[k][1] > 0 ? f.eigenvalues[k][2] / f.eigenvalues[k][1] : 1.f; }
};

double median(std::vector<float>& v) {
  if (v.empty()) return 0;
  const size_t m = v.size() / 2;
  std::nth_element(v.begin(), v.begin() + m, v.end());
  return v[m];
}

// Ground height reference near segments: the tile's ground points (xy search), else its low z.
struct GroundRef {
  std::vector<Eigen::Vector3f> pts;
  std::unique_ptr<NeighborSearch> search;
  float low_z = 0;
  GroundRef(const PointCloud& cloud, const PointLabels& pl) {
    std::vector<float> z;
    z.reserve(cloud.size());
    for (size_t i = 0; i < cloud.size(); ++i) {
      z.push_back(cloud.xyz[i].z());
      if (pl.label[i] == kGround) pts.push_back(cloud.xyz[i]);
    }
    const size_t q = z.size() / 50;  // 2% quantile of all z
    std::nth_element(z.begin(), z.begin() + q, z.end());
    low_z = z[q];
    if (!pts.empty()) search = std::make_unique<NeighborSearch>(pts, true, SearchBackend::voxel_hash, 5.f);
  }
  // Median ground z within `r` (xy) of c, else the tile's low z.
  float height_at(const Eigen::Vector3f& c, float r) const {
    std::vector<float> z;
    if (search) search->for_each_in_radius(c, r, [&](uint32_t, float, const Eigen::Vector3f& p) { z.push_back(p.z()); });
    return z.empty() ? low_z : float(median(z));
  }
};

// The non-ground points (labels building or tree) of the tile.
Shape non_ground(const PointCloud& cloud, const std::vector<uint8_t>* returns, const PointLabels& pl) {
  Shape s;
  const bool has_ret = returns && returns->size() == cloud.size();
  for (size_t i = 0; i < pl.size(); ++i) {
    if (pl.label[i] != kBuilding && pl.label[i] != kTree) continue;
    s.idx.push_back(i);
    s.pts.push_back(cloud.xyz[i]);
    s.multi.push_back(has_ret && ((*returns)[i] & kMultiReturn) ? 1 : 0);
  }
  return s;
}

// Features at radius r over `search` (built on s.pts) and the roof-like flags.
void local_shape(Shape& s, const NeighborSearch& search, float r, const BuildingRefineConfig& cfg) {
  FeatureConfig fc;
  fc.radius = r;
  fc.min_neighbors = cfg.min_neighbors;
  fc.threads = 1;  // the runner already runs one tile per worker thread
  s.f = compute_features(search, s.pts, fc);
  const float min_nz = float(std::cos(cfg.max_slope_deg * kPi / 180.0));
  s.roof_like.resize(s.pts.size());
  for (size_t k = 0; k < s.pts.size(); ++k)
    s.roof_like[k] = s.f.valid[k] && s.f.eigenvalues[k][1] >= cfg.min_l2 && s.l3(k) <= cfg.max_l3 &&
                     s.f.roughness[k] <= cfg.max_roughness && s.f.normal[k].z() >= min_nz;
}

// Grows planar segments over the roof-like points; returns the segment of each point (-1 = none).
std::vector<int> grow_segments(const Shape& s, const NeighborSearch& search, float r_grow,
                               const BuildingRefineConfig& cfg) {
  const size_t n = s.pts.size();
  std::vector<int> seg(n, -1);
  std::vector<uint32_t> seeds;
  for (size_t k = 0; k < n; ++k)
    if (s.roof_like[k]) seeds.push_back(uint32_t(k));
  std::sort(seeds.begin(), seeds.end(), [&](uint32_t a, uint32_t b) {
    const float la = s.l3(a), lb = s.l3(b);
    return la != lb ? la < lb : a < b;
  });
  const float cos_max = float(std::cos(cfg.max_angle_deg * kPi / 180.0));
  const float tol = float(cfg.plane_tol);
  std::vector<uint32_t> queue;
  int next = 0;
  for (uint32_t seed : seeds) {
    if (seg[seed] >= 0) continue;
    const Eigen::Vector3f ns = s.f.normal[seed];
    seg[seed] = next;
    queue.assign(1, seed);
    for (size_t head = 0; head < queue.size(); ++head) {
      const uint32_t i = queue[head];
      const Eigen::Vector3f pi = s.pts[i], ni = s.f.normal[i];
      search.for_each_in_radius(pi, r_grow, [&](uint32_t j, float, const Eigen::Vector3f& pj) {
        if (seg[j] >= 0 || !s.roof_like[j]) return;
        const Eigen::Vector3f& nj = s.f.normal[j];
        if (std::abs(ni.dot(nj)) < cos_max || std::abs(ns.dot(nj)) < cos_max) return;
        if (std::abs((pj - pi).dot(ni)) > tol) return;
        seg[j] = next;
        queue.push_back(j);
      });
    }
    ++next;
  }
  return seg;
}

// Which segments are roofs (area, height above ground, few multi-returns).
std::vector<uint8_t> roof_segments(const Shape& s, const std::vector<int>& seg, const GroundRef& ground, double spacing,
                                   const BuildingRefineConfig& cfg) {
  const int nseg = seg.empty() ? 0 : *std::max_element(seg.begin(), seg.end()) + 1;
  std::vector<std::vector<uint32_t>> members(size_t(std::max(0, nseg)));
  for (size_t k = 0; k < seg.size(); ++k)
    if (seg[k] >= 0) members[size_t(seg[k])].push_back(uint32_t(k));
  const double cell = std::max(0.5, spacing);
  const double min_cells = cfg.min_area / (cell * cell);
  std::vector<uint8_t> roof(members.size(), 0);
  std::unordered_set<uint64_t> cells;
  std::vector<float> z;
  for (size_t g = 0; g < members.size(); ++g) {
    const auto& m = members[g];
    if (double(m.size()) < min_cells) continue;  // fewer points than cells: too small already
    cells.clear();
    z.clear();
    size_t multi = 0;
    Eigen::Vector3f lo = s.pts[m[0]], hi = lo;
    for (uint32_t k : m) {
      const auto& p = s.pts[k];
      cells.insert(uint64_t(uint32_t(int32_t(std::floor(p.x() / cell)))) << 32 |
                   uint64_t(uint32_t(int32_t(std::floor(p.y() / cell)))));
      z.push_back(p.z());
      multi += s.multi[k];
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
    if (double(cells.size()) < min_cells) continue;
    if (double(multi) > cfg.max_multi_return * double(m.size())) continue;
    const Eigen::Vector3f c = 0.5f * (lo + hi);
    const float reach = 0.5f * (hi - lo).head<2>().norm() + 5.f;
    roof[g] = median(z) - ground.height_at(c, reach) >= cfg.min_height;
  }
  return roof;
}

}  // namespace

BuildingRefineReport building_refine(const PointCloud& cloud, const std::vector<uint8_t>* returns, PointLabels& pl,
                                     const BuildingRefineConfig& cfg) {
  BuildingRefineReport rep;
  if (pl.size() != cloud.size()) throw Error("building refine", "labels do not match the points");
  if (cfg.min_radius > cfg.max_radius) throw Error("building refine", "min_radius is larger than max_radius");
  if (!cfg.enabled || cloud.empty()) return rep;
  const double spacing = point_spacing(cloud);
  const double want = cfg.radius_spacing * spacing;
  if (want > cfg.max_radius) {
    rep.skipped_sparse = 1;
    return rep;
  }
  const float r = float(std::max(cfg.min_radius, want));
  Shape s = non_ground(cloud, returns, pl);
  if (s.pts.size() < size_t(cfg.min_neighbors)) return rep;
  rep.radius = r;
  const NeighborSearch search(s.pts, false, SearchBackend::voxel_hash, r);
  local_shape(s, search, r, cfg);
  const std::vector<int> seg = grow_segments(s, search, 0.5f * r, cfg);
  const GroundRef ground(cloud, pl);
  const std::vector<uint8_t> roof = roof_segments(s, seg, ground, spacing, cfg);
  for (uint8_t x : roof) rep.roof_segments += x;
  auto in_roof = [&](uint32_t k) { return seg[k] >= 0 && roof[size_t(seg[k])]; };
  if (pl.p_building.empty()) pl.p_building.assign(pl.size(), 0.5f);
  std::vector<uint8_t> to_tree(s.pts.size(), 0);
  for (uint32_t k = 0; k < s.pts.size(); ++k) {
    const size_t i = s.idx[k];
    if (pl.label[i] != kBuilding || !s.f.valid[k] || s.l3(k) < cfg.tree_min_l3 || pl.p_building[i] >= cfg.p_ceiling)
      continue;
    size_t n = 0, multi = 0;
    bool near_roof = false;
    search.for_each_in_radius(s.pts[k], r, [&](uint32_t j, float, const Eigen::Vector3f&) {
      ++n;
      multi += s.multi[j];
      near_roof = near_roof || in_roof(j);
    });
    to_tree[k] = !near_roof && n > 0 && double(multi) >= cfg.tree_multi_return * double(n);
  }
  for (uint32_t k = 0; k < s.pts.size(); ++k) {
    const size_t i = s.idx[k];
    if (pl.label[i] == kTree && in_roof(k) && pl.p_building[i] >= cfg.p_floor) {
      pl.label[i] = kBuilding;
      pl.p_building[i] = std::max(pl.p_building[i], 0.95f);
      ++rep.to_building;
    } else if (to_tree[k]) {
      pl.label[i] = kTree;
      pl.p_building[i] = std::min(pl.p_building[i], 0.05f);
      ++rep.to_tree;
    }
  }
  return rep;
}

}  // namespace terraseg
