// Points <-> voxel tiles: the network's input and the way back to points.
//
// A scene is cut into square tiles of `tile_xy` voxels (the core) plus a
// `halo` of voxels on each side. Tiles are stored sparse: only occupied
// voxels, each with integer coordinates inside the tile (x, y in
// [0, tile_xy + 2*halo), z in [0, tile_z)), its features and its label.
// The vertical extent is anchored per tile (see VoxelConfig::z_anchor).
//
// Units: everything here is metres. Clouds whose CRS says feet are converted
// on the fly (PointCloud::xy_metres_per_unit / z_metres_per_unit), so a
// tile's origin is in "world metres" = world coordinate * metres_per_unit.
//
// Vertical anchoring (z_anchor = "ground", the default, terrain-following):
//   1. a coarse DTM is estimated per tile from the tile's own points (core +
//      halo): the lowest point in every `dtm_cell` x `dtm_cell` m cell, empty
//      cells filled from their neighbours, then a morphological opening
//      (min filter then max filter) of width `dtm_open` m removes objects
//      narrower than that (buildings, tree crowns), then `dtm_smooth` m box
//      smoothing;
//   2. every voxel column (x, y) gets an anchor = DTM(column centre) - z_margin,
//      rounded down to a multiple of voxel_size relative to origin.z; voxel z
//      index = floor((z - anchor) / voxel_size).
//   So the index z also encodes the height above ground and `tile_z *
//   voxel_size` metres above the ground (48 m by default) fit whatever the
//   terrain slope. Points below the first layer or above the last are clamped
//   onto layer 0 / tile_z-1, so every point still maps to a voxel.
//   z_anchor = "tile_min": one flat anchor per tile = the `tile_min_percentile`
//   z percentile of the tile's points - z_margin (no DTM).
//   The anchor of each column is stored (VoxelTile::column_anchor) so voxel
//   world positions can be recovered.
//
// Features (VoxelTile::feature_names, all roughly in 0..1, see
// voxel_feature_names()): occupancy, count (n/(n+tile mean), density-free),
// z_rel (mean z above the anchor / vertical extent), hag (height above the
// DTM, signed log scale), z_tile (height above the tile's low percentile /
// extent), z_in_voxel (sub-voxel position), linearity, planarity, sphericity,
// verticality, roughness (from the covariance of the (2r+1)^3 voxel
// neighbourhood built from per-voxel moment sums, each occupied voxel
// weighted equally so density does not matter), depth (metres below the top
// of the voxel's column / 10, clamped), r, g, b (mean colour 0..1) and
// has_colour (1 where the cloud has non-zero RGB; colour 0 otherwise),
// multi_return (fraction of the voxel's points that are one of several
// returns of their pulse), not_last_return (fraction that are not the last
// return: something behind them was hit, i.e. a penetrable surface) and
// has_returns (1 where the tile holds at least one multi-return point; the
// two fractions are 0 otherwise, e.g. for photogrammetry).
//
// Labels: per voxel, the majority class among its points' ASPRS codes mapped
// by a ClassMap; ignored codes do not vote; a voxel with only ignored points
// gets kIgnore; ties go to the lower class index.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct VoxelConfig {
  double voxel_size = 0.5;  // metres
  int tile_xy = 64;         // core footprint in voxels per side
  int halo = 8;             // voxels of overlap added on each side
  int tile_z = 96;          // vertical voxels (tall buildings must fit)
  std::string z_anchor = "ground";  // what voxel z = 0 is anchored to (documented in visit())
  double z_margin = 3.0;            // metres below the anchor surface kept in the grid
  double dtm_cell = 2.0;            // metres, DTM cell (lowest point per cell)
  double dtm_open = 20.0;           // metres, width of the DTM's morphological opening
  double dtm_smooth = 6.0;          // metres, width of the DTM's box smoothing (0: none)
  double tile_min_percentile = 1.0; // percent, for z_anchor tile_min and the z_tile feature
  int geom_radius = 1;              // voxels: geometric features over a (2r+1)^3 neighbourhood
  double roughness_scale = 0.25;    // metres: roughness = min(1, sqrt(lambda3) / roughness_scale)
  double depth_scale = 10.0;        // metres: depth feature = min(1, depth below column top / scale)
  template <class V>
  void visit(V& v);  // defined below, with help lines and checks

  double tile_size_m() const { return tile_xy * voxel_size; }  // core side in metres
  double halo_m() const { return halo * voxel_size; }
  int tile_nxy() const { return tile_xy + 2 * halo; }
};

// The feature names, in order (what VoxelTile::feature_names holds).
const std::vector<std::string>& voxel_feature_names();
// Index of a feature by name; throws terraseg::Error if unknown.
int voxel_feature_index(const std::string& name);

