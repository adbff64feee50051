// terraseg-train --data tiles.h5 [--data more.h5] --output RUN [--val val.h5]
//                [--init CKPT] [--stage ground|split|both] [--freeze ground]
//                [--resume] [--config C] [--set key=value]
// Trains the G/S U-Net pair on HDF5 voxel tiles (terraseg-prepare's output).
// RUN/best is the checkpoint to use for inference; see train/trainer.hpp.
// Data-parallel: start N copies with RANK/WORLD_SIZE/MASTER_ADDR/MASTER_PORT
// (torchrun) or under srun (SLURM_PROCID/SLURM_NTASKS); see train/distributed.hpp.
#include <algorithm>
#include <filesystem>

#include "data/core/output_paths.hpp"
#include "data/cli/cli_util.hpp"
#include "data/tiles/tiles_h5.hpp"
#include "model/checkpoint.hpp"
#include "train/distributed.hpp"
#include "train/trainer.hpp"

using namespace terraseg;

int main(int argc, char** argv) {
  CLI::App app{"terraseg-train: train models G (ground) and S (building/tree) on voxel tiles", "terraseg-train"};
  cli::CommonOptions common;
  std::vector<std::string> data_paths, val_paths;
  std::string output, init, stage, freeze;
  bool resume = false;
  std::string master_addr;
  int master_port = 0;
  app.add_option("--data", data_paths, "training tiles (HDF5 from terraseg-prepare; repeatable)");
  app.add_option("--val", val_paths, "validation tiles (HDF5; repeatable); best checkpoint by its weighted F1");
  app.add_option("--output", output, "run folder (checkpoints best/ and last/, log.csv, curves.png)");
  app.add_option("--init", init, "start from this checkpoint (fine-tuning)");
  app.add_option("--stage", stage, "ground, split or both (overrides config 'stage')")
      ->check(CLI::IsMember({"ground", "split", "both"}));
  app.add_option("--freeze", freeze, "ground: keep model G fixed (overrides config 'freeze')")
      ->check(CLI::IsMember({"none", "ground"}));
  app.add_flag("--resume", resume, "continue the interrupted run in --output (optimizer, epoch, RNG)");
  app.add_option("--master-addr", master_addr,
                 "data-parallel runs: address of rank 0 (MASTER_ADDR overrides; default 127.0.0.1)");
  app.add_option("--master-port", master_port,
                 "data-parallel runs: TCP port of rank 0's store (MASTER_PORT overrides; default 29500)");
  cli::add_common(app, common);
  if (int rc = cli::parse(app, argc, argv); rc >= 0) return rc;
  return cli::run("terraseg-train", [&]() {
    TrainConfig cfg;
    // A resumed run starts from the config it was started with.
    if (resume && common.config_path.empty() && std::filesystem::is_regular_file(output + "/config.yaml"))
      cfg = config::load<TrainConfig>(output + "/config.yaml");
    cfg.stop_after = 0;  // an interruption limit of the first invocation does not carry over
    if (!cli::load_config(common, cfg)) return 0;
    std::vector<std::string> inputs = data_paths;
    inputs.insert(inputs.end(), val_paths.begin(), val_paths.end());
    inputs.push_back(init);
    check_outputs(inputs, {output});  // the run folder
    if (!stage.empty()) cfg.stage = stage;
    if (!freeze.empty()) cfg.freeze = freeze;
    if (data_paths.empty()) throw Error("terraseg-train", "--data is required");
    if (output.empty()) throw Error("terraseg-train", "--output is required");
    if (resume && !init.empty()) throw Error("terraseg-train", "--resume and --init exclude each other");
    DistSetup dist = dist_setup_from_env(master_addr, master_port);
    if (dist.rank != 0) log::set_quiet(true);  // rank 0 logs
    TrainData data;
    data.train_stores = data_paths;
    {
      TileStoreReader first(data_paths.front());  // metadata only; tiles are streamed
      data.voxel = first.meta().voxel;
      data.class_map = first.meta().class_map;
    }
    // Stores prepared at other voxel sizes (multi-scale training): their sizes as multiples of the first's.
    for (const auto& p : data_paths) {
      double s = TileStoreReader(p).meta().voxel.voxel_size / data.voxel.voxel_size;
      if (s < 1 - 1e-9) throw Error(p, "voxel size is below the first store's: give the finest store first");
      bool known = false;
      for (double k : data.voxel_scales) known = known || std::abs(k - s) < 1e-9;
      if (!known) data.voxel_scales.push_back(s);
    }
    std::sort(data.voxel_scales.begin(), data.voxel_scales.end());
    for (const auto& p : val_paths) {
      if (dist.rank != 0) break;  // rank 0 alone validates
      std::vector<VoxelTile> tiles;
      VoxelConfig vc;
      load_tile_store(p, tiles, &vc, nullptr);
      if (std::abs(vc.voxel_size - data.voxel.voxel_size) > 1e-9)
        throw Error(p, "voxel size differs from the training data's");
      for (auto& t : tiles) data.val.push_back(std::move(t));
    }
    data.digest = digest_files(data_paths);
    TrainRequest req;
    req.output = output;
    req.init = init;
    req.resume = resume;
    ProcessGroup group(dist);
    req.group = &group;
    if (group.distributed())
      log::info("rank " + std::to_string(dist.rank) + " of " + std::to_string(dist.world_size) + " (" + dist.source +
                "), master " + dist.master_addr + ":" + std::to_string(dist.master_port));
    for (int i = 0; i < argc; ++i) req.command += (i ? " " : "") + std::string(argv[i]);
    TrainSummary s = train(std::move(data), cfg, req);
    if (s.stopped_early)
      log::info("stopped after epoch " + std::to_string(s.history.empty() ? 0 : s.history.back().epoch) +
                " (stop_after); continue with --resume");
    log::info("tile loader: peak " + std::to_string(s.loader_peak_bytes) + " bytes resident (bound data.max_resident_mb " +
              std::to_string(cfg.data.max_resident_mb) + " MiB = " +
              std::to_string(static_cast<long long>(cfg.data.max_resident_mb * 1048576.0)) + " bytes)");
    log::info("best epoch " + std::to_string(s.best_epoch) + " (score " + std::to_string(s.best_score) + "): " +
              output + "/best");
    return 0;
  });
}
