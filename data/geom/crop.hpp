// The "clean and crop" step (terraseg-crop): keep the points of an area of
// interest, optionally one half of it, optionally without outliers.
//
// Steps, in this order (each optional):
//   1. bbox      keep xmin <= x <= xmax and ymin <= y <= ymax (world
//                coordinates of the file, in its own units; inclusive).
//   2. polygon   keep points inside a polygon read from a file (below),
//                world coordinates of the file; even-odd rule over all rings,
//                so holes and several disjoint parts work; points exactly on
//                an edge may fall on either side.
//   3. drop_classes  remove points whose ASPRS code is listed (e.g. 7, 18 noise).
//   4. half      west: x < s, east: x >= s, south: y < s, north: y >= s, where
//                s is split_at: a number (world coordinate), "median", the
//                median of that coordinate over the points left by 1-3
//                (the value of rank floor(n/2) in sorted order, so without
//                ties west gets floor(n/2) points), or "pQ" (0 < Q < 100), the
//                Q-th percentile (rank floor(n*Q/100): "p80" puts 80 % of the
//                points west/south). West and east (south and north) of the
//                same input and split_at are complementary and disjoint.
//   5. outliers  data/outliers.hpp (statistical and/or radius rule).
// Every input field (all columns, extra bytes, VLRs, CRS, LAS header) is kept;
// point order is kept. Without outlier removal a LAS output is streamed in
// chunks (two passes for a median split); with it, or for PLY output, the
// cloud is held in memory.
//
// Polygon files:
//   - text: one vertex per line, "x y" or "x,y" (also ';' or tabs), '#'
//     starts a comment; a blank line (or a line "ring") starts a new ring.
//     Rings close implicitly.
//   - GeoJSON-like (first non-blank character '{' or '['): a Polygon or
//     MultiPolygon geometry, a Feature or FeatureCollection of them, or a bare
//     "coordinates" array of rings; all rings of all polygons are used.
//     The "crs" member is not interpreted: coordinates must be in the cloud's
//     CRS and units.
//   Each ring needs >= 3 vertices with finite coordinates.
#pragma once
#include <Eigen/Core>
#include <cmath>
#include <cstdlib>
#include <string>
#include <vector>

#include "data/core/config.hpp"
#include "data/geom/outliers.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct BBox2 {
  double xmin = 0, ymin = 0, xmax = 0, ymax = 0;
  bool contains(double x, double y) const { return x >= xmin && x <= xmax && y >= ymin && y <= ymax; }
};
// "xmin,ymin,xmax,ymax" (commas or spaces); throws Error(where, ...) if
// malformed, not finite, or min > max.
BBox2 parse_bbox(const std::string& text, const std::string& where = "--bbox");
BBox2 bbox_from_values(const std::vector<double>& v, const std::string& where);

struct Polygon {
  std::vector<std::vector<Eigen::Vector2d>> rings;
  // Even-odd rule over all rings.
  bool contains(double x, double y) const;
  size_t vertex_count() const;
};
Polygon parse_polygon(const std::string& text, const std::string& where);
Polygon read_polygon(const std::string& path);

// Parses split_at: "median" -> quantile 0.5; "pQ" -> quantile Q/100; a
// number -> value. Returns false when malformed. quantile is set to -1 for a
// plain value.
bool parse_split_at(const std::string& s, double* value, double* quantile);

struct CropConfig {
  std::vector<double> bbox;   // empty or [xmin, ymin, xmax, ymax]
  std::string polygon;        // polygon file path, "" = none
  std::vector<int> drop_classes;
  std::string half;           // "", west, east, south, north
  std::string split_at = "median";
  bool remove_outliers = false;
  OutlierConfig outliers;
  int chunk_points = 1000000;
  template <class V>
  void visit(V& v) {
    v("bbox", bbox, "area of interest [xmin, ymin, xmax, ymax] in the file's world coordinates; [] = none",
      config::Check<std::vector<double>>([](const std::vector<double>& b) {
        if (b.empty()) return std::string();
        if (b.size() != 4) return std::string("must be [] or 4 numbers xmin, ymin, xmax, ymax");
        if (!(b[0] <= b[2] && b[1] <= b[3])) return std::string("needs xmin <= xmax and ymin <= ymax");
        return std::string();
      }));
    v("polygon", polygon, "polygon file (text x y per line, or GeoJSON-like); \"\" = none");
    v("drop_classes", drop_classes, "ASPRS classification codes to remove (e.g. [7, 18] noise); [] = none",
      config::each<int>(config::in_range<int>(0, 255)));
    v("half", half, "keep one half: west (x < s), east (x >= s), south (y < s), north (y >= s); \"\" = all",
      config::one_of({"", "west", "east", "south", "north"}));
    v("split_at", split_at,
      "split coordinate s for half: \"median\", \"pQ\" (Q-th percentile, 0 < Q < 100) or a world coordinate",
      config::Check<std::string>([](const std::string& s) {
        double d;
        if (parse_split_at(s, nullptr, &d)) return std::string();
        return std::string("must be \"median\", \"pQ\" with 0 < Q < 100, or a number");
      }));
    v("remove_outliers", remove_outliers, "remove outliers (rules in the outliers section) after cropping");
    v.section("outliers", outliers, "outlier rules used when remove_outliers is true");
    v("chunk_points", chunk_points, "points per streamed chunk", config::in_range<int>(1000, 100000000));
  }
};

struct CropStats {
  size_t input = 0;
  size_t after_bbox = 0, after_polygon = 0, after_drop = 0, after_half = 0;
  size_t output = 0;
  bool split = false;
  char axis = 'x';
  double split_value = 0;  // world coordinate actually used
  OutlierStats outliers;
};

// Median split value of x (axis 'x') or y over the given world coordinates
// (value of rank floor(n/2)); throws on an empty list.
double median_split(std::vector<double> values);
// Value of rank min(n-1, floor(n*q)) in sorted order (q in (0, 1)).
double quantile_split(std::vector<double> values, double q);

// In memory: all steps on a cloud.
PointCloud crop_cloud(const PointCloud& cloud, const CropConfig& cfg, CropStats* stats = nullptr);
// File to file (streamed unless outliers are removed). Throws Error naming
// the input when nothing is left; then no output file appears.
CropStats crop_file(const std::string& input, const std::string& output, const CropConfig& cfg);
// JSON of the stats (for --report).
std::string crop_stats_json(const CropStats& s, const CropConfig& cfg);

}  // namespace terraseg
