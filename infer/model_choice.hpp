// Which checkpoint terraseg-infer uses when none is given (--checkpoint):
// the colour-aware one (models/colour, fine-tuned from models/default with
// r, g, b, has_colour as inputs) for inputs with real colour, the colour-blind
// models/default otherwise.
//
//   model.colour: auto  colour-aware when the input has real colour: RGB
//                       fields that are not all zero among the first
//                       colour_scan_points points (8- or 16-bit, any scale;
//                       the voxelizer scales either to 0..1), no pulse with
//                       several returns among them (photogrammetry, meshes:
//                       coloured LiDAR keeps the default, which scored higher
//                       on it: experiments/RESULTS.md, "Colour-aware
//                       checkpoint"), and a colour checkpoint next to the
//                       default one; else default
//                 on    the colour-aware checkpoint (an error when absent)
//                 off   the default checkpoint
// A catalog is judged by its first file. The choice and its reason are logged.
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/config.hpp"

namespace terraseg {

struct ModelChoiceConfig {
  std::string colour = "auto";
  int colour_scan_points = 1000000;
  template <class V>
  void visit(V& v) {
    v("colour", colour,
      "without --checkpoint: auto = the colour-aware checkpoint (colour/ next to default/) when the input has "
      "non-zero RGB and no multi-return pulses (photogrammetry, meshes; coloured LiDAR keeps the default), else the "
      "colour-blind default; on = always the colour-aware one; off = always the default",
      config::one_of({"auto", "on", "off"}));
    v("colour_scan_points", colour_scan_points,
      "auto: points read from the start of the input to look for non-zero RGB and multi-return pulses",
      config::in_range<int>(1, 1000000000));
  }
};

// What auto looks at among the first `max_points` points of `path`.
struct InputLook {
  bool colour = false;        // RGB fields, and one point with non-zero colour
  bool multi_return = false;  // one point whose pulse has several returns (LiDAR); looked for only with RGB fields
};
InputLook look_at_input(const std::string& path, uint64_t max_points);
// look_at_input(path, max_points).colour.
bool input_has_colour(const std::string& path, uint64_t max_points);

struct ModelChoice {
  std::string checkpoint;  // folder
  std::string reason;      // for the log
};

// The checkpoint for `input` (a file): `explicit_ckpt` when given; otherwise by cfg.colour between
// `default_ckpt` and the colour/ folder beside it. Error when `on` and no colour checkpoint exists.
ModelChoice choose_checkpoint(const std::string& explicit_ckpt, const std::string& default_ckpt,
                              const std::string& input, const ModelChoiceConfig& cfg);

// The colour-aware checkpoint folder that goes with a default one: <parent of default>/colour.
std::string colour_checkpoint_beside(const std::string& default_ckpt);

}  // namespace terraseg
