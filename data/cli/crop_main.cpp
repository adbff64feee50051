// terraseg-crop --input IN --output OUT [--bbox xmin,ymin,xmax,ymax] [--polygon F]
//               [--half west|east|south|north] [--split-at median|pQ|X] [--remove-outliers]
//               [--report R.json] [--config C]
// The "clean and crop" step (data/crop.hpp): area-of-interest crop by a
// bounding box or a polygon file, one half split by a coordinate (median by
// default), noise-class dropping and outlier removal (data/outliers.hpp).
// Every input field, the CRS and the LAS header are kept; the output appears
// only when complete. Defaults in configs/crop.yaml.
#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>

#include "data/core/atomic_file.hpp"
#include "data/cli/cli_util.hpp"
#include "data/geom/crop.hpp"
#include "data/mesh/mesh_sample.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  CLI::App app{"terraseg-crop: crop a cloud to a box / polygon / half, optionally without outliers"};
  app.name("terraseg-crop");
  cli::CommonOptions common;
  std::string in, out, bbox, polygon, half, split_at, report;
  bool outliers = false;
  app.add_option("--input", in, "input cloud (LAS/LAZ/PLY)");
  app.add_option("--output", out, "output cloud (.las, .laz or .ply)");
  app.add_option("--bbox", bbox, "keep xmin,ymin,xmax,ymax (world coordinates of the file, inclusive)");
  app.add_option("--polygon", polygon, "keep points inside this polygon file (text 'x y' lines or GeoJSON-like)");
  app.add_option("--half", half, "keep one half: west (x < s), east (x >= s), south (y < s), north (y >= s)");
  app.add_option("--split-at", split_at,
                 "split coordinate s: 'median' (default), 'pQ' (Q-th percentile, e.g. p80) or a world coordinate");
  app.add_flag("--remove-outliers", outliers, "remove statistical (and, if enabled, radius) outliers after cropping");
  app.add_option("--report", report, "write the point counts of each step and the split value as JSON here");
  cli::add_common(app, common);
  int rc = cli::parse(app, argc, argv);
  if (rc >= 0) return rc;
  return cli::run("terraseg-crop", [&]() {
    CropConfig cfg;
    if (!cli::load_config(common, cfg)) return 0;
    if (in.empty() || out.empty()) throw Error("terraseg-crop", "--input and --output are required");
    if (!bbox.empty()) {
      BBox2 b = parse_bbox(bbox, "--bbox");
      cfg.bbox = {b.xmin, b.ymin, b.xmax, b.ymax};
    }
    if (!polygon.empty()) cfg.polygon = polygon;
    if (!half.empty()) cfg.half = half;
    if (!split_at.empty()) cfg.split_at = split_at;
    if (outliers) cfg.remove_outliers = true;
    config::validate(cfg, "command line");
    auto t0 = std::chrono::steady_clock::now();
    CropStats st = crop_file(in, out, cfg);
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    char b[512];
    std::snprintf(b, sizeof b, "crop: %zu -> %zu points (bbox %zu, polygon %zu, drop %zu, half %zu%s) -> %s (%.2f s)",
                  st.input, st.output, st.after_bbox, st.after_polygon, st.after_drop, st.after_half,
                  cfg.remove_outliers ? (", outliers removed " + std::to_string(st.outliers.removed)).c_str() : "",
                  out.c_str(), secs);
    log::info(b);
    if (st.split) {
      std::snprintf(b, sizeof b, "crop: %s half, split at %c = %.3f", cfg.half.c_str(), st.axis, st.split_value);
      log::info(b);
    }
    if (!report.empty()) {
      AtomicFile f(report);
      {
        std::ofstream o(f.temp_path());
        o << crop_stats_json(st, cfg);
        if (!o) throw Error(report, "cannot write");
      }
      f.commit();
    }
    return 0;
  });
}
