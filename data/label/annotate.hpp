// The published rule-based labelling workflow (ground / building / tree),
// one function per step, each with its own config struct:
//   1 ground      from the input classification, or a classical ground filter
//                 (progressive morphological by default, or cloth simulation)
//   2 blue        non-ground points with blue < 60 (8-bit scale) are removed
//                 (skipped, and reported, when RGB is absent or all zero); with
//                 rule excess_green those with (2G-R-B)/(R+G+B) > 0.1 instead
//   3 shape       of the points left, those with verticality > 0.5 or
//                 roughness > 0.3 are removed (features over a `radius` sphere
//                 among the step's input points, see data/features.hpp)
//   4 density     points with fewer than 60 other points within 3 m (3D, among
//                 the step's input) are removed; optionally the threshold is
//                 scaled by measured density / reference density
//   5 components  Euclidean connected components of the rest: two points are
//                 connected when their 3D distance is <= `distance` (default
//                 1.0 m; single linkage); components under 100 points are
//                 removed. What remains are the roof points (building).
//   6 grow        every non-ground point with a roof point within 3 m in xy
//                 whose z is above its own z is building
//   7 rest        the other non-ground points are tree
// Points whose input code is in ground.exclude_codes (noise by default) are
// left out of every step and keep their code. Every length is metres
// (coordinates are scaled by the cloud's units, so feet files work).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/core/config.hpp"
#include "data/geom/features.hpp"
#include "data/label/ground_filter.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

// Codes of the --explain field `annotate_step` (and `annotate_removed`).
enum AnnotateStep : uint8_t {
  kStepNone = 0,
  kStepGround = 1,       // labelled ground by step 1
  kStepBlue = 2,         // removed by the blue threshold
  kStepVerticality = 3,  // removed by verticality
  kStepRoughness = 4,    // removed by roughness
  kStepDensity = 5,      // removed by the neighbour count
  kStepComponent = 6,    // removed as part of a small component
  kStepRoof = 7,         // kept to the end: roof point -> building
  kStepGrown = 8,        // building: below a roof point within the xy radius
  kStepExcluded = 10,    // left out (code in exclude_codes), code kept
};
const char* step_name(uint8_t step);
// One line listing every code, for the extra-bytes description and docs.
std::string step_legend();

struct GroundStepConfig {
  std::string source = "filter";
  GroundFilterConfig filter;
  std::vector<int> exclude_codes{7, 18};
  template <class V>
  void visit(V& v) {
    v("source", source, "where ground comes from: classification (input codes in classes.ground) or filter",
      config::one_of({"classification", "filter"}));
    v.section("filter", filter, "classical ground filter (used when source = filter)");
    v("exclude_codes", exclude_codes, "input codes left out of every step and kept as they are (noise)",
      config::each(config::in_range<int>(0, 255)));
  }
};

struct BlueStepConfig {
  bool enabled = true;
  std::string rule = "blue";
  double min_blue = 60;
  double min_excess_green = 0.1;
  template <class V>
  void visit(V& v) {
    v("enabled", enabled, "run the blue step (it is skipped anyway when RGB is absent or all zero)");
    v("rule", rule,
      "blue: remove blue < min_blue (published); excess_green: remove (2G-R-B)/(R+G+B) > min_excess_green "
      "(vegetation index, not fooled by red roofs or shadow; configs/annotate-mesh.yaml)",
      config::one_of({"blue", "excess_green"}));
    v("min_blue", min_blue, "non-ground points with blue below this (8-bit scale) are removed (rule blue)",
      config::in_range<double>(0.0, 256.0));
    v("min_excess_green", min_excess_green,
      "non-ground points with excess green above this are removed (rule excess_green)",
      config::in_range<double>(-1.0, 2.0));
  }
};

struct ShapeStepConfig {
  FeatureConfig features;
  double max_verticality = 0.5;
  double max_roughness = 0.3;
  template <class V>
  void visit(V& v) {
    v.section("features", features, "neighbourhood of the verticality and roughness features");
    v("max_verticality", max_verticality, "points with verticality above this are removed",
      config::in_range<double>(0.0, 1.0));
    v("max_roughness", max_roughness, "points with roughness (distance to plane / radius) above this are removed",
      config::in_range<double>(0.0, 1.0));
  }
};

struct DensityStepConfig {
  double radius = 3.0;
  int min_neighbors = 60;
  bool scale_with_density = false;
  double reference_density = 10.0;
  double cell = 5.0;
  template <class V>
  void visit(V& v) {
    v("radius", radius, "neighbour-count radius in metres (3D)", config::positive<double>());
    v("min_neighbors", min_neighbors, "points with fewer other points within the radius are removed",
      config::non_negative<int>());
    v("scale_with_density", scale_with_density,
      "scale min_neighbors by measured density / reference_density (the published Boston data needed 20)");
    v("reference_density", reference_density,
      "density (points per m^2) for which min_neighbors holds; an assumption, not a published figure",
      config::positive<double>());
    v("cell", cell, "cell size (metres) of the density measurement: points / area of occupied cells",
      config::positive<double>());
  }
};

