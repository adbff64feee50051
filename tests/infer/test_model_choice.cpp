// Checkpoint choice by input colour (infer/model_choice.hpp): without --checkpoint,
// coloured inputs (8- or 16-bit RGB, LAS or PLY) get the colour-aware checkpoint beside the
// default one, inputs without RGB or with all-zero RGB get the default; model.colour on/off
// and --checkpoint override; and terraseg-infer says which it used.
#include <gtest/gtest.h>

#include <filesystem>

#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "infer/model_choice.hpp"
#include "model/hierarchy.hpp"
#include "test_support.hpp"
#include "tiny_model.hpp"

using namespace terraseg;

namespace {

// A flat 40 x 40 m patch; rgb(i) gives each point's colour (nullptr: no RGB fields).
PointCloud patch(std::array<uint16_t, 3> (*rgb)(size_t)) {
  PointCloud c;
  c.origin = Eigen::Vector3d(500000.0, 5000000.0, 10.0);
  for (size_t i = 0; i < 1600; ++i) {
    c.xyz.push_back({float(i % 40), float(i / 40), 0.01f * float(i % 7)});
    c.classification.push_back(2);
    if (rgb) c.rgb.push_back(rgb(i));
  }
  return c;
}
std::array<uint16_t, 3> zero(size_t) { return {0, 0, 0}; }
std::array<uint16_t, 3> eight_bit(size_t i) { return {uint16_t(i % 200), 120, 40}; }
std::array<uint16_t, 3> sixteen_bit(size_t i) { return {uint16_t(256 * (i % 200)), 30000, 9000}; }
std::array<uint16_t, 3> late_colour(size_t i) { return {0, 0, uint16_t(i >= 1500 ? 200 : 0)}; }

struct Models {
  test::TempDir dir;
  std::string def = dir.file("models/default"), colour = dir.file("models/colour");
  explicit Models(bool with_colour) {
    std::filesystem::create_directories(dir.file("models"));
    Hierarchy(test::tiny_meta(32), 1).save(def);
    if (with_colour) Hierarchy(test::tiny_meta(32), 2).save(colour);
  }
};

}  // namespace

TEST(ModelChoice, ColourAwareOnlyForInputsWithRealColour) {
  Models m(true);
  const std::string none = m.dir.file("none.las"), zeros = m.dir.file("zero.las"), c8 = m.dir.file("c8.las"),
                    c16 = m.dir.file("c16.laz"), ply = m.dir.file("c.ply"), late = m.dir.file("late.las");
  write_cloud(patch(nullptr), none);
  write_cloud(patch(zero), zeros);
  write_cloud(patch(eight_bit), c8);
  write_cloud(patch(sixteen_bit), c16);
  write_cloud(patch(sixteen_bit), ply);
  write_cloud(patch(late_colour), late);
  EXPECT_FALSE(input_has_colour(none, 1000000));
  EXPECT_FALSE(input_has_colour(zeros, 1000000));
  EXPECT_TRUE(input_has_colour(c8, 1000000));
  EXPECT_TRUE(input_has_colour(c16, 1000000));
  EXPECT_TRUE(input_has_colour(ply, 1000000));
  EXPECT_TRUE(input_has_colour(late, 1600));
  EXPECT_FALSE(input_has_colour(late, 1000));  // colour only after the scanned points

  EXPECT_EQ(colour_checkpoint_beside(m.def), m.colour);
  ModelChoiceConfig cfg;  // auto
  for (const auto& f : {c8, c16, ply}) EXPECT_EQ(choose_checkpoint("", m.def, f, cfg).checkpoint, m.colour) << f;
  for (const auto& f : {none, zeros}) EXPECT_EQ(choose_checkpoint("", m.def, f, cfg).checkpoint, m.def) << f;
  EXPECT_NE(choose_checkpoint("", m.def, zeros, cfg).reason.find("no colour"), std::string::npos);
  EXPECT_EQ(choose_checkpoint(m.dir.file("mine"), m.def, c8, cfg).checkpoint, m.dir.file("mine"));
  cfg.colour = "off";
  EXPECT_EQ(choose_checkpoint("", m.def, c8, cfg).checkpoint, m.def);
  cfg.colour = "on";
  EXPECT_EQ(choose_checkpoint("", m.def, none, cfg).checkpoint, m.colour);
}