// One tile: sparse occupied voxels.
struct VoxelTile {
  int tile_ix = 0, tile_iy = 0;      // tile index in the scene's tiling
  int nx = 0, ny = 0, nz = 0;        // grid dims (nx = ny = tile_xy + 2*halo)
  int halo = 0;
  double voxel_size = 0.5;
  Eigen::Vector3d origin{0, 0, 0};   // world coordinate of the corner of voxel (0,0,0)
                                     // (metres; z: reference height, column anchors are relative to it)
  int rotation = 0;                  // augmentation index (0 = original)
  std::vector<std::string> feature_names;
  std::vector<std::array<int16_t, 3>> coords;  // (x, y, z) per occupied voxel
  std::vector<float> features;                 // coords.size() * feature_names.size(), row-major
  std::vector<uint8_t> labels;                 // per voxel: Class or kIgnore (empty when unlabelled)
  // Added by the voxelizer:
  std::vector<float> column_anchor;  // nx*ny (index x*ny + y): world z of layer 0's bottom minus origin.z
  std::vector<uint32_t> point_count; // per voxel, raw number of points
  double rotation_deg = 0;           // rotation applied to the points (degrees, about scene_centre)
  Eigen::Vector2d scene_centre{0, 0};  // world metres, centre of the rotation
  size_t num_voxels() const { return coords.size(); }
  size_t num_features() const { return feature_names.size(); }
  // True when voxel (x, y) lies in the core (not in the halo).
  bool in_core(int x, int y) const {
    return x >= halo && y >= halo && x < nx - halo && y < ny - halo;
  }
  float feature(size_t voxel, size_t f) const { return features[voxel * feature_names.size() + f]; }
  // World position (metres, rotated frame) of a voxel's centre.
  Eigen::Vector3d voxel_centre(size_t voxel) const;
};

// A regular grid of tiles over a scene (world metres). Tile (ix, iy) has its
// core in [core_min(ix,iy), core_min + tile_size) and its full extent grown by
// halo_m on every side.
struct Tiling {
  Eigen::Vector2d grid_origin{0, 0};  // world metres of tile (0,0)'s core corner
  double tile_size = 32.0;            // core side in metres
  double halo = 4.0;                  // metres
  int nx_tiles = 0, ny_tiles = 0;
  Eigen::Vector2d core_min(int ix, int iy) const {
    return grid_origin + Eigen::Vector2d(ix * tile_size, iy * tile_size);
  }
  // Tile whose core holds (x, y) (may be outside [0, n) for points outside the bounds).
  void tile_of(double x, double y, int& ix, int& iy) const;
  size_t num_tiles() const { return size_t(nx_tiles) * ny_tiles; }
};
// Tiling covering [min_xy, max_xy] (world metres); the grid origin is snapped
// to a multiple of the tile size so adjacent files share the same tiles.
Tiling make_tiling(const VoxelConfig& cfg, const Eigen::Vector2d& min_xy, const Eigen::Vector2d& max_xy);

// Per-point inputs of one tile, already in metres, relative to the tile's
// core corner `core_min` (x, y) and to z_ref (z). The fast path used by
// voxelize_tile and terraseg-prepare; pointers may be null for absent columns.
struct TilePoints {
  size_t n = 0;
  const float* x = nullptr;  // metres relative to core_min.x
  const float* y = nullptr;
  const float* z = nullptr;  // metres relative to z_ref
  const uint8_t* cls = nullptr;                   // Class per point (already mapped) or null
  const std::array<uint16_t, 3>* rgb = nullptr;  // null: no colour
  double rgb_scale = 1.0 / 65535.0;               // multiplies rgb to 0..1 (1/255 for 8-bit data)
  const uint8_t* returns = nullptr;               // per point return_bits(); null: no return information
};

// Per-point return flags of TilePoints::returns.
constexpr uint8_t kMultiReturn = 1;    // number_of_returns > 1
constexpr uint8_t kNotLastReturn = 2;  // return_number < number_of_returns
inline uint8_t return_bits(uint8_t return_number, uint8_t number_of_returns) {
  return uint8_t((number_of_returns > 1 ? kMultiReturn : 0) |
                 (return_number > 0 && return_number < number_of_returns ? kNotLastReturn : 0));
}

// Voxelizes one tile. `core_min` = world metres of the core corner, z_ref =
// world metres the point z are relative to. point_voxel (if non-null) gets,
// per point, the index into tile.coords of its voxel, or -1 for a point
// outside the tile's full extent (core + halo). Every point inside the core
// gets a voxel.
VoxelTile voxelize_points(const TilePoints& pts, const VoxelConfig& cfg, const Eigen::Vector2d& core_min,
                          double z_ref, std::vector<int32_t>* point_voxel = nullptr);