struct ComponentStepConfig {
  double distance = 1.0;
  int min_points = 100;
  bool scale_with_density = false;
  template <class V>
  void visit(V& v) {
    v("distance", distance, "two points are connected when their 3D distance is at most this (metres)",
      config::positive<double>());
    v("min_points", min_points, "components with fewer points are removed", config::non_negative<int>());
    v("scale_with_density", scale_with_density,
      "scale min_points like the density step's threshold (not in the published workflow)");
  }
};

struct GrowStepConfig {
  double radius = 3.0;
  double z_tolerance = 0.0;
  template <class V>
  void visit(V& v) {
    v("radius", radius, "xy radius (metres) around each roof point", config::positive<double>());
    v("z_tolerance", z_tolerance, "a point is below a roof point when z < roof z - z_tolerance (metres)",
      config::non_negative<double>());
  }
};

struct AnnotateConfig {
  GroundStepConfig ground;
  BlueStepConfig blue;
  ShapeStepConfig shape;
  DensityStepConfig density;
  ComponentStepConfig components;
  GrowStepConfig grow;
  ClassMap classes;
  std::string search = "auto";
  int threads = 0;
  template <class V>
  void visit(V& v) {
    v.section("ground", ground, "step 1: ground");
    v.section("blue", blue, "step 2: remove dark-blue points (water, shadow, vegetation)");
    v.section("shape", shape, "step 3: remove vertical and rough points");
    v.section("density", density, "step 4: remove points with few neighbours");
    v.section("components", components, "step 5: remove small Euclidean components; the rest are roofs");
    v.section("grow", grow, "step 6: points under a roof point become building");
    v.section("classes", classes, "ASPRS codes read (ground source) and written");
    v("search", search, "neighbour search backend: auto, kdtree or voxel_hash",
      config::one_of({"auto", "kdtree", "voxel_hash"}));
    v("threads", threads, "OpenMP threads (0 = all)", config::non_negative<int>());
  }
};

struct StepReport {
  std::string name;
  uint64_t input = 0;     // points the step looked at
  uint64_t removed = 0;   // removed from the roof candidates
  uint64_t labelled = 0;  // labelled by this step
  bool skipped = false;
  std::string note;       // why skipped, thresholds used, ...
};

// Working state passed from step to step.
struct AnnotateState {
  const PointCloud* cloud = nullptr;
  std::vector<Eigen::Vector3f> pts;   // metric coordinates
  std::vector<uint8_t> cls;           // kGround / kBuilding / kTree / kIgnore (excluded or not yet)
  std::vector<uint8_t> step;          // AnnotateStep: removal step for tree, labelling step otherwise
  std::vector<uint8_t> removed;       // removal step (0 when never removed)
  std::vector<uint32_t> non_ground;   // indices of non-ground, non-excluded points
  std::vector<uint32_t> candidates;   // roof candidates still in the running
  double density = 0;                 // points per m^2 (whole cloud, occupied cells)
  double density_factor = 1;          // measured density / density.reference_density
  std::vector<StepReport> report;
};

AnnotateState start_annotation(const PointCloud& cloud, const AnnotateConfig& cfg);
void step_ground(AnnotateState& s, const GroundStepConfig& c, const ClassMap& classes);
void step_blue(AnnotateState& s, const BlueStepConfig& c);
void step_shape(AnnotateState& s, const ShapeStepConfig& c, const std::string& search, int threads);
void step_density(AnnotateState& s, const DensityStepConfig& c, const std::string& search, int threads);
void step_components(AnnotateState& s, const ComponentStepConfig& c, const std::string& search);
void step_grow(AnnotateState& s, const GrowStepConfig& c, const std::string& search, int threads);
void step_rest(AnnotateState& s);

// Points per m^2 over the occupied `cell` x `cell` squares (metric xy).
double measure_density(const std::vector<Eigen::Vector3f>& pts, double cell);

struct AnnotateResult {
  std::vector<uint8_t> cls;      // per point: kGround / kBuilding / kTree, kIgnore = excluded
  std::vector<uint8_t> step;     // AnnotateStep
  std::vector<uint8_t> removed;  // removal step or 0
  std::vector<StepReport> report;
  double density = 0;
};

AnnotateResult annotate(const PointCloud& cloud, const AnnotateConfig& cfg);
// Writes classification codes (cfg.classes.out_*; excluded points keep
// theirs) and, with explain, the extra dims annotate_step / annotate_removed.
void apply_annotation(PointCloud& cloud, const AnnotateResult& r, const ClassMap& classes, bool explain);
// Per-step table (markdown).
std::string report_table(const AnnotateResult& r);

}  // namespace terraseg
