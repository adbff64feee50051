#include "data/geom/neighbors.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include "data/core/error.hpp"

namespace terraseg {

std::vector<Eigen::Vector3f> metric_points(const PointCloud& c) {
  const float sxy = static_cast<float>(c.xy_metres_per_unit());
  const float sz = static_cast<float>(c.z_metres_per_unit());
  std::vector<Eigen::Vector3f> out(c.size());
  for (size_t i = 0; i < c.size(); ++i) out[i] = Eigen::Vector3f(c.xyz[i].x() * sxy, c.xyz[i].y() * sxy, c.xyz[i].z() * sz);
  return out;
}

std::vector<Eigen::Vector3f> metric_points(const PointCloud& c, const std::vector<uint32_t>& idx) {
  const float sxy = static_cast<float>(c.xy_metres_per_unit());
  const float sz = static_cast<float>(c.z_metres_per_unit());
  std::vector<Eigen::Vector3f> out(idx.size());
  for (size_t j = 0; j < idx.size(); ++j) {
    const auto& p = c.xyz.at(idx[j]);
    out[j] = Eigen::Vector3f(p.x() * sxy, p.y() * sxy, p.z() * sz);
  }
  return out;
}

SearchBackend parse_backend(const std::string& n) {
  if (n == "kdtree") return SearchBackend::kdtree;
  if (n == "voxel_hash" || n == "auto") return SearchBackend::voxel_hash;
  throw Error("neighbour search", "unknown backend '" + n + "' (kdtree, voxel_hash or auto)");
}

const char* to_string(SearchBackend b) { return b == SearchBackend::kdtree ? "kdtree" : "voxel_hash"; }

NeighborSearch::NeighborSearch(const std::vector<Eigen::Vector3f>& points, bool xy_only, SearchBackend backend,
                               float cell)
    : pts_(&points), xy_only_(xy_only), backend_(backend) {
  adaptor_.pts = pts_;
  if (points.empty()) return;
  if (backend_ == SearchBackend::kdtree) {
    if (xy_only_)
      tree2_ = std::make_unique<detail::KdTree<2>>(2, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    else
      tree3_ = std::make_unique<detail::KdTree<3>>(3, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(16));
    return;
  }
  Eigen::Vector3f lo = points[0], hi = points[0];
  for (const auto& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  if (!(cell > 0.f)) {
    // About 8 points per cell on average over the occupied bounding box.
    Eigen::Vector3f ext = (hi - lo).cwiseMax(1e-3f);
    double vol = xy_only_ ? double(ext.x()) * ext.y() : double(ext.x()) * ext.y() * ext.z();
    double per = vol / std::max<size_t>(1, points.size()) * 8.0;
    cell = static_cast<float>(xy_only_ ? std::sqrt(per) : std::cbrt(per));
    cell = std::max(cell, 1e-3f);
  }
  // Keep cell coordinates inside the 21-bit key range.
  float maxabs = std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff());
  cell = std::max(cell, maxabs / float(kBias - 4));
  cell_ = cell;
  lo_ = lo;
  hi_ = hi;
  inv_cell_ = 1.f / cell;
  build_hash();
}

void NeighborSearch::build_hash() {
  const auto& pts = *pts_;
  const size_t n = pts.size();
  std::vector<uint64_t> keys(n);
  for (size_t i = 0; i < n; ++i)
    keys[i] = key_of(cell_coord(pts[i].x()), cell_coord(pts[i].y()), xy_only_ ? 0 : cell_coord(pts[i].z()));
  order_.resize(n);
  std::iota(order_.begin(), order_.end(), 0u);
  std::sort(order_.begin(), order_.end(), [&](uint32_t a, uint32_t b) {
    return keys[a] != keys[b] ? keys[a] < keys[b] : a < b;
  });
  sorted_.resize(n);
  for (size_t j = 0; j < n; ++j) sorted_[j] = pts[order_[j]];
  size_t ncells = 0;
  for (size_t j = 0; j < n; ++j)
    if (j == 0 || keys[order_[j]] != keys[order_[j - 1]]) ++ncells;
  size_t cap = 16;
  while (cap < ncells * 2) cap <<= 1;
  table_.assign(cap, Slot{kEmpty, 0, 0});
  mask_ = cap - 1;
  for (size_t j = 0; j < n;) {
    uint64_t k = keys[order_[j]];
    size_t e = j;
    while (e < n && keys[order_[e]] == k) ++e;
    size_t h = detail::mix64(k) & mask_;
    while (table_[h].key != kEmpty) h = (h + 1) & mask_;
    table_[h] = Slot{k, static_cast<uint32_t>(j), static_cast<uint32_t>(e - j)};
    j = e;
  }
}

void NeighborSearch::radius(const Eigen::Vector3f& q, float r, std::vector<uint32_t>& out,
                            std::vector<float>* d2) const {
  out.clear();
  if (d2) d2->clear();
  for_each_in_radius(q, r, [&](uint32_t i, float dd, const Eigen::Vector3f&) {
    out.push_back(i);
    if (d2) d2->push_back(dd);
  });
}

size_t NeighborSearch::count(const Eigen::Vector3f& q, float r) const {
  size_t n = 0;
  for_each_in_radius(q, r, [&](uint32_t, float, const Eigen::Vector3f&) { ++n; });
  return n;
}

void NeighborSearch::knn(const Eigen::Vector3f& q, size_t k, std::vector<uint32_t>& out,
                         std::vector<float>* d2) const {
  out.clear();
  if (d2) d2->clear();
  k = std::min(k, pts_->size());
  if (k == 0) return;
  std::vector<std::pair<float, uint32_t>> best;  // max-heap by distance
  if (backend_ == SearchBackend::kdtree) {
    std::vector<uint32_t> idx(k);
    std::vector<float> dist(k);
    size_t got;
    if (xy_only_) {
      float qq[2] = {q.x(), q.y()};
      got = tree2_->knnSearch(qq, k, idx.data(), dist.data());
    } else {
      got = tree3_->knnSearch(q.data(), k, idx.data(), dist.data());
    }
    for (size_t j = 0; j < got; ++j) best.emplace_back(dist[j], idx[j]);
  } else {
    // Rings of cells at growing Chebyshev distance s; after ring s every
    // unvisited point is farther than s*cell from q.
    const int cx = cell_coord(q.x()), cy = cell_coord(q.y());
    const int cz = xy_only_ ? 0 : cell_coord(q.z());
    // Offers sorted point j to the k-best max-heap.
    auto offer = [&](size_t j) {
      const auto& p = sorted_[j];
      float dx = p.x() - q.x(), dy = p.y() - q.y();
      float dd = dx * dx + dy * dy;
      if (!xy_only_) dd += (p.z() - q.z()) * (p.z() - q.z());
      std::pair<float, uint32_t> e(dd, order_[j]);
      if (best.size() < k) {
        best.push_back(e);
        std::push_heap(best.begin(), best.end());
      } else if (e < best.front()) {
        std::pop_heap(best.begin(), best.end());
        best.back() = e;
        std::push_heap(best.begin(), best.end());
      }
    };
    auto visit_cell = [&](int ix, int iy, int iz) {
      const Slot* s = find_cell(key_of(ix, iy, iz));
      if (!s) return;
      for (uint32_t j = s->start; j < s->start + s->count; ++j) offer(j);
    };
    const int kMaxRings = 8;
    int s = 0;
    for (;; ++s) {
      const int zs = xy_only_ ? 0 : s;
      for (int ix = cx - s; ix <= cx + s; ++ix)
        for (int iy = cy - s; iy <= cy + s; ++iy) {
          const bool edge_xy = std::abs(ix - cx) == s || std::abs(iy - cy) == s;
          if (edge_xy) {
            for (int iz = cz - zs; iz <= cz + zs; ++iz) visit_cell(ix, iy, iz);
          } else if (zs > 0) {  // interior column: only the top and bottom cells are on the shell
            visit_cell(ix, iy, cz - zs);
            visit_cell(ix, iy, cz + zs);
          }
        }
      if (best.size() == k) {
        float reach = s * cell_;
        if (best.front().first <= reach * reach) break;
      }
      // Every point visited once the rings cover the bounding box.
      Eigen::Vector3f far = (q - lo_).cwiseAbs().cwiseMax((q - hi_).cwiseAbs());
      if (xy_only_) far.z() = 0.f;
      if (s * cell_ > far.norm() + cell_) break;
      if (s >= kMaxRings) {
        // Far from the data relative to the cell size: finish by brute force
        // over the points outside the visited rings.
        for (size_t j = 0; j < sorted_.size(); ++j) {
          const auto& p = sorted_[j];
          int ix = cell_coord(p.x()), iy = cell_coord(p.y()), iz = xy_only_ ? 0 : cell_coord(p.z());
          int cheb = std::max(std::abs(ix - cx), std::abs(iy - cy));
          if (!xy_only_) cheb = std::max(cheb, std::abs(iz - cz));
          if (cheb <= s) continue;
          offer(j);
        }
        break;
      }
    }
  }
  std::sort(best.begin(), best.end());
  for (const auto& e : best) {
    out.push_back(e.second);
    if (d2) d2->push_back(e.first);
  }
}

namespace {
struct UnionFind {
  std::vector<uint32_t> p;
  explicit UnionFind(size_t n) : p(n) { std::iota(p.begin(), p.end(), 0u); }
  uint32_t find(uint32_t a) {
    while (p[a] != a) a = p[a] = p[p[a]];
    return a;
  }
  void unite(uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) p[a] = b;
  }
};
uint64_t cluster_cell_key(int x, int y, int z) {
  const uint64_t o = 1u << 20;
  return ((uint64_t(x + o) & 0x1FFFFF) << 42) | ((uint64_t(y + o) & 0x1FFFFF) << 21) | (uint64_t(z + o) & 0x1FFFFF);
}
}  // namespace

std::vector<uint32_t> cell_cluster_sizes(const std::vector<Eigen::Vector3f>& points, double cell) {
  std::unordered_map<uint64_t, uint32_t> cell_of;
  cell_of.reserve(points.size() / 4 + 16);
  std::vector<std::array<int, 3>> cells;
  std::vector<uint32_t> point_cell(points.size());
  for (size_t k = 0; k < points.size(); ++k) {
    const auto& p = points[k];
    const int cx = int(std::floor(p.x() / cell)), cy = int(std::floor(p.y() / cell)), cz = int(std::floor(p.z() / cell));
    auto [it, inserted] = cell_of.emplace(cluster_cell_key(cx, cy, cz), uint32_t(cells.size()));
    if (inserted) cells.push_back({cx, cy, cz});
    point_cell[k] = it->second;
  }
  UnionFind uf(cells.size());
  for (size_t c = 0; c < cells.size(); ++c)
    for (int dz = -1; dz <= 1; ++dz)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dx = -1; dx <= 1; ++dx) {
          if (!dx && !dy && !dz) continue;
          auto it = cell_of.find(cluster_cell_key(cells[c][0] + dx, cells[c][1] + dy, cells[c][2] + dz));
          if (it != cell_of.end()) uf.unite(uint32_t(c), it->second);
        }
  std::vector<uint32_t> cluster_points(cells.size(), 0);
  for (uint32_t c : point_cell) ++cluster_points[uf.find(c)];
  std::vector<uint32_t> sizes(points.size());
  for (size_t k = 0; k < points.size(); ++k) sizes[k] = cluster_points[uf.find(point_cell[k])];
  return sizes;
}

}  // namespace terraseg
