// The checkpoint's git revision is the source tree's, fixed at build time: the
// folder the binary runs in does not matter.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cctype>
#include <filesystem>

#include "model/checkpoint.hpp"
#include "test_support.hpp"

TEST(CheckpointRevision, IsTheSourceTreesWhereverTheBinaryRuns) {
  const std::string here = terraseg::git_revision();
  if (!std::filesystem::exists(terraseg::test::source_dir() + "/.git")) {
    EXPECT_EQ(here, "unknown");
    return;
  }
  ASSERT_EQ(here.size(), 40u) << here;
  for (char c : here) EXPECT_TRUE(std::isxdigit(static_cast<unsigned char>(c))) << here;
  const std::string cwd = std::filesystem::current_path().string();
  ASSERT_EQ(::chdir("/"), 0);  // outside any git checkout
  const std::string elsewhere = terraseg::git_revision();
  ASSERT_EQ(::chdir(cwd.c_str()), 0);
  EXPECT_EQ(elsewhere, here);
}