// For the inference engineer: the points of one tile (core + halo, any
// extra points are reported -1) in a PointCloud (any units; converted to
// metres). `core_min` is the tile's core corner in world metres (see
// Tiling::core_min). When `class_map` is non-null and the cloud has
// classification, voxel labels are filled. rgb: used when cloud.rgb_nonzero();
// 8-bit values stored in 16-bit fields are detected (max <= 255).
VoxelTile voxelize_tile(const PointCloud& cloud, const VoxelConfig& cfg, const Eigen::Vector2d& core_min,
                        const ClassMap* class_map, std::vector<int32_t>* point_voxel = nullptr, int tile_ix = 0,
                        int tile_iy = 0);

// Whole in-memory cloud -> all non-empty tiles (tiling from the cloud's
// bounds). owner (if non-null) gets per point {tile index in the result,
// voxel index} of the tile whose CORE holds the point (always found).
struct PointVoxel {
  int32_t tile = -1;
  int32_t voxel = -1;
};
std::vector<VoxelTile> voxelize_cloud(const PointCloud& cloud, const VoxelConfig& cfg, const ClassMap* class_map,
                                      std::vector<PointVoxel>* owner = nullptr);

// Per point, the label of its voxel (kIgnore for -1). voxel_labels: one per
// voxel of the tile (e.g. tile.labels or predictions).
std::vector<uint8_t> backproject_labels(const std::vector<int32_t>& point_voxel,
                                        const std::vector<uint8_t>& voxel_labels);

// Rotates world-metre xy about `centre` by `deg` degrees (counter-clockwise).
inline Eigen::Vector2d rotate_xy(const Eigen::Vector2d& p, const Eigen::Vector2d& centre, double deg);

}  // namespace terraseg

template <class V>
void terraseg::VoxelConfig::visit(V& v) {
  v("voxel_size", voxel_size, "voxel edge in metres (all of x, y, z)", config::in_range<double>(0.01, 100.0));
  v("tile_xy", tile_xy, "tile core footprint in voxels per side (core side = tile_xy * voxel_size metres)",
    config::in_range<int>(4, 4096));
  v("halo", halo, "voxels of overlap added on every side of the core (context; labels are owned by the core)",
    config::in_range<int>(0, 1024));
  v("tile_z", tile_z, "vertical voxels per tile: tile_z * voxel_size metres above the anchor fit (48 m default)",
    config::in_range<int>(4, 4096));
  v("z_anchor", z_anchor,
    "what voxel layer 0 is anchored to: 'ground' = terrain-following (per column: coarse DTM of the tile minus "
    "z_margin, so voxel z encodes height above ground and tall buildings fit on slopes) or 'tile_min' = one flat "
    "anchor per tile (tile_min_percentile of z minus z_margin); points outside the vertical range are clamped to "
    "the first/last layer",
    config::one_of({"ground", "tile_min"}));
  v("z_margin", z_margin, "metres below the anchor surface that still fit in the grid (layer 0 = anchor - z_margin)",
    config::in_range<double>(0.0, 1000.0));
  v("dtm_cell", dtm_cell, "metres: DTM cell size (lowest point per cell) for z_anchor ground",
    config::in_range<double>(0.05, 1000.0));
  v("dtm_open", dtm_open, "metres: width of the DTM's morphological opening (removes objects narrower than this)",
    config::in_range<double>(0.0, 10000.0));
  v("dtm_smooth", dtm_smooth, "metres: width of the box smoothing applied to the opened DTM (0 = none)",
    config::in_range<double>(0.0, 10000.0));
  v("tile_min_percentile", tile_min_percentile,
    "percent: low z percentile of a tile used by z_anchor tile_min and by the z_tile feature",
    config::in_range<double>(0.0, 100.0));
  v("geom_radius", geom_radius,
    "voxels: geometric features (linearity, planarity, sphericity, verticality, roughness) use the covariance of "
    "the (2r+1)^3 voxel neighbourhood, from per-voxel moment sums, each occupied voxel weighted equally",
    config::in_range<int>(1, 4));
  v("roughness_scale", roughness_scale,
    "metres: roughness feature = min(1, sqrt(smallest covariance eigenvalue) / roughness_scale)",
    config::in_range<double>(1e-3, 100.0));
  v("depth_scale", depth_scale, "metres: depth feature = min(1, (top of column - voxel z) / depth_scale)",
    config::in_range<double>(1e-3, 1000.0));
}

inline Eigen::Vector2d terraseg::rotate_xy(const Eigen::Vector2d& p, const Eigen::Vector2d& centre, double deg) {
  double a = deg * 3.14159265358979323846 / 180.0, c = std::cos(a), s = std::sin(a);
  Eigen::Vector2d d = p - centre;
  return centre + Eigen::Vector2d(c * d.x() - s * d.y(), s * d.x() + c * d.y());
}
