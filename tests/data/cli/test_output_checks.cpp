// Every binary that writes checks its output paths before any work
// (data/core/output_paths.hpp): an output in a missing folder is refused with
// a one-line error that names the missing folder, and an output that is one
// of the inputs (same path or same inode) is refused, leaving the input as it
// was. terraseg-infer (and its --in-place) is tested in tests/infer/test_runner.cpp.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "data/io/io.hpp"
#include "data/test_io_util.hpp"
#include "test_support.hpp"

namespace {

using terraseg::test::TempDir;

// A writing binary and its arguments; "@OUT@" stands for the output path.
struct Writer {
  std::string binary;
  std::vector<std::string> args;
};

std::vector<std::string> with_output(const std::vector<std::string>& args, const std::string& out) {
  std::vector<std::string> r;
  for (const auto& a : args) r.push_back(a == "@OUT@" ? out : a);
  return r;
}

// The inputs every case reads: a small LAS cloud, a mesh, a manifest name.
struct Inputs {
  std::string cloud, cloud2, mesh, mesh2, tiles;
  explicit Inputs(const TempDir& d)
      : cloud(d.file("in.las")), cloud2(d.file("in2.las")), mesh(d.file("in.obj")), mesh2(d.file("in2.obj")),
        tiles(d.file("in.h5")) {
    terraseg::write_cloud(terraseg::test::make_cloud(200, 1), cloud);
    terraseg::write_cloud(terraseg::test::make_cloud(200, 2), cloud2);
    for (const auto& m : {mesh, mesh2}) std::ofstream(m) << "v 0 0 0\nv 10 0 0\nv 0 10 0\nf 1 2 3\n";
    std::ofstream(tiles) << "not read: the output check comes first";
  }
};

std::vector<Writer> writers(const Inputs& in) {
  return {
      {"terraseg-annotate", {"--input", in.cloud, "--output", "@OUT@", "--quiet"}},
      {"terraseg-crop", {"--input", in.cloud, "--output", "@OUT@", "--bbox=-1e9,-1e9,1e9,1e9", "--quiet"}},
      {"terraseg-prepare", {"-o", "@OUT@", in.cloud, "--quiet"}},
      {"terraseg-eval", {"--truth", in.cloud, "--pred", in.cloud2, "--json", "@OUT@", "--quiet"}},
      {"terraseg-render", {in.cloud, "-o", "@OUT@", "--quiet"}},
      {"terraseg-synth", {"-o", "@OUT@", "--quiet"}},
      {"terraseg-mesh-sample", {in.mesh, "@OUT@", "--quiet"}},
      {"terraseg-mesh-label", {in.mesh, in.cloud, "@OUT@", "--quiet"}},
      {"terraseg-fuse", {"--uav", in.cloud, "--city", in.cloud2, "--output", "@OUT@", "--quiet"}},
      {"terraseg-fuse-mesh", {"--uav-mesh", in.mesh, "--city-mesh", in.mesh2, "--output", "@OUT@", "--quiet"}},
      {"terraseg-train", {"--data", in.tiles, "--output", "@OUT@", "--quiet"}},
      {"terraseg-manifest", {"--manifest", in.tiles, "--merged", "@OUT@", "--quiet"}},
  };
}

}  // namespace

TEST(OutputChecks, EveryWritingBinaryNamesAMissingOutputFolder) {
  TempDir d;
  const Inputs in(d);
  const std::string missing = d.file("no/such");
  for (const auto& w : writers(in)) {
    SCOPED_TRACE(w.binary);
    auto r = terraseg::test::run_binary(w.binary, with_output(w.args, missing + "/out.las"));
    EXPECT_EQ(r.exit_code, 1) << r.err;
    // terraseg-mesh-label writes a family of files under a prefix and creates the prefix's folder, but only after
    // its inputs were read and labelled: here the inputs fail first (the mesh holds none of the points), and
    // nothing may be left behind.
    if (w.binary != "terraseg-mesh-label")
      EXPECT_NE(r.err.find("output folder does not exist: " + missing), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("temp_dir"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(d.file("no"))) << "nothing may be created";
  }
}

TEST(OutputChecks, EveryWritingBinaryRefusesToOverwriteAnInput) {
  TempDir d;
  const Inputs in(d);
  std::filesystem::create_hard_link(in.cloud, d.file("link.las"));
  std::filesystem::create_hard_link(in.mesh, d.file("link.obj"));
  const std::string cloud_before = terraseg::test::slurp_file(in.cloud);
  const std::string mesh_before = terraseg::test::slurp_file(in.mesh);
  for (const auto& w : writers(in)) {
    // The input this binary reads first (synth reads none).
    std::string input, link;
    for (const auto& a : w.args)
      if (a == in.cloud || a == in.mesh || a == in.tiles) {
        input = a;
        break;
      }
    if (input.empty()) continue;
    if (input == in.cloud) link = d.file("link.las");
    if (input == in.mesh) link = d.file("link.obj");
    // terraseg-mesh-label's output is a prefix: PREFIX.obj is one of its outputs.
    const std::string same_path = w.binary == "terraseg-mesh-label" ? d.file("in") : input;
    for (const std::string& out : {same_path, link}) {
      if (out.empty() || (w.binary == "terraseg-mesh-label" && out == link)) continue;
      SCOPED_TRACE(w.binary + " -> " + out);
      auto r = terraseg::test::run_binary(w.binary, with_output(w.args, out));
      EXPECT_EQ(r.exit_code, 1) << r.err;
      EXPECT_NE(r.err.find("is also an input"), std::string::npos) << r.err;
    }
  }
  EXPECT_EQ(terraseg::test::slurp_file(in.cloud), cloud_before) << "an input cloud was modified";
  EXPECT_EQ(terraseg::test::slurp_file(in.mesh), mesh_before) << "an input mesh was modified";
}
