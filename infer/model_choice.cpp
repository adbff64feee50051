// Checkpoint choice by input colour. See model_choice.hpp.
#include "infer/model_choice.hpp"

#include <algorithm>
#include <filesystem>

#include "data/core/error.hpp"
#include "data/io/io.hpp"

namespace fs = std::filesystem;

namespace terraseg {

InputLook look_at_input(const std::string& path, uint64_t max_points) {
  InputLook look;
  auto reader = open_reader(path);
  if (!reader->header().has_rgb) return look;  // no colour: nothing else decides (multi_return is not looked for)
  PointCloud chunk;
  uint64_t seen = 0;
  while (seen < max_points && (!look.colour || !look.multi_return)) {
    const size_t n = reader->read(chunk, size_t(std::min<uint64_t>(max_points - seen, 262144)));
    if (n == 0) break;
    look.colour = look.colour || chunk.rgb_nonzero();
    look.multi_return = look.multi_return || std::any_of(chunk.number_of_returns.begin(),
                                                         chunk.number_of_returns.end(), [](uint8_t r) { return r > 1; });
    seen += n;
  }
  return look;
}

bool input_has_colour(const std::string& path, uint64_t max_points) { return look_at_input(path, max_points).colour; }

std::string colour_checkpoint_beside(const std::string& default_ckpt) {
  return (fs::path(default_ckpt).lexically_normal().parent_path() / "colour").string();
}

ModelChoice choose_checkpoint(const std::string& explicit_ckpt, const std::string& default_ckpt,
                              const std::string& input, const ModelChoiceConfig& cfg) {
  if (!explicit_ckpt.empty()) return {explicit_ckpt, "given by --checkpoint"};
  const std::string colour = colour_checkpoint_beside(default_ckpt);
  std::error_code ec;
  const bool have_colour_ckpt = fs::exists(fs::path(colour) / "model.yaml", ec);
  if (cfg.colour == "off") return {default_ckpt, "colour-blind default (model.colour: off)"};
  if (cfg.colour == "on") {
    if (!have_colour_ckpt) throw Error(colour, "model.colour is on but there is no colour-aware checkpoint here");
    return {colour, "colour-aware (model.colour: on)"};
  }
  const InputLook look = input.empty() ? InputLook() : look_at_input(input, uint64_t(cfg.colour_scan_points));
  if (!look.colour) return {default_ckpt, "colour-blind default: the input has no colour (no RGB or all zero)"};
  if (look.multi_return)
    return {default_ckpt,
            "colour-blind default: the input has colour but is LiDAR (pulses with several returns); the colour-aware "
            "checkpoint is for photogrammetry (model.colour: on to use it)"};
  if (!have_colour_ckpt)
    return {default_ckpt, "colour-blind default: the input has colour but " + colour + " does not exist"};
  return {colour, "colour-aware: the input has colour (model.colour: auto)"};
}

}  // namespace terraseg
