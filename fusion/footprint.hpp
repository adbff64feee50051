// The UAV footprint: the xy convex hull of the UAV data, in whatever planar
// coordinates its points were given (the pipeline uses world coordinates of
// the target CRS, so a mesh engineer can ask contains(x, y) with world x, y).
#pragma once
#include <Eigen/Core>
#include <vector>

namespace terraseg::fusion {

class Footprint {
 public:
  Footprint() = default;
  // Convex hull (counter-clockwise, no repeated first vertex) of the points.
  static Footprint from_points(const std::vector<Eigen::Vector2d>& xy);
  // Hull of the xy of 3D points (z ignored).
  static Footprint from_points3(const std::vector<Eigen::Vector3d>& xyz);
  // A footprint from a given counter-clockwise convex polygon.
  static Footprint from_polygon(std::vector<Eigen::Vector2d> ccw);

  bool empty() const { return hull_.size() < 3; }
  const std::vector<Eigen::Vector2d>& hull() const { return hull_; }
  // True when (x, y) lies inside or on the hull.
  bool contains(double x, double y) const;
  // Signed distance to the hull boundary: > 0 inside, < 0 outside.
  double signed_distance(double x, double y) const;
  // True when (x, y) is inside the hull grown by `buffer` metres.
  bool contains_buffered(double x, double y, double buffer) const {
    if (x < min_.x() - buffer || y < min_.y() - buffer || x > max_.x() + buffer || y > max_.y() + buffer) return false;
    return signed_distance(x, y) >= -buffer;
  }
  // True when inside and at most `width` from the boundary (the border band).
  bool in_border_band(double x, double y, double width) const {
    double d = signed_distance(x, y);
    return d >= 0 && d <= width;
  }
  double area() const;
  Eigen::Vector2d min() const { return min_; }
  Eigen::Vector2d max() const { return max_; }
  // The same polygon moved by (dx, dy).
  Footprint translated(double dx, double dy) const;

 private:
  std::vector<Eigen::Vector2d> hull_;
  Eigen::Vector2d min_{0, 0}, max_{0, 0};
};

}  // namespace terraseg::fusion
