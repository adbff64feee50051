// Neighbourhood search over a point set, in 3D (spheres) or in xy
// (vertical cylinders), with two interchangeable backends:
//   kdtree      nanoflann KD-tree (any radius, exact kNN)
//   voxel_hash  points sorted into cubic (or square, in xy) cells of a fixed
//               size, cells found through an open-addressing hash; a radius
//               query scans the (2*ceil(r/cell)+1)^d cells around the query.
// Both give the same answers; radius queries are inclusive (distance <= r).
// Which one is faster here is measured by experiments/bench_features.cpp
// (experiments/RESULTS.md, "Rule-based annotation"); `auto` picks the
// voxel hash for radius queries, which that benchmark found fastest.
//
// Coordinates are whatever the caller passes; the terraseg convention is to
// pass metric coordinates (metric_points()), so that radii are metres even
// for files stored in feet.
#pragma once
#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <nanoflann.hpp>
#include <string>
#include <vector>

#include "data/core/point_cloud.hpp"

namespace terraseg {

// Local coordinates scaled to metres (x,y by xy_metres_per_unit, z by
// z_metres_per_unit). `indices` (optional) picks a subset, in that order.
std::vector<Eigen::Vector3f> metric_points(const PointCloud& cloud);
std::vector<Eigen::Vector3f> metric_points(const PointCloud& cloud, const std::vector<uint32_t>& indices);

// Clusters over cubic cells of side `cell` (metres if the points are): occupied cells that touch
// (26-connected) form one cluster, so points less than `cell` apart always share one. Per point, the
// number of points in its cluster.
std::vector<uint32_t> cell_cluster_sizes(const std::vector<Eigen::Vector3f>& points, double cell);

enum class SearchBackend { kdtree, voxel_hash };
// "kdtree", "voxel_hash", "auto" (-> voxel_hash); throws terraseg::Error otherwise.
SearchBackend parse_backend(const std::string& name);
const char* to_string(SearchBackend b);

namespace detail {
// nanoflann's view of a vector of Eigen points (any scalar); a D-dimensional
// tree over it uses the first D coordinates (D = 2 on 3D points: xy).
template <class Point>
struct PointsAdaptor {
  const std::vector<Point>* pts;
  size_t kdtree_get_point_count() const { return pts->size(); }
  typename Point::Scalar kdtree_get_pt(size_t i, size_t d) const { return (*pts)[i][static_cast<int>(d)]; }
  template <class B>
  bool kdtree_get_bbox(B&) const { return false; }
};
// The one nanoflann KD-tree type of the project (NeighborSearch's kdtree
// backend, PointKdTree).
template <int D, class Point = Eigen::Vector3f, class Index = uint32_t>
using KdTree = nanoflann::KDTreeSingleIndexAdaptor<
    nanoflann::L2_Simple_Adaptor<typename Point::Scalar, PointsAdaptor<Point>>, PointsAdaptor<Point>, D, Index>;

// nanoflann result set that hands every point within the radius to a callback.
template <class F>
struct CallbackResultSet {
  float radius2;
  F* f;
  const std::vector<Eigen::Vector3f>* pts;
  size_t n = 0;
  void init() {}
  void clear() {}
  size_t size() const { return n; }
  bool full() const { return true; }
  float worstDist() const { return radius2; }
  bool addPoint(float d2, uint32_t i) {
    if (d2 < radius2) {
      ++n;
      (*f)(i, d2, (*pts)[i]);
    }
    return true;
  }
};

inline uint64_t mix64(uint64_t x) {
  x ^= x >> 30;
  x *= 0xbf58476d1ce4e5b9ULL;
  x ^= x >> 27;
  x *= 0x94d049bb133111ebULL;
  x ^= x >> 31;
  return x;
}
}  // namespace detail

// Exact k nearest neighbours over the first D coordinates of a vector of
// Eigen points, in their own scalar: double for world coordinates (fusion),
// where float would lose centimetres. `points` must outlive the tree.
template <int D, class Point = Eigen::Matrix<double, D, 1>>
class PointKdTree {
 public:
  using Scalar = typename Point::Scalar;
  explicit PointKdTree(const std::vector<Point>& points, size_t leaf_size = 12)
      : adaptor_{&points}, tree_(D, adaptor_, nanoflann::KDTreeSingleIndexAdaptorParams(leaf_size)) {}
  PointKdTree(const PointKdTree&) = delete;
  PointKdTree& operator=(const PointKdTree&) = delete;
  size_t size() const { return adaptor_.pts->size(); }
  // k nearest into idx/d2 (room for k), sorted by distance; returns the number found (<= k).
  size_t knn(const Point& q, size_t k, size_t* idx, Scalar* d2) const {
    return tree_.knnSearch(q.data(), k, idx, d2);
  }
  bool nearest(const Point& q, size_t& idx, Scalar& d2) const {
    if (size() == 0) return false;
    return tree_.knnSearch(q.data(), 1, &idx, &d2) == 1;
  }
  // The nearest point if its squared distance is at most max_d2 (the same
  // point nearest() finds); the bound prunes the search from the start.
  bool nearest_within(const Point& q, Scalar max_d2, size_t& idx, Scalar& d2) const {
    if (size() == 0) return false;
    nanoflann::KNNResultSet<Scalar, size_t> result(1);
    result.init(&idx, &d2);
    d2 = std::nextafter(max_d2, std::numeric_limits<Scalar>::infinity());  // worst distance so far: accepts d2 == max_d2
    tree_.findNeighbors(result, q.data(), nanoflann::SearchParams());
    return result.size() == 1;
  }

