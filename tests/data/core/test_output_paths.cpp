// Tests of the output checks of every writing binary (data/core/output_paths.hpp).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "data/core/error.hpp"
#include "data/core/output_paths.hpp"
#include "data/test_io_util.hpp"
#include "test_support.hpp"

using namespace terraseg;
using terraseg::test::error_of;

TEST(OutputPaths, SameFileByPathAndByInode) {
  test::TempDir d;
  std::ofstream(d.file("a.las")) << "a";
  std::ofstream(d.file("b.las")) << "b";
  std::filesystem::create_hard_link(d.file("a.las"), d.file("hard.las"));
  std::filesystem::create_symlink(d.file("a.las"), d.file("soft.las"));
  EXPECT_TRUE(same_file(d.file("a.las"), d.file("a.las")));
  EXPECT_TRUE(same_file(d.file("a.las"), d.path() + "/./x/../a.las"));
  EXPECT_TRUE(same_file(d.file("a.las"), d.file("hard.las")));
  EXPECT_TRUE(same_file(d.file("soft.las"), d.file("a.las")));
  EXPECT_FALSE(same_file(d.file("a.las"), d.file("b.las")));
  EXPECT_FALSE(same_file(d.file("a.las"), d.file("new.las")));
  EXPECT_TRUE(same_file(d.file("new.las"), d.path() + "/./new.las"));  // neither exists: by path
}

TEST(OutputPaths, OutputOverAnInputIsRefusedUnlessInPlace) {
  test::TempDir d;
  std::ofstream(d.file("in.las")) << "x";
  const std::string e = error_of([&] { check_outputs({d.file("in.las")}, {d.file("in.las")}, false, "--in-place"); });
  EXPECT_NE(e.find("is also an input"), std::string::npos) << e;
  EXPECT_NE(e.find("--in-place"), std::string::npos) << e;
  EXPECT_EQ(error_of([&] { check_outputs({d.file("in.las")}, {d.file("in.las")}, true); }), "");
  EXPECT_EQ(error_of([&] { check_outputs({d.file("in.las"), ""}, {d.file("out.las"), ""}); }), "");
  const std::string e2 = error_of([&] { check_outputs({"", d.file("in.las")}, {d.file("r.json"), d.file("in.las")}); });
  EXPECT_NE(e2.find("is also an input"), std::string::npos) << e2;
  EXPECT_EQ(e2.find("--in-place"), std::string::npos) << "no such flag offered: " << e2;
}

TEST(OutputPaths, MissingOutputFolderIsNamed) {
  test::TempDir d;
  const std::string e = error_of([&] { check_outputs({}, {d.file("missing/sub/o.las")}); });
  EXPECT_NE(e.find("output folder does not exist: " + d.file("missing/sub")), std::string::npos) << e;
  EXPECT_EQ(error_of([&] { check_outputs({}, {"o.las"}); }), "");  // the current folder
}
