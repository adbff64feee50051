// Post-processing step: point-level building/tree refinement after model S,
// from geometry that holds across regions and point densities.
//
// Runs on one tile (core + halo, metres) and only on its non-ground points
// (labels building or tree), after the ground steps and before the CRF:
//   1. Scale. The tile's point spacing s = 1 / sqrt(density), density = all
//      points per m^2 of occupied 5 m cells (occupied_cell_density). The
//      neighbourhood radius is r = radius_spacing * s, at least min_radius;
//      tiles that would need more than max_radius are left to the model.
//   2. Local shape (data/geom/features.hpp, radius r, voxel-hash search over
//      the non-ground points): normal, eigenvalues l1 >= l2 >= l3, roughness.
//      A point is roof-like when its neighbourhood is a surface (l2/l1 >=
//      min_l2, not a line; l3/l2 <= max_l3, flat: this ratio stays low at the
//      edges and corners of a plane, where (l2-l3)/l1 drops), smooth
//      (roughness <= max_roughness) and not steeper than max_slope_deg.
//   3. Planar segments, grown from the flattest points over neighbours
//      within r/2: a neighbour joins when it is itself roof-like,
//      its normal is within max_angle of both the current point's and the
//      seed's normal (so the growth cannot drift over a curved crown) and it
//      lies within plane_tol of the current point's plane. A segment is a
//      roof when its area (occupied xy cells of max(0.5 m, s)) is at least
//      min_area, its median height above the tile's ground (median z of the
//      ground points near it, else the tile's low z) is at least min_height,
//      and at most max_multi_return of its points are one of several returns
//      (laser pulses go through crowns, not through roofs).
//   4. Decisions, only where geometry is confident, the model decides elsewhere:
//      - a point of a roof segment that model S calls tree becomes building
//        when S's P(building) >= p_floor;
//      - a point S calls building that is scattered (l3/l2 >= tree_min_l3: a
//        volume, not a surface such as a wall or a steep roof), not within r
//        of a roof point and has at least tree_multi_return of its
//        r-neighbours one of several returns becomes tree when S's
//        P(building) < p_ceiling.
//        Without return information (photogrammetry, files without returns)
//        this direction never fires.
//      Changed points get P(building) 0.95 or 0.05 (the CRF that follows uses it).
// Cost: one radius search per non-ground point for the features, one for the
// growth and one per building candidate (voxel hash, O(n) for the bounded
// neighbour counts of a radius that follows the spacing) plus one sort: O(n log n).
#pragma once
#include <cstdint>
#include <vector>

#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct PointLabels;

struct BuildingRefineConfig {
  bool enabled = false;
  double radius_spacing = 4.0;
  double min_radius = 1.0;
  double max_radius = 6.0;
  int min_neighbors = 6;
  double min_l2 = 0.1;
  double max_l3 = 0.05;
  double max_roughness = 0.1;
  double max_slope_deg = 60.0;
  double max_angle_deg = 15.0;
  double plane_tol = 0.2;
  double min_area = 25.0;
  double min_height = 2.0;
  double max_multi_return = 0.3;
  double p_floor = 0.02;
  double tree_multi_return = 0.5;
  double tree_min_l3 = 0.15;
  double p_ceiling = 0.98;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled,
      "refine model S's building/tree labels from geometry: large planar roof segments -> building, "
      "non-planar multi-return points away from roofs -> tree");
    v("radius_spacing", radius_spacing,
      "neighbourhood radius in point spacings (spacing = 1/sqrt(points per m^2 of occupied 5 m cells of the tile))",
      config::in_range<double>(1.0, 20.0));
    v("min_radius", min_radius, "metres: smallest neighbourhood radius", config::in_range<double>(0.1, 50.0));
    v("max_radius", max_radius, "metres: tiles that need a larger radius (too sparse) are left to the model",
      config::in_range<double>(0.1, 100.0));
    v("min_neighbors", min_neighbors, "fewer neighbours within the radius (self included): no shape, no decision",
      config::in_range<int>(3, 10000));
    v("min_l2", min_l2, "smallest l2/l1 of a roof point's neighbourhood (lower: a line, not a surface)",
      config::in_range<double>(0.0, 1.0));
    v("max_l3", max_l3, "largest l3/l2 of a roof point's neighbourhood (0 = a perfect plane)",
      config::in_range<double>(0.0, 1.0));
    v("max_roughness", max_roughness,
      "roughness of a roof point (distance to its neighbours' plane / radius); rougher points are not roof",
      config::in_range<double>(0.0, 1.0));
    v("max_slope_deg", max_slope_deg, "degrees: steepest roof plane (walls and steeper planes are not grown)",
      config::in_range<double>(0.0, 90.0));
    v("max_angle_deg", max_angle_deg,
      "degrees: a neighbour joins a segment when its normal is within this of the current point's and the seed's",
      config::in_range<double>(0.0, 90.0));
    v("plane_tol", plane_tol, "metres: a neighbour joins a segment when this close to the current point's plane",
      config::in_range<double>(0.0, 10.0));
    v("min_area", min_area, "m^2: smallest roof segment (occupied xy cells of max(0.5 m, spacing))",
      config::in_range<double>(0.0, 1e6));
    v("min_height", min_height, "metres: smallest median height of a roof segment above the tile's ground",
      config::in_range<double>(0.0, 1000.0));
    v("max_multi_return", max_multi_return,
      "largest fraction of a roof segment's points that are one of several returns",
      config::in_range<double>(0.0, 1.0));
    v("p_floor", p_floor, "roof points that model S calls tree become building only if P(building) >= this",
      config::in_range<double>(0.0, 1.0));
    v("tree_multi_return", tree_multi_return,
      "scattered building points away from roofs become tree when at least this fraction of "
      "their neighbours are one of several returns",
      config::in_range<double>(0.0, 1.0));
    v("tree_min_l3", tree_min_l3,
      "smallest l3/l2 of a building point's neighbourhood for it to become tree (scattered, not a surface)",
      config::in_range<double>(0.0, 1.0));
    v("p_ceiling", p_ceiling, "building points become tree only if model S's P(building) < this",
      config::in_range<double>(0.0, 1.0));
  }
};

// What the step did on one tile.
struct BuildingRefineReport {
  uint64_t to_building = 0, to_tree = 0;  // points changed
  uint64_t roof_segments = 0;             // accepted segments
  uint64_t skipped_sparse = 0;            // tiles left to the model (radius > max_radius)
  double radius = 0;                      // metres used on this tile (0 when skipped)
};

// The step on one tile. cloud: metres. returns: per point return bits
// (data/tiles/voxel.hpp return_bits; null or empty = no return information).
BuildingRefineReport building_refine(const PointCloud& cloud, const std::vector<uint8_t>* returns, PointLabels& pl,
                                     const BuildingRefineConfig& cfg);

}  // namespace terraseg
