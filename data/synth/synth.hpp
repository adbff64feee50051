// terraseg-synth: a procedural labelled city (in the spirit of STPLS3D,
// synthetic aerial photogrammetry), for tests, the demo and pre-training.
//
// Scene (deterministic from the seed): rolling terrain (sum of long-wave
// sinusoids); a jittered street grid (asphalt roads, sidewalks) cutting the
// area into blocks; blocks are built (lots with buildings: rectangles,
// L-shapes, rotated footprints; low-rise 3.5-10 m, mid-rise 10-25 m, towers
// 25-max_height m; flat, gable and hip roofs), parks (forests of overlapping
// trees of varied size, lawns) or plazas (paved, a few trees); trees also in
// rows along streets and single in yards.
// Points: the top surface is sampled uniformly at `density` points/m2
// (photogrammetry sees the top), plus
//   uav:      facades (with window recesses and colours), crowns as rough
//             ellipsoids with points under the canopy (lower crown, trunk,
//             ground below), small noise;
//   aircraft: sparser, top surface low-pass filtered (smoothed edges), crowns
//             as smooth blobs whose sides run vertically down to the ground
//             (like Bing-style meshes), sparse plain facades, blended
//             (hazier) foliage colours, larger noise.
// Labels: ASPRS 2 ground, 6 building, 5 tree. RGB 16-bit (8-bit x 257):
// reddish/grey roofs, dark asphalt, green grass and foliage with low blue.
// Streaming: the scene is generated strip by strip (gen_cell m squares, each
// with its own seeded RNG) and written chunk by chunk, so memory does not
// grow with the number of points.
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct SynthConfig {
  std::string style = "uav";  // uav | aircraft
  int64_t seed = 1;
  double size_m = 200.0;        // square scene side (metres)
  int64_t points = 0;           // target total points (0: from the style's density)
  double density_uav = 60.0;    // top-surface points per m2, uav style
  double density_aircraft = 10.0;
  double block_min = 45.0, block_max = 85.0;  // street spacing (metres)
  double road_min = 7.0, road_max = 13.0;     // road width (metres)
  double park_fraction = 0.2;                 // blocks that are parks / forests
  double plaza_fraction = 0.08;               // blocks that are paved plazas
  double tower_fraction = 0.08;               // buildings that are towers
  double max_height = 45.0;                   // tallest tower (metres)
  double street_tree_fraction = 0.6;          // street sides with a tree row
  double terrain_amplitude = 3.0;             // metres
  double terrain_roughness = 0.0;             // metres: ridged short waves (rock, cliffs); 0 = none
  double noise_uav = 0.03, noise_aircraft = 0.10;  // photogrammetric noise sigma (metres)
  double blur_aircraft = 1.2;                 // aircraft edge smoothing radius (metres)
  double mesh_cell = 1.0;                     // mesh grid spacing (metres)
  std::string mesh_labels = "asprs";          // face property "label": asprs or sum codes
  double mesh_car_fraction = 0.3;             // road slots holding a car (mesh only)
  bool mesh_shadows = true;                   // sun shadows darken the mesh colours
  double mesh_hole_fraction = 0.25;           // steep faces (facades, under eaves) missing
  double origin_x = 770000.0, origin_y = 6279000.0, origin_z = 0.0;  // world position of the scene corner
  bool lambert93 = true;                      // write the EPSG:2154 WKT into LAS files
  double gen_cell = 25.0;                     // streaming cell (metres)

  template <class V>
  void visit(V& v) {
    v("style", style, "uav (dense, facades, detail under canopy) or aircraft (sparse, smoothed, blob crowns)",
      config::one_of({"uav", "aircraft"}));
    v("seed", seed, "random seed; the same seed gives the same scene and points", config::non_negative<int64_t>());
    v("size_m", size_m, "scene side in metres (square)", config::in_range(10.0, 20000.0));
    v("points", points, "target number of points (0 = from the style's density)", config::non_negative<int64_t>());
    v("density_uav", density_uav, "uav style: top-surface points per m2", config::in_range(0.01, 10000.0));
    v("density_aircraft", density_aircraft, "aircraft style: top-surface points per m2",
      config::in_range(0.01, 10000.0));
    v("block_min", block_min, "smallest street spacing (metres)", config::in_range(15.0, 2000.0));
    v("block_max", block_max, "largest street spacing (metres)", config::in_range(15.0, 2000.0));
    v("road_min", road_min, "narrowest road (metres)", config::in_range(2.0, 100.0));
    v("road_max", road_max, "widest road (metres)", config::in_range(2.0, 100.0));
    v("park_fraction", park_fraction, "fraction of blocks that are parks/forests", config::in_range(0.0, 1.0));
    v("plaza_fraction", plaza_fraction, "fraction of blocks that are paved plazas", config::in_range(0.0, 1.0));
    v("tower_fraction", tower_fraction, "fraction of buildings that are towers", config::in_range(0.0, 1.0));
    v("max_height", max_height, "height of the tallest towers (metres)", config::in_range(10.0, 500.0));
    v("street_tree_fraction", street_tree_fraction, "fraction of street sides with a row of trees",
      config::in_range(0.0, 1.0));
    v("terrain_amplitude", terrain_amplitude, "amplitude of the rolling terrain (metres)",
      config::in_range(0.0, 200.0));
    v("terrain_roughness", terrain_roughness,
      "amplitude of ridged short-wavelength (12-40 m) terrain waves: rocky, steep mountain ground (metres; 0 = none)",
      config::in_range(0.0, 100.0));
    v("noise_uav", noise_uav, "uav photogrammetric noise sigma (metres)", config::in_range(0.0, 5.0));
    v("noise_aircraft", noise_aircraft, "aircraft photogrammetric noise sigma (metres)", config::in_range(0.0, 5.0));
    v("blur_aircraft", blur_aircraft, "aircraft: radius of the top-surface smoothing (metres)",
      config::in_range(0.0, 20.0));
    v("mesh_cell", mesh_cell, "--mesh: grid spacing of the mesh surface (metres)", config::in_range(0.1, 100.0));
    v("mesh_labels", mesh_labels,
      "--mesh: codes of the face property 'label': asprs (2 ground, 6 building, 5 tree, 64 vehicle) or sum "
      "(1 ground, 2 vegetation, 3 building, 5 vehicle)",
      config::one_of({"asprs", "sum"}));
    v("mesh_car_fraction", mesh_car_fraction, "--mesh: fraction of road slots (6 m x 3 m) holding a car",
      config::in_range(0.0, 1.0));
    v("mesh_shadows", mesh_shadows, "--mesh: darken vertex colours in the sun's shadow (roofs, ground, crowns)");
    v("mesh_hole_fraction", mesh_hole_fraction,
      "--mesh: fraction of steep faces (facades, under eaves and crowns) left out as holes", config::in_range(0.0, 1.0));
    v("origin_x", origin_x, "world x of the scene's corner", config::in_range(-1e8, 1e8));
    v("origin_y", origin_y, "world y of the scene's corner", config::in_range(-1e8, 1e8));
    v("origin_z", origin_z, "world z offset", config::in_range(-1e5, 1e5));
    v("lambert93", lambert93, "tag the output with the EPSG:2154 (Lambert-93) CRS");
    v("gen_cell", gen_cell, "streaming cell side (metres): points are generated and written per cell",
      config::in_range(5.0, 1000.0));
  }
  bool aircraft() const { return style == "aircraft"; }
};

