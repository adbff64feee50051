// G's ground of an in-memory cloud, for a tool that needs ground but finds
// no ground classes (terraseg-fuse's ground.source: model / auto). The cloud
// is written to a scratch LAS file and segmented by run_inference, the path
// every terraseg-infer output takes (tiles, G then S, post-processing); the
// checkpoint is loaded on the first call.
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "infer/runner.hpp"

namespace terraseg {

class Hierarchy;

class ModelGroundSegmenter {
 public:
  explicit ModelGroundSegmenter(std::string checkpoint, InferConfig cfg = {});
  ~ModelGroundSegmenter();
  // 1 = ground (the class written as cfg.classes.out_ground), one value per
  // point of `cloud`, in its order; errors name `name`.
  std::vector<uint8_t> operator()(const PointCloud& cloud, const std::string& name);
  const std::string& checkpoint() const { return checkpoint_; }

 private:
  std::string checkpoint_;
  InferConfig cfg_;
  std::shared_ptr<Hierarchy> model_;
};

}  // namespace terraseg
