#include "fusion/footprint.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace terraseg::fusion {

namespace {
double cross(const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
}
}  // namespace

Footprint Footprint::from_polygon(std::vector<Eigen::Vector2d> ccw) {
  Footprint f;
  f.hull_ = std::move(ccw);
  if (!f.hull_.empty()) {
    f.min_ = f.max_ = f.hull_[0];
    for (const auto& p : f.hull_) {
      f.min_ = f.min_.cwiseMin(p);
      f.max_ = f.max_.cwiseMax(p);
    }
  }
  return f;
}

namespace {
// The points that can be hull vertices: all but those strictly inside the
// polygon of the extreme points in 8 directions (Akl-Toussaint), which lies
// inside the hull. The hull of what is left is the hull of all the points.
std::vector<Eigen::Vector2d> hull_candidates(const std::vector<Eigen::Vector2d>& xy) {
  if (xy.size() < 64) return xy;
  const double dirs[8][2] = {{1, 0}, {1, 1}, {0, 1}, {-1, 1}, {-1, 0}, {-1, -1}, {0, -1}, {1, -1}};
  size_t best[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  double score[8];
  for (int d = 0; d < 8; ++d) score[d] = dirs[d][0] * xy[0].x() + dirs[d][1] * xy[0].y();
  for (size_t i = 1; i < xy.size(); ++i)
    for (int d = 0; d < 8; ++d) {
      const double v = dirs[d][0] * xy[i].x() + dirs[d][1] * xy[i].y();
      if (v > score[d]) {
        score[d] = v;
        best[d] = i;
      }
    }
  // Extreme points by increasing direction angle run counter-clockwise round the hull.
  std::vector<Eigen::Vector2d> poly;
  for (size_t b : best)
    if (poly.empty() || xy[b] != poly.back()) poly.push_back(xy[b]);
  while (poly.size() > 1 && poly.back() == poly.front()) poly.pop_back();
  if (poly.size() < 3) return xy;
  std::vector<Eigen::Vector2d> out;
  for (const auto& q : xy) {
    bool inside = true;
    for (size_t i = 0; i < poly.size() && inside; ++i) inside = cross(poly[i], poly[(i + 1) % poly.size()], q) > 0;
    if (!inside) out.push_back(q);
  }
  return out;
}
}  // namespace

Footprint Footprint::from_points(const std::vector<Eigen::Vector2d>& xy) {
  // Andrew's monotone chain on the points that can be hull vertices.
  std::vector<Eigen::Vector2d> p = hull_candidates(xy);
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  p.erase(std::unique(p.begin(), p.end()), p.end());
  if (p.size() < 3) return from_polygon({});
  std::vector<Eigen::Vector2d> h(2 * p.size());
  size_t k = 0;
  for (size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  if (h.size() < 3) return from_polygon({});
  return from_polygon(std::move(h));
}

Footprint Footprint::from_points3(const std::vector<Eigen::Vector3d>& xyz) {
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(xyz.size());
  for (const auto& p : xyz) xy.emplace_back(p.x(), p.y());
  return from_points(xy);
}

bool Footprint::contains(double x, double y) const {
  if (empty()) return false;
  if (x < min_.x() || y < min_.y() || x > max_.x() || y > max_.y()) return false;
  Eigen::Vector2d q(x, y);
  const size_t n = hull_.size();
  for (size_t i = 0; i < n; ++i)
    if (cross(hull_[i], hull_[(i + 1) % n], q) < 0) return false;
  return true;
}

double Footprint::signed_distance(double x, double y) const {
  if (empty()) return -std::numeric_limits<double>::infinity();
  Eigen::Vector2d q(x, y);
  double best = std::numeric_limits<double>::infinity();
  const size_t n = hull_.size();
  for (size_t i = 0; i < n; ++i) {
    const Eigen::Vector2d& a = hull_[i];
    const Eigen::Vector2d& b = hull_[(i + 1) % n];
    Eigen::Vector2d ab = b - a;
    double t = std::clamp((q - a).dot(ab) / std::max(ab.squaredNorm(), 1e-300), 0.0, 1.0);
    best = std::min(best, (a + t * ab - q).norm());
  }
  return contains(x, y) ? best : -best;
}

double Footprint::area() const {
  if (empty()) return 0;
  double a = 0;
  const size_t n = hull_.size();
  for (size_t i = 0; i < n; ++i) {
    const auto& p = hull_[i];
    const auto& q = hull_[(i + 1) % n];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * std::abs(a);
}

Footprint Footprint::translated(double dx, double dy) const {
  std::vector<Eigen::Vector2d> h(hull_);
  for (auto& p : h) p += Eigen::Vector2d(dx, dy);
  return from_polygon(std::move(h));
}

}  // namespace terraseg::fusion