TEST(ModelChoice, ColouredLidarKeepsTheDefault) {
  // Coloured points where some pulses have two returns (airborne LiDAR with RGB): auto keeps the default; the same
  // points with single returns (photogrammetry) get the colour-aware checkpoint; model.colour on still forces it.
  Models m(true);
  PointCloud lidar = patch(eight_bit), photo = patch(eight_bit);
  for (size_t i = 0; i < lidar.size(); ++i) {
    lidar.number_of_returns.push_back(i % 10 == 0 ? 2 : 1);
    lidar.return_number.push_back(1);
    photo.number_of_returns.push_back(1);
    photo.return_number.push_back(1);
  }
  const std::string fl = m.dir.file("lidar.las"), fp = m.dir.file("photo.las");
  write_cloud(lidar, fl);
  write_cloud(photo, fp);
  EXPECT_TRUE(look_at_input(fl, 1000000).multi_return);
  EXPECT_FALSE(look_at_input(fp, 1000000).multi_return);
  ModelChoiceConfig cfg;
  const ModelChoice c = choose_checkpoint("", m.def, fl, cfg);
  EXPECT_EQ(c.checkpoint, m.def);
  EXPECT_NE(c.reason.find("LiDAR"), std::string::npos) << c.reason;
  EXPECT_EQ(choose_checkpoint("", m.def, fp, cfg).checkpoint, m.colour);
  cfg.colour = "on";
  EXPECT_EQ(choose_checkpoint("", m.def, fl, cfg).checkpoint, m.colour);
}

TEST(ModelChoice, WithoutAColourCheckpointAutoFallsBackAndOnIsAnError) {
  Models m(false);
  const std::string c8 = m.dir.file("c8.las");
  write_cloud(patch(eight_bit), c8);
  ModelChoiceConfig cfg;
  const ModelChoice c = choose_checkpoint("", m.def, c8, cfg);
  EXPECT_EQ(c.checkpoint, m.def);
  EXPECT_NE(c.reason.find("does not exist"), std::string::npos) << c.reason;
  cfg.colour = "on";
  EXPECT_THROW(choose_checkpoint("", m.def, c8, cfg), Error);
}

TEST(ModelChoice, InferLogsTheCheckpointItPicked) {
  Models m(true);
  const std::string c8 = m.dir.file("c8.las"), zeros = m.dir.file("zero.las");
  write_cloud(patch(eight_bit), c8);
  write_cloud(patch(zero), zeros);
  auto run = [&](const std::string& in, const std::string& colour) {
    return test::run_binary("terraseg-infer", {"--input", in, "--output", m.dir.file("out.las"), "--set",
                                               "threads=1", "--set", "model.colour=" + colour});
  };
  setenv("TERRASEG_MODELS", m.dir.file("models").c_str(), 1);
  test::RunResult a = run(c8, "auto"), b = run(zeros, "auto"), c = run(c8, "off");
  unsetenv("TERRASEG_MODELS");
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_NE(a.err.find("model: colour-aware"), std::string::npos) << a.err;
  EXPECT_NE(a.err.find("checkpoint " + m.colour), std::string::npos) << a.err;
  ASSERT_EQ(b.exit_code, 0) << b.err;
  EXPECT_NE(b.err.find("checkpoint " + m.def), std::string::npos) << b.err;
  ASSERT_EQ(c.exit_code, 0) << c.err;
  EXPECT_NE(c.err.find("model.colour: off"), std::string::npos) << c.err;
}
