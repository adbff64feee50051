// terraseg-infer --input IN --output OUT [--checkpoint CKPT] [--config C] [--quiet]
// terraseg-infer --input A --input B... | DIR | 'GLOB' --output-dir D [--shard I/N] [--resume]
// Segments a point cloud of any size into ground / building / tree (see
// infer/runner.hpp); a catalog of files as one scene (infer/catalog_job.hpp).
#include <filesystem>
#include <iostream>

#include "data/core/output_paths.hpp"
#include "data/cli/cli_util.hpp"
#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "infer/catalog_job.hpp"
#include "infer/model_choice.hpp"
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
    std::vector<std::string> inputs;
    std::string output, output_dir, checkpoint, shard, tmp_dir;
    bool report_json = false, resume = false, no_context = false;
    app.add_option("--input,-i", inputs,
                   "input point cloud (.las, .laz or .ply); with --output-dir: several files, folders or globs (a catalog)");
    app.add_option("--output,-o", output, "output point cloud (.las, .laz or .ply), for one input");
    app.add_option("--output-dir", output_dir,
                   "catalog mode: one labelled file per input here, same name, plus manifest-<I>-of-<N>.json");
    app.add_option("--shard", shard,
                   "catalog mode: label shard I of N (I/N, points-balanced; default SLURM_ARRAY_TASK_ID/COUNT, else 0/1)");
    app.add_flag("--resume", resume, "catalog mode: skip outputs that the folder's manifests record as complete");
    app.add_flag("--no-context", no_context,
                 "catalog mode: do not read neighbouring files' points within the halo (borders then differ)");
    app.add_option("--tmp-dir", tmp_dir, "scratch folder (same as --set temp_dir=...; default $TMPDIR, else /tmp)");
    app.add_option("--checkpoint,-c", checkpoint,
                   "checkpoint folder (default: $TERRASEG_MODELS/default or <bin>/../../models/default, or colour/ beside it for coloured input: model.colour)");
    bool probs = false;
    app.add_flag("--probabilities", probs,
                 "also write prob_ground/prob_building/prob_tree extra bytes (same as --set probabilities=true)");
    bool in_place = false;
    app.add_flag("--in-place", in_place, "allow --output to be the --input file (replaced once the run succeeds)");
    app.add_flag("--summary", report_json, "print the run summary on stdout (timings, post-processing counts)");
    cli::CommonOptions common;
    cli::add_common(app, common);
    if (int rc = cli::parse(app, argc, argv); rc >= 0) return rc;
    InferConfig cfg;
    if (!cli::load_config(common, cfg)) return 0;
    if (probs) cfg.probabilities = true;
    if (!tmp_dir.empty()) cfg.temp_dir = tmp_dir;
    const bool catalog = !output_dir.empty();
    if (inputs.empty() || (catalog ? !output.empty() : (output.empty() || inputs.size() != 1))) {
      std::fprintf(stderr,
                   "terraseg-infer: give --input IN --output OUT, or --input ... --output-dir DIR (see --help)\n");
      return 2;
    }
    if (!catalog && !std::filesystem::exists(inputs[0])) throw Error(inputs[0], "no such file");
    if (!catalog) check_outputs({inputs[0]}, {output}, in_place, "--in-place");
    if (!catalog && (!shard.empty() || resume || no_context))
      throw Error("terraseg-infer", "--shard, --resume and --no-context need --output-dir");
    CatalogJob job;
    job.shard = shard.empty() ? shard_from_env() : parse_shard(shard);
    const bool explicit_ckpt = !checkpoint.empty();
    if (!explicit_ckpt) {
      const std::string def = default_checkpoint(argv[0]);
      if (!std::filesystem::exists(std::filesystem::path(def) / "model.yaml"))
        throw Error(def, "default checkpoint not found (pass --checkpoint or set TERRASEG_MODELS to the folder "
                         "holding default/)");
      const std::vector<std::string> files = catalog ? expand_inputs(inputs) : inputs;
      const std::string probe = files.empty() ? "" : files.front();  // none: run_catalog says so
      const ModelChoice choice = choose_checkpoint("", def, probe, cfg.model);
      checkpoint = choice.checkpoint;
      log::info("model: " + choice.reason + (catalog ? " (judged by " + probe + ")" : ""));
    }
    if (!std::filesystem::exists(std::filesystem::path(checkpoint) / "model.yaml"))
      throw Error(checkpoint, "not a checkpoint folder (no model.yaml)");
    Hierarchy model = Hierarchy::load(checkpoint);
    log::info("checkpoint " + checkpoint);
    if (catalog) {
      job.inputs = inputs;
      job.output_dir = output_dir;
      job.resume = resume;
      job.context = !no_context;
      job.model_digest = checkpoint_digest(checkpoint);
      const CatalogJobReport rep = run_catalog(job, model, cfg);
      log::info(rep.summary());
      if (report_json) std::cout << rep.summary() << "\n";
      if (rep.failed > 0) throw Error(rep.manifest, std::to_string(rep.failed) + " file(s) failed (see the manifest)");
      return 0;
    }
    InferReport rep = run_inference(inputs[0], output, model, cfg);
    log::info(rep.summary());
    if (report_json) std::cout << rep.summary() << "\n";
    return 0;
  });
}
