// The ground of a cloud by the segmentation model, for ground.source model /
// auto (fusion/pipeline.hpp). terraseg-infer, the binary that runs models,
// segments a scratch copy of the cloud (the streamed path of every
// terraseg-infer output: tiles, G then S, post-processing) and its ground
// class is read back, so that neither the fusion library nor terraseg-fuse
// links LibTorch (loading it costs every run about 0.6 s).
#pragma once
#include <string>

#include "fusion/pipeline.hpp"

namespace terraseg::fusion {

// infer_binary: path of terraseg-infer (cli: sibling_binary("terraseg-infer"));
// checkpoint: passed as --checkpoint, "" = terraseg-infer's default model;
// ground_class: the ASPRS code terraseg-infer writes for ground.
GroundModel infer_ground_model(const std::string& infer_binary, const std::string& checkpoint, int ground_class = 2);

}  // namespace terraseg::fusion
