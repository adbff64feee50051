// Every shipped configs/*.yaml is its binary's --help-config, byte for byte
// (configs/classes.yaml, the class map, is checked in test_eval.cpp; configs/annotate-mesh.yaml,
// a partial annotate config, in test_annotate.cpp), and
// --help-config works without the binary's required arguments.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>

#include "test_support.hpp"

namespace {

// configs/<file> -> the binary whose --help-config it is.
const std::map<std::string, std::string> kShipped = {
    {"annotate.yaml", "terraseg-annotate"},       {"crop.yaml", "terraseg-crop"},
    {"fuse.yaml", "terraseg-fuse"},               {"fuse-mesh.yaml", "terraseg-fuse-mesh"},
    {"infer.yaml", "terraseg-infer"},             {"mesh-label.yaml", "terraseg-mesh-label"},
    {"mesh-sample.yaml", "terraseg-mesh-sample"}, {"mesh.yaml", "terraseg-mesh-sample"},
    {"prepare.yaml", "terraseg-prepare"},         {"render.yaml", "terraseg-render"},
    {"synth.yaml", "terraseg-synth"},             {"train.yaml", "terraseg-train"},
};

std::string slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

}  // namespace

TEST(Configs, EveryShippedYamlIsItsBinarysHelpConfig) {
  for (const auto& [file, bin] : kShipped) {
    SCOPED_TRACE(file);
    const std::string path = terraseg::test::source_dir() + "/configs/" + file;
    ASSERT_TRUE(std::filesystem::exists(path));
    auto r = terraseg::test::run_binary(bin, {"--help-config"});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.out, slurp(path)) << "regenerate configs/" << file << " with " << bin << " --help-config";
  }
}

TEST(Configs, NoShippedYamlIsLeftUntested) {
  std::set<std::string> untested;
  for (const auto& e : std::filesystem::directory_iterator(terraseg::test::source_dir() + "/configs")) {
    const std::string name = e.path().filename().string();
    if (e.path().extension() == ".yaml" && name != "classes.yaml" && name != "mesh-sum.yaml" &&
        name != "annotate-mesh.yaml" && !kShipped.count(name))
      untested.insert(name);
  }
  EXPECT_TRUE(untested.empty()) << "add to kShipped: " << *untested.begin();
}

// configs/mesh-sum.yaml is a partial mesh config (SUM face labels onto ASPRS codes), not a
// --help-config dump: it must load and validate as the mesh options every mesh binary takes.
TEST(Configs, MeshSumMapLoadsAsMeshOptions) {
  const std::string f = terraseg::test::source_dir() + "/configs/mesh-sum.yaml";
  auto r = terraseg::test::run_binary("terraseg-mesh-sample", {"--mesh-config", f, "--help-config"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("source: \"property\""), std::string::npos) << r.out;
}