 private:
  detail::PointsAdaptor<Point> adaptor_;
  detail::KdTree<D, Point, size_t> tree_;
};

class NeighborSearch {
 public:
  // `points` must outlive the search (it is referenced, not copied, by the
  // KD-tree). `cell` is the voxel-hash cell edge: choose the radius you will
  // query with (<= 0: chosen from the point density). `xy_only`: distances
  // ignore z (the query's z is ignored too).
  NeighborSearch(const std::vector<Eigen::Vector3f>& points, bool xy_only = false,
                 SearchBackend backend = SearchBackend::voxel_hash, float cell = 0.f);
  NeighborSearch(const NeighborSearch&) = delete;
  NeighborSearch& operator=(const NeighborSearch&) = delete;

  size_t size() const { return pts_->size(); }
  bool xy_only() const { return xy_only_; }
  SearchBackend backend() const { return backend_; }
  const std::vector<Eigen::Vector3f>& points() const { return *pts_; }
  float cell() const { return cell_; }

  // Calls f(index, squared_distance, point) for every point with distance <= r.
  // Order is unspecified. Thread-safe (const).
  template <class F>
  void for_each_in_radius(const Eigen::Vector3f& q, float r, F&& f) const;
  // Indices (and squared distances) within r, unsorted; replaces out's contents.
  void radius(const Eigen::Vector3f& q, float r, std::vector<uint32_t>& out,
              std::vector<float>* d2 = nullptr) const;
  size_t count(const Eigen::Vector3f& q, float r) const;
  // k nearest (fewer if the set is smaller), sorted by distance.
  void knn(const Eigen::Vector3f& q, size_t k, std::vector<uint32_t>& out, std::vector<float>* d2 = nullptr) const;

 private:
  struct Slot {
    uint64_t key;
    uint32_t start, count;
  };
  static constexpr uint64_t kEmpty = ~uint64_t(0);
  static constexpr int kBias = 1 << 20;
  uint64_t key_of(int ix, int iy, int iz) const {
    return (uint64_t(uint32_t(ix + kBias)) << 42) | (uint64_t(uint32_t(iy + kBias)) << 21) |
           uint64_t(uint32_t(iz + kBias));
  }
  int cell_coord(float v) const { return static_cast<int>(std::floor(v * inv_cell_)); }
  const Slot* find_cell(uint64_t key) const {
    size_t h = detail::mix64(key) & mask_;
    while (true) {
      const Slot& s = table_[h];
      if (s.key == key) return &s;
      if (s.key == kEmpty) return nullptr;
      h = (h + 1) & mask_;
    }
  }
  void build_hash();

  const std::vector<Eigen::Vector3f>* pts_;
  bool xy_only_;
  SearchBackend backend_;
  float cell_ = 1.f, inv_cell_ = 1.f;
  detail::PointsAdaptor<Eigen::Vector3f> adaptor_;
  std::unique_ptr<detail::KdTree<3>> tree3_;
  std::unique_ptr<detail::KdTree<2>> tree2_;
  // voxel hash
  std::vector<Eigen::Vector3f> sorted_;  // points in cell order
  std::vector<uint32_t> order_;          // sorted_[j] == points[order_[j]]
  std::vector<Slot> table_;
  Eigen::Vector3f lo_{0, 0, 0}, hi_{0, 0, 0};  // bounding box of the points
  size_t mask_ = 0;
};

template <class F>
void NeighborSearch::for_each_in_radius(const Eigen::Vector3f& q, float r, F&& f) const {
  if (!(r >= 0.f) || pts_->empty()) return;
  const float r2 = r * r;
  if (backend_ == SearchBackend::kdtree) {
    // nanoflann keeps d2 < radius2; nextafter makes the query inclusive.
    auto cb = [&](uint32_t i, float d2, const Eigen::Vector3f& p) {
      if (d2 <= r2) f(i, d2, p);
    };
    detail::CallbackResultSet<decltype(cb)> rs{std::nextafter(r2, INFINITY), &cb, pts_};
    if (xy_only_) {
      float qq[2] = {q.x(), q.y()};
      tree2_->findNeighbors(rs, qq, nanoflann::SearchParams(32, 0.f, false));
    } else {
      tree3_->findNeighbors(rs, q.data(), nanoflann::SearchParams(32, 0.f, false));
    }
    return;
  }
  const int span = static_cast<int>(std::ceil(r * inv_cell_ - 1e-6f));
  const int cx = cell_coord(q.x()), cy = cell_coord(q.y());
  const int cz = xy_only_ ? 0 : cell_coord(q.z());
  const int zspan = xy_only_ ? 0 : span;
  for (int ix = cx - span; ix <= cx + span; ++ix) {
    for (int iy = cy - span; iy <= cy + span; ++iy) {
      for (int iz = cz - zspan; iz <= cz + zspan; ++iz) {
        const Slot* s = find_cell(key_of(ix, iy, iz));
        if (!s) continue;
        const Eigen::Vector3f* p = sorted_.data() + s->start;
        const uint32_t* id = order_.data() + s->start;
        for (uint32_t j = 0; j < s->count; ++j) {
          float dx = p[j].x() - q.x(), dy = p[j].y() - q.y();
          float d2 = dx * dx + dy * dy;
          if (!xy_only_) {
            float dz = p[j].z() - q.z();
            d2 += dz * dz;
          }
          if (d2 <= r2) f(id[j], d2, p[j]);
        }
      }
    }
  }
}

}  // namespace terraseg
