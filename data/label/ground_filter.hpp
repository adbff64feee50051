// Classical ground filtering, two filters written here (measured on the ISPRS
// samples in experiments/RESULTS.md): a progressive morphological filter
// (PMF, below) and a cloth-simulation filter (CSF, after Zhang et al. 2016, "An easy-to-use airborne LiDAR data filtering method based on
// cloth simulation"), written here.
//
// The cloud is turned upside down (z -> -z) and a cloth, a grid of particles
// `cloth_resolution` apart joined by springs to their 4 neighbours, falls onto
// it under gravity (Verlet steps: z += (z - z_prev)(1 - damping) - g dt^2).
// A particle that reaches the highest inverted point of its grid cell (the
// lowest real point; empty cells take the nearest filled cell's value) sticks
// there. After each step every spring pulls its two ends together
// `rigidness` times: a movable end joined to a fixed one moves by (1 - 0.7^n)
// of the height difference, two movable ends move by 0.5 (1 - 0.4^n) each,
// where n = rigidness (1 steep slopes, 2 terraced relief, 3 flat ground).
// The fall stops when no particle moves more than `stop_displacement` in one
// step, or after `max_iterations`. With `slope_smoothing`, movable particles
// next to fixed ones that lie within `smoothing_height` of their cell's
// lowest point are snapped onto it (and so on outwards), which follows
// steep slopes better. A point is ground when its height differs from the
// cloth's (bilinear between particles) by less than `class_threshold`.
// All lengths are metres (pass metric_points()).
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/config.hpp"

namespace terraseg {

struct CsfConfig {
  double cloth_resolution = 1.5;
  int rigidness = 2;
  double time_step = 0.65;
  double gravity = 0.2;
  double damping = 0.01;
  double class_threshold = 0.7;
  int max_iterations = 500;
  double stop_displacement = 0.005;
  bool slope_smoothing = true;
  double smoothing_height = 1.0;

  template <class V>
  void visit(V& v) {
    v("cloth_resolution", cloth_resolution, "distance between cloth particles in metres", config::positive<double>());
    v("rigidness", rigidness, "spring passes per step: 1 steep slopes, 2 terraced relief, 3 flat",
      config::in_range<int>(1, 20));
    v("time_step", time_step, "simulation time step", config::positive<double>());
    v("gravity", gravity, "gravity acceleration (metres per step^2 units)", config::positive<double>());
    v("damping", damping, "velocity damping per step", config::in_range<double>(0.0, 1.0));
    v("class_threshold", class_threshold, "points closer than this to the cloth (metres) are ground",
      config::positive<double>());
    v("max_iterations", max_iterations, "maximum simulation steps", config::positive<int>());
    v("stop_displacement", stop_displacement, "stop when no particle moves more than this in a step (metres)",
      config::positive<double>());
    v("slope_smoothing", slope_smoothing, "snap movable particles near fixed ones onto steep terrain");
    v("smoothing_height", smoothing_height, "height gap (metres) under which a particle is snapped",
      config::positive<double>());
  }
};

// Progressive morphological filter (Zhang et al. 2003, "A progressive
// morphological filter for removing nonground measurements from airborne
// LIDAR data"), on a raster written here: the lowest point of every
// `cell_size` cell (empty cells take the nearest filled cell's value) is
// opened (erosion then dilation, square windows) with windows that grow as
// cell_size * (2 base^k + 1) (exponential) or cell_size * (2 k base + 1) up to
// max_window_size; at step k a point still counted as ground is rejected
// when it lies more than dh_k above the opened surface, dh_0 =
// initial_distance, dh_k = min(slope * (w_k - w_{k-1}) + initial_distance,
// max_distance). Each step opens the previous step's surface. Defaults:
// the PCL tutorial's window 20 m / distances 0.5-3 m with slope 0.5, which was
// best on the ISPRS samples (grid in experiments/RESULTS.md); PMF is the
// default method because it beat the CSF there.
struct PmfConfig {
  double cell_size = 1.0;
  double max_window_size = 20.0;
  double slope = 0.5;
  double initial_distance = 0.5;
  double max_distance = 3.0;
  double base = 2.0;
  bool exponential = true;
  template <class V>
  void visit(V& v) {
    v("cell_size", cell_size, "raster cell in metres", config::positive<double>());
    v("max_window_size", max_window_size, "largest opening window in metres", config::positive<double>());
    v("slope", slope, "terrain slope (height per metre) used to grow the height threshold",
      config::non_negative<double>());
    v("initial_distance", initial_distance, "height threshold of the first window (metres)",
      config::positive<double>());
    v("max_distance", max_distance, "largest height threshold (metres)", config::positive<double>());
    v("base", base, "window growth base", config::positive<double>());
    v("exponential", exponential, "windows grow exponentially (else linearly)");
  }
};

struct GroundFilterConfig {
  std::string method = "pmf";
  CsfConfig csf;
  PmfConfig pmf;
  template <class V>
  void visit(V& v) {
    v("method", method, "ground filter: csf (cloth simulation) or pmf (progressive morphological)",
      config::one_of({"csf", "pmf"}));
    v.section("csf", csf, "cloth-simulation filter");
    v.section("pmf", pmf, "progressive morphological filter");
  }
};

// 1 = ground, 0 = not, for each point (metric coordinates).
std::vector<uint8_t> csf_ground(const std::vector<Eigen::Vector3f>& pts, const CsfConfig& cfg);
std::vector<uint8_t> pmf_ground(const std::vector<Eigen::Vector3f>& pts, const PmfConfig& cfg);

// The PMF as a raster, for clouds streamed in chunks: add() every point
// (metres), then to_thresholds(): z then holds, per cell, the highest ground
// height min_k(opened surface_k + dh_k), and a point is ground when its z is at
// or below its cell's (the same decision as pmf_ground, which uses it).
struct PmfRaster {
  double xmin = 0, ymin = 0, cell = 1;
  int nx = 0, ny = 0;
  std::vector<double> z;  // lowest z per cell, then the ground threshold per cell
  PmfRaster() = default;
  PmfRaster(double xmin, double ymin, double cell, double xmax, double ymax);  // Error when too large
  size_t cell_of(double x, double y) const;  // clamped to the raster
  void add(double x, double y, double z);
  void to_thresholds(const PmfConfig& cfg);
  bool ground(double x, double y, double zz) const { return zz <= z[cell_of(x, y)]; }
};
std::vector<uint8_t> ground_filter(const std::vector<Eigen::Vector3f>& pts, const GroundFilterConfig& cfg);

// ISPRS filter-test errors (Sithole & Vosselman 2004): type I = ground points
// rejected (as % of ground), type II = object points accepted as ground (as %
// of object), total = all misclassified (as % of all).
struct GroundErrors {
  uint64_t ground = 0, object = 0, ground_as_object = 0, object_as_ground = 0;
  double type1() const { return ground ? 100.0 * ground_as_object / ground : 0.0; }
  double type2() const { return object ? 100.0 * object_as_ground / object : 0.0; }
  double total() const {
    uint64_t n = ground + object;
    return n ? 100.0 * (ground_as_object + object_as_ground) / n : 0.0;
  }
};
GroundErrors ground_errors(const std::vector<uint8_t>& truth_ground, const std::vector<uint8_t>& pred_ground);

}  // namespace terraseg
