// The trainer: Adam over minibatches of voxel tiles, per-epoch validation,
// best/last checkpoints, resume, CSV log and PNG curves.
//
// Run folder layout (--output RUN):
//   RUN/best/       checkpoint with the best validation weighted F1 (inference uses this)
//   RUN/last/       checkpoint of the last finished epoch + optimizer.pt + trainer_state.yaml
//                   (written atomically together: --resume continues from it)
//   RUN/log.csv     one row per epoch; RUN/curves.png loss and F1 curves
//   RUN/config.yaml the effective training config
// Randomness (shuffle order, augmentation, dropout) is derived from (seed,
// epoch, sample), so a resumed run continues exactly as an uninterrupted one.
//
// Minibatches: one optimizer step consumes a global minibatch of
// batch_size x world_size tiles (world_size = number of processes, see
// train/distributed.hpp), the next tiles of the epoch's shuffled order. It is
// cut into world_size x micro_batches equal slices of batch_size / micro_batches
// consecutive tiles; rank r computes slices r*micro_batches .. +micro_batches-1.
// Every loss term is the class-weighted mean over the voxels of the whole
// global minibatch (per-slice sums divided by the all-reduced weight total),
// so the summed gradients equal those of one process holding it all. What a
// slice changes: BatchNorm batch statistics (over the slice's tiles) and the
// dropout draws (seeded per slice index). Hence R ranks at batch b equal one
// process at batch R*b with micro_batches R exactly, and equal one process at
// batch R*b without micro-batches when the networks use no BatchNorm and no
// dropout (tests/train/test_distributed.cpp). BatchNorm running statistics are
// averaged over the ranks after every epoch, before validation and checkpoints.
// Rank 0 alone validates and writes the run folder.
//
// Tiles are streamed from the stores (train/tile_stream.hpp): a rank reads
// only the tiles of its slices, with data.max_resident_mb bounding the
// loader's memory whatever the stores' size.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/core/config.hpp"
#include "data/label/metrics.hpp"
#include "data/tiles/voxel.hpp"
#include "model/hierarchy.hpp"
#include "model/net_config.hpp"
#include "train/augment.hpp"
#include "train/distributed.hpp"

namespace terraseg {

struct DataConfig {
  double max_resident_mb = 1024;
  template <class V>
  void visit(V& v) {
    v("max_resident_mb", max_resident_mb,
      "memory bound of the training tile loader per process, in MiB: tiles are read from the stores on demand and "
      "read ahead only within this bound (train/tile_stream.hpp)",
      config::in_range<double>(0.01, 1048576.0));
  }
};

struct TrainConfig {
  int epochs = 60;
  int batch_size = 6;
  double lr = 2e-3;
  double weight_decay = 1e-4;
  std::string lr_schedule = "cosine";
  int seed = 1;
  int threads = 0;
  std::string stage = "both";
  std::string freeze = "none";
  std::string class_weighting = "inv_sqrt";
  std::string split_input = "all";
  int prefetch_workers = 1;
  int stop_after = 0;
  int max_tiles_per_epoch = 0;
  bool use_rotated_tiles = true;
  double height_scale = 10.0;
  std::vector<std::string> blind_features;
  int micro_batches = 1;
  DataConfig data;
  NetConfig ground_net, split_net;
  AugmentConfig augment;

