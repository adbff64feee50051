// terraseg-annotate --input IN --output OUT [--config C] [--ground-from-classification] [--explain]
// The published rule-based labelling workflow (data/annotate.hpp); defaults
// in configs/annotate.yaml. --explain adds the extra-bytes fields
// annotate_step / annotate_removed and prints how many points each step
// removed or labelled.
#include <chrono>
#include <cstdio>
#include <iostream>

#include "data/core/output_paths.hpp"
#include "data/label/annotate.hpp"
#include "data/cli/cli_util.hpp"
#include "data/io/crs.hpp"
#include "data/io/io.hpp"
#include "data/mesh/mesh_sample.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  CLI::App app{"terraseg-annotate: rule-based ground / building / tree labels (the published workflow)"};
  app.name("terraseg-annotate");
  cli::CommonOptions common;
  std::string in, out;
  bool from_cls = false, explain = false;
  app.add_option("--input", in, "input cloud (LAS/LAZ/PLY)");
  app.add_option("--output", out, "output cloud (.las, .laz or .ply)");
  app.add_flag("--ground-from-classification", from_cls,
               "take ground from the input's classification (same as --set ground.source=classification)");
  app.add_flag("--explain", explain,
               "write per-point step fields (annotate_step, annotate_removed) and print per-step counts");
  cli::add_common(app, common);
  int rc = cli::parse(app, argc, argv);
  if (rc >= 0) return rc;
  return cli::run("terraseg-annotate", [&]() {
    AnnotateConfig cfg;
    if (!cli::load_config(common, cfg)) return 0;
    check_outputs({in}, {out});
    if (in.empty() || out.empty()) throw Error("terraseg-annotate", "--input and --output are required");
    if (from_cls) cfg.ground.source = "classification";
    auto t0 = std::chrono::steady_clock::now();
    PointCloud cloud = read_cloud(in);
    las::require_metric_crs(cloud.crs, in, "terraseg-annotate");
    if (cloud.empty()) throw Error(in, "has no points");
    log::info("annotate: " + std::to_string(cloud.size()) + " points from " + in);
    AnnotateResult r;
    try {
      r = annotate(cloud, cfg);
    } catch (const Error& e) {
      throw Error(in, e.what());
    }
    apply_annotation(cloud, r, cfg.classes, explain);
    write_cloud(cloud, out);
    double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    size_t n[3] = {0, 0, 0};
    for (uint8_t c : r.cls)
      if (c < 3) ++n[c];
    char b[256];
    std::snprintf(b, sizeof b, "annotate: %zu ground, %zu building, %zu tree -> %s (%.1f s)", n[0], n[1], n[2],
                  out.c_str(), secs);
    log::info(b);
    for (const auto& s : r.report)
      if (s.skipped) log::info("annotate: step '" + s.name + "' " + s.note);
    if (explain) {
      std::cout << report_table(r);
      std::cout << "\nannotate_step codes: " << step_legend() << "\n";
    }
    return 0;
  });
}
