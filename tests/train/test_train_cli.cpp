// terraseg-train end to end: HDF5 tile stores in, a run stopped after one
// epoch (stop_after) then continued with --resume, and a bad input refused.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "data/tiles/tiles_h5.hpp"
#include "synth_tiles.hpp"
#include "test_support.hpp"

namespace fs = std::filesystem;
using namespace terraseg;

TEST(TrainCli, TrainsFromHdf5StopsAndResumes) {
  test::TempDir tmp;
  VoxelConfig vc = test::tiny_voxel_config();
  TileStoreMeta meta;
  meta.voxel = vc;
  for (const char* name : {"train.h5", "val.h5"}) {
    TileStoreWriter w(tmp.file(name), meta);
    for (const auto& t : test::synth_tiles(name[0] == 't' ? 4 : 2, name[0] == 't' ? 3 : 4)) w.write(t);
    w.close();
  }
  std::vector<std::string> args = {"--data", tmp.file("train.h5"), "--val", tmp.file("val.h5"), "--output",
                                   tmp.file("run"), "--quiet", "--set", "epochs=3", "--set", "stop_after=1",
                                   "--set", "threads=1", "--set", "ground_net.base_channels=4",
                                   "--set", "split_net.base_channels=4"};
  auto r = test::run_binary("terraseg-train", args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(tmp.file("run/best/model.yaml")));
  auto r2 = test::run_binary("terraseg-train", {"--data", tmp.file("train.h5"), "--val", tmp.file("val.h5"),
                                                "--output", tmp.file("run"), "--resume", "--quiet"});
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  std::ifstream csv(tmp.file("run/log.csv"));
  int lines = 0;
  for (std::string l; std::getline(csv, l);) ++lines;
  EXPECT_EQ(lines, 4);  // header + epochs 1..3 (1 before the stop, 2 after resuming)
  // Bad input: one line naming the file, non-zero exit.
  auto bad = test::run_binary("terraseg-train", {"--data", tmp.file("missing.h5"), "--output", tmp.file("run2")});
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_NE(bad.err.find("missing.h5"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(tmp.file("run2/best")));
}

TEST(TrainCli, StoresAtSeveralVoxelSizesTrainOneCheckpoint) {
  // A store at the tiny grid's voxel size and one at twice it: one run, and the checkpoint records
  // voxel_scales [1, 2]; a store finer than the first is refused, naming it.
  test::TempDir tmp;
  TileStoreMeta meta;
  meta.voxel = test::tiny_voxel_config();
  for (double s : {1.0, 2.0, 0.5}) {
    TileStoreMeta m = meta;
    m.voxel.voxel_size *= s;
    TileStoreWriter w(tmp.file("s" + std::to_string(int(s * 2)) + ".h5"), m);
    for (auto t : test::synth_tiles(2, 5)) {
      t.voxel_size = m.voxel.voxel_size;
      w.write(t);
    }
    w.close();
  }
  std::vector<std::string> common = {"--quiet", "--set", "epochs=1", "--set", "threads=1", "--set",
                                     "ground_net.base_channels=4", "--set", "split_net.base_channels=4"};
  std::vector<std::string> args = {"--data", tmp.file("s2.h5"), "--data", tmp.file("s4.h5"), "--output",
                                   tmp.file("run")};
  args.insert(args.end(), common.begin(), common.end());
  auto r = test::run_binary("terraseg-train", args);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  std::ifstream y(tmp.file("run/last/model.yaml"));
  std::string text((std::istreambuf_iterator<char>(y)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("voxel_scales: [1, 2]"), std::string::npos) << text;
  std::vector<std::string> bad = {"--data", tmp.file("s2.h5"), "--data", tmp.file("s1.h5"), "--output",
                                  tmp.file("run2")};
  bad.insert(bad.end(), common.begin(), common.end());
  auto b = test::run_binary("terraseg-train", bad);
  EXPECT_NE(b.exit_code, 0);
  EXPECT_NE(b.err.find("s1.h5"), std::string::npos) << b.err;
}
