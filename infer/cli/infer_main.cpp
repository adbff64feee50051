// terraseg-infer --input IN --output OUT [--checkpoint CKPT] [--config C] [--quiet]
// Segments a point cloud of any size into ground / building / tree (see infer/runner.hpp).
#include <filesystem>
#include <iostream>

#include "data/cli/cli_util.hpp"
#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "infer/runner.hpp"
#include "model/hierarchy.hpp"
#include "data/mesh/mesh_sample.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  terraseg::enable_mesh_inputs();  // mesh inputs are sampled to points
  return cli::run("terraseg-infer", [&]() -> int {
    CLI::App app{"Segment an aerial point cloud (LAS/LAZ/PLY) into ground (2), building (6), tree (5); "
                 "1 = not labelled. Every input field is kept; only the classification changes."};
    app.name("terraseg-infer");
    std::string input, output, checkpoint;
    bool report_json = false;
    app.add_option("--input,-i", input, "input point cloud (.las, .laz or .ply)");
    app.add_option("--output,-o", output, "output point cloud (.las, .laz or .ply)");
    app.add_option("--checkpoint,-c", checkpoint,
                   "checkpoint folder (default: $TERRASEG_MODELS/default or <bin>/../../models/default)");
    bool probs = false;
    app.add_flag("--probabilities", probs,
                 "also write prob_ground/prob_building/prob_tree extra bytes (same as --set probabilities=true)");
    app.add_flag("--summary", report_json, "print the run summary on stdout (timings, post-processing counts)");
    cli::CommonOptions common;
    cli::add_common(app, common);
    if (int rc = cli::parse(app, argc, argv); rc >= 0) return rc;
    InferConfig cfg;
    if (!cli::load_config(common, cfg)) return 0;
    if (probs) cfg.probabilities = true;
    if (input.empty() || output.empty()) {
      std::fprintf(stderr, "terraseg-infer: --input and --output are required (see --help)\n");
      return 2;
    }
    if (!std::filesystem::exists(input)) throw Error(input, "no such file");
    const bool explicit_ckpt = !checkpoint.empty();
    if (!explicit_ckpt) checkpoint = default_checkpoint(argv[0]);
    if (!std::filesystem::exists(std::filesystem::path(checkpoint) / "model.yaml"))
      throw Error(checkpoint, explicit_ckpt ? "not a checkpoint folder (no model.yaml)"
                                            : "default checkpoint not found (pass --checkpoint or set "
                                              "TERRASEG_MODELS to the folder holding default/)");
    Hierarchy model = Hierarchy::load(checkpoint);
    log::info("checkpoint " + checkpoint);
    InferReport rep = run_inference(input, output, model, cfg);
    log::info(rep.summary());
    if (report_json) std::cout << rep.summary() << "\n";
    return 0;
  });
}