  template <class V>
  void visit(V& v) {
    v("epochs", epochs, "training epochs in total", config::in_range<int>(1, 100000));
    v("batch_size", batch_size, "tiles per minibatch and process (the global minibatch is batch_size x world size)", config::in_range<int>(1, 1024));
    v("lr", lr, "Adam learning rate", config::in_range<double>(1e-7, 1.0));
    v("weight_decay", weight_decay, "Adam weight decay (L2)", config::in_range<double>(0.0, 1.0));
    v("lr_schedule", lr_schedule, "constant or cosine (decay to 5% of lr over the epochs)",
      config::one_of({"constant", "cosine"}));
    v("seed", seed, "seed of initialisation, shuffling, augmentation and dropout", config::non_negative<int>());
    v("threads", threads, "torch threads (0 = all cores)", config::in_range<int>(0, 1024));
    v("stage", stage, "which networks train: ground (G), split (S) or both", config::one_of({"ground", "split", "both"}));
    v("freeze", freeze, "none, or ground: keep model G fixed (fine-tuning S only)", config::one_of({"none", "ground"}));
    v("class_weighting", class_weighting, "loss class weights from training voxel counts: none, inv_sqrt or inv",
      config::one_of({"none", "inv_sqrt", "inv"}));
    v("split_input", split_input,
      "what model S sees: all voxels, or only nonground ones (truth in training, G's output at inference); its "
      "loss is always on non-ground voxels only",
      config::one_of({"all", "nonground"}));
    v("prefetch_workers", prefetch_workers, "background threads reading and augmenting the next training tiles (0 = read in the training thread)",
      config::in_range<int>(0, 16));
    v("stop_after", stop_after, "stop after this many epochs in this invocation (0 = never; to test --resume)",
      config::non_negative<int>());
    v("max_tiles_per_epoch", max_tiles_per_epoch, "use at most this many (shuffled) training tiles per epoch (0 = all)",
      config::non_negative<int>());
    v("use_rotated_tiles", use_rotated_tiles, "train also on the rotated copies terraseg-prepare wrote");
    v("height_scale", height_scale, "metres per unit of the network's height channel (z * voxel_size / height_scale)",
      config::in_range<double>(0.01, 1000.0));
    v("blind_features", blind_features,
      "tile features the networks never see (fed as 0, like a feature constant over the training data), e.g. "
      "[r, g, b, has_colour] for a colour-blind model trained on coloured synthetic data; names from the tile store");
    v("micro_batches", micro_batches,
      "slices per minibatch and rank, whose gradients are summed (BatchNorm statistics and dropout per slice, as "
      "on that many ranks); must divide batch_size",
      config::in_range<int>(1, 1024));
    v.section("data", data, "how training tiles are read from the stores");
    v.section("ground_net", ground_net, "architecture of model G (ground vs non-ground)");
    v.section("split_net", split_net, "architecture of model S (building vs tree on non-ground voxels)");
    v.section("augment", augment, "on-the-fly augmentation of training tiles");
  }
};

// Training and validation tiles plus what the checkpoint must record about them.
// Training tiles come from `train_stores` (streamed) or, when that is empty,
// from `train` (in memory: tests, benchmarks). Validation tiles are in memory.
struct TrainData {
  std::vector<std::string> train_stores;
  std::vector<VoxelTile> train, val;
  VoxelConfig voxel;
  std::vector<double> voxel_scales{1.0};  // voxel sizes of the stores / voxel.voxel_size (sorted, unique)
  ClassMap class_map;
  std::string digest = "unknown";  // of the training data
};

struct TrainRequest {
  std::string output;   // run folder (created)
  std::string init;     // checkpoint to start from ("" = fresh)
  bool resume = false;  // continue RUN/last
  std::string command;  // recorded in checkpoints
  ProcessGroup* group = nullptr;  // data-parallel ranks (nullptr = one process)
};

struct EpochRecord {
  int epoch = 0;  // 1-based
  double lr = 0, loss = 0, loss_ground = 0, loss_split = 0;
  double val_weighted_f1 = -1;
  std::vector<double> val_f1, val_iou;  // ground, building, tree
  double seconds = 0, voxels_per_s = 0, tiles_per_s = 0;
  size_t voxels = 0, tiles = 0;
};

struct TrainSummary {
  std::vector<EpochRecord> history;  // all epochs so far (resumed runs include earlier ones)
  int best_epoch = 0;
  double best_score = -1;
  bool stopped_early = false;  // stop_after reached before `epochs`
  size_t loader_peak_bytes = 0;  // most bytes the tile loader held at once (this rank)
};

// Trains; writes the run folder. Throws Error on bad input.
TrainSummary train(TrainData data, const TrainConfig& cfg, const TrainRequest& req);

// Fine-tuning (TrainRequest::init): features that `h` is blind to (constant normalisation, fed
// as 0) but that vary in the new training data (`fresh`: normalisation fitted on it) and are not
// listed in `keep_blind` get `fresh`'s mean and std, and the first-layer weights that read them
// are set to 0 (Hierarchy::zero_feature_inputs). The networks then start out computing exactly
// what the checkpoint computed and learn to use those features (e.g. colour after a
// colour-blind pre-training). Returns the names of the features unblinded.
std::vector<std::string> unblind_features(Hierarchy& h, const FeatureNorm& fresh,
                                          const std::vector<std::string>& keep_blind);

// Voxel-level validation metrics of `h` on labelled tiles (rotation 0 only,
// core voxels only, each voxel weighted by its point count), 3 classes.
// If `ground_split` is non-null it gets the ground / non-ground matrix.
Metrics evaluate_voxels(const Hierarchy& h, const std::vector<VoxelTile>& tiles, int batch = 6,
                        ConfusionMatrix* ground_split = nullptr);

// Loads an HDF5 tile store (all tiles, in memory); voxel/class map from its attributes.
void load_tile_store(const std::string& path, std::vector<VoxelTile>& tiles, VoxelConfig* voxel,
                     ClassMap* class_map);

}  // namespace terraseg
