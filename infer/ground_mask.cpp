#include "infer/ground_mask.hpp"

#include <filesystem>

#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/io/io.hpp"
#include "infer/scratch.hpp"
#include "model/hierarchy.hpp"

namespace terraseg {

ModelGroundSegmenter::ModelGroundSegmenter(std::string checkpoint, InferConfig cfg) : checkpoint_(std::move(checkpoint)), cfg_(std::move(cfg)) {}
ModelGroundSegmenter::~ModelGroundSegmenter() = default;

std::vector<uint8_t> ModelGroundSegmenter::operator()(const PointCloud& cloud, const std::string& name) {
  if (!model_) {
    if (!std::filesystem::exists(std::filesystem::path(checkpoint_) / "model.yaml"))
      throw Error(checkpoint_, "not a checkpoint folder (no model.yaml): ground by the model needs one (--checkpoint)");
    model_ = std::make_shared<Hierarchy>(Hierarchy::load(checkpoint_));
  }
  log::info(name + ": ground from the model " + checkpoint_);
  RunScratch scratch(RunScratch::default_parent(cfg_.temp_dir));
  const std::string in = scratch.path() + "/cloud.las", out = scratch.path() + "/labelled.las";
  PointCloud labelled;
  try {
    write_cloud(cloud, in);
    run_inference(in, out, *model_, cfg_);
    labelled = read_cloud(out);
  } catch (const Error& e) {
    throw Error(name, std::string("ground by the model failed: ") + e.what());
  }
  if (labelled.size() != cloud.size() || !labelled.has_classification())
    throw Error(name, "ground by the model: the segmented copy has " + std::to_string(labelled.size()) + " points for " +
                          std::to_string(cloud.size()));
  std::vector<uint8_t> mask(cloud.size());
  for (size_t i = 0; i < mask.size(); ++i) mask[i] = labelled.classification[i] == cfg_.classes.out_ground;
  return mask;
}

}  // namespace terraseg