struct SynthStats {
  int64_t points = 0;
  int64_t ground = 0, building = 0, tree = 0;
  int64_t buildings = 0, trees = 0;
  double density = 0;  // top-surface points per m2 used
  double seconds = 0;
};

// What is on top at a place (used for sampling, the mesh and tests).
struct SynthSurface {
  double z = 0;                     // metres (scene frame)
  uint8_t asprs = 2;                // 2, 6 or 5
  std::array<uint8_t, 3> rgb{0, 0, 0};  // base colour (8-bit)
};

class SynthScene {
 public:
  explicit SynthScene(const SynthConfig& cfg);
  ~SynthScene();
  const SynthConfig& config() const;
  // Empty cloud with the columns written (rgb, classification), origin and CRS.
  PointCloud prototype() const;
  // Generates all points, calling sink once per streaming cell (local coords
  // relative to prototype().origin).
  SynthStats generate(const std::function<void(const PointCloud&)>& sink) const;
  // Top surface at scene coordinates (0..size_m), unsmoothed.
  SynthSurface top(double x, double y) const;
  double ground_z(double x, double y) const;
  // Expected points (for --points): top density and total.
  double density() const;
  int64_t num_buildings() const;
  int64_t num_trees() const;
  // Top surface as the style's photogrammetry shows it (aircraft: low-passed).
  double surface_z(double x, double y) const;
  // Distance to the nearest road edge (negative inside a road).
  double road_distance(double x, double y) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Whole scene in memory (small scenes, tests).
PointCloud synthesize_cloud(const SynthConfig& cfg, SynthStats* stats = nullptr);
// Streams the scene to `output` (LAS or PLY via open_writer); optional mesh
// (OBJ, PLY, GLB or glTF by extension, data/synth/synth_mesh.hpp).
SynthStats synthesize_to_file(const SynthConfig& cfg, const std::string& output, const std::string& mesh_path = "");

}  // namespace terraseg
