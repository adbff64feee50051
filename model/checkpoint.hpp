// Checkpoints: a self-describing folder, written atomically (temp folder, then rename).
//
//   <dir>/model.yaml   architecture + hyper-parameters of G and S, voxel config,
//                      feature list + normalisation, class map, digest of the
//                      training data, git revision, training summary
//   <dir>/ground.pt    weights of model G (ground vs non-ground)
//   <dir>/split.pt     weights of model S (building vs tree on non-ground)
//
// Inference needs nothing else (model/hierarchy.hpp loads it). No torch here.
#pragma once
#include <functional>
#include <string>
#include <vector>

#include "data/core/classes.hpp"
#include "data/core/digest.hpp"
#include "data/tiles/voxel.hpp"
#include "model/features_norm.hpp"
#include "model/net_config.hpp"

namespace terraseg {

struct CheckpointMeta {
  int format_version = 1;
  NetConfig ground_net, split_net;
  VoxelConfig voxel;                  // voxel size, tile size, halo, tile_z, z anchor of the training tiles
  // Voxel sizes of the training tiles as multiples of voxel.voxel_size (sorted, 1 first): a checkpoint
  // trained on stores prepared at 0.5, 1 and 2 m records {1, 2, 4}; inference at voxel.voxel_size times
  // a scale inside [1, max] is then within what it saw (infer's density adaptation).
  std::vector<double> voxel_scales{1.0};
  FeatureNorm norm;                   // features (names, order) and their normalisation
  ClassMap class_map;                 // ASPRS <-> class map the labels were made with
  std::string split_input = "all";    // S sees "all" voxels or only "nonground" ones (loss: non-ground only)
  double height_scale = 10.0;         // metres per unit of the height channel (z * voxel_size / height_scale)
  std::vector<std::string> stages_trained;  // subset of {"ground", "split"}
  std::string data_digest = "unknown";      // digest of the training data file(s)
  std::string git_revision = "unknown";     // `git rev-parse HEAD` at training time
  std::string created_utc;                  // ISO time of writing
  std::string command;                      // how it was made (command line)
  int epoch = 0;                            // epochs trained so far
  double val_weighted_f1 = -1.0;            // validation weighted F1 of these weights (-1: none)
  std::vector<double> val_f1;               // per class ground, building, tree (may be empty)
  std::vector<double> val_iou;
};

// model.yaml <-> CheckpointMeta. read_meta throws Error(path, ...) on bad files.
void write_meta(const CheckpointMeta& m, const std::string& path);
CheckpointMeta read_meta(const std::string& path);

// Writes a folder atomically: fill(temp_dir) writes the files, then the
// temp folder replaces `dir` by rename (an existing `dir` is replaced).
void write_folder_atomically(const std::string& dir, const std::function<void(const std::string&)>& fill);

// digest_files(): data/core/digest.hpp (included above).
// `git rev-parse HEAD` of the source tree this binary was built from (at
// build time), or "unknown" when it was not a git checkout.
std::string git_revision();
std::string utc_now_iso();

}  // namespace terraseg
