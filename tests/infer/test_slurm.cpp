// Catalog inference on a real single-node Slurm cluster started here
// (experiments/slurm/local_cluster.sh: munged + slurmctld + slurmd under a
// temporary folder, non-default ports): a 4-task job array
// (experiments/slurm/infer_array.sh) over a catalog of 4 files cut from a
// real tile gives, byte for byte, the outputs of one process, and no daemon
// of the cluster is left afterwards. Skipped (with the reason) without the
// Slurm / munge binaries, without root, or without the real data.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "data/io/io.hpp"
#include "infer/manifest.hpp"
#include "model/hierarchy.hpp"
#include "test_support.hpp"
#include "infer/tiny_model.hpp"

namespace fs = std::filesystem;
using namespace terraseg;

namespace {
bool on_path(const std::string& b) {
  return std::system(("command -v " + b + " >/dev/null 2>&1").c_str()) == 0;
}

std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// Processes whose command line mentions `needle` (the cluster's folder).
int processes_mentioning(const std::string& needle) {
  int n = 0;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string pid = e.path().filename().string();
    if (pid.find_first_not_of("0123456789") != std::string::npos || pid == std::to_string(::getpid())) continue;
    std::string cmd = slurp(e.path().string() + "/cmdline");
    for (char& c : cmd) c = c == '\0' ? ' ' : c;
    n += cmd.find(needle) != std::string::npos;
  }
  return n;
}

}  // namespace

TEST(Slurm, JobArrayOverACatalogGivesTheBytesOfOneProcess) {
  for (const char* b : {"munged", "slurmctld", "slurmd", "sbatch", "sinfo", "scancel"})
    if (!on_path(b)) GTEST_SKIP() << b << " not found: install slurm-wlm and munge (scripts/setup.sh)";
  if (::geteuid() != 0) GTEST_SKIP() << "the single-node Slurm cluster needs root";
  TERRASEG_REQUIRE_REAL_DATA();
  const std::string src = test::real_file("montpellier/77050_627755.las");
  if (!fs::exists(src)) GTEST_SKIP() << src << " not found";
  test::TempDir dir;
  // 4 files: the quarters of the real tile (cut off the tile grid), with its LAS header.
  const PointCloud w = read_cloud(src);
  Eigen::Vector3d lo, hi;
  w.bounds(lo, hi);
  const Eigen::Vector3d mid = 0.5 * (lo + hi) + Eigen::Vector3d(1.3, -2.1, 0);
  std::vector<size_t> q[4];
  for (size_t i = 0; i < w.size(); ++i) {
    const Eigen::Vector3d p = w.world(i);
    q[(p.x() >= mid.x() ? 1 : 0) + (p.y() >= mid.y() ? 2 : 0)].push_back(i);
  }
  const std::string cat = dir.file("cat");
  fs::create_directories(cat);
  for (int k = 0; k < 4; ++k) write_cloud(w.subset(q[k]), cat + "/q" + std::to_string(k) + ".las");
  const std::string ckpt = dir.file("ckpt");
  Hierarchy(test::tiny_meta(), 3).save(ckpt);
  const std::string ref = dir.file("ref"), out = dir.file("out"), work = dir.file("cluster");
  ASSERT_EQ(test::run_binary("terraseg-infer", {"--input", cat, "--output-dir", ref, "--checkpoint", ckpt, "--quiet"})
                .exit_code,
            0);
  fs::create_directories(dir.file("tmp"));
  const std::string cmd = "TMPDIR=" + dir.file("tmp") + " TERRASEG_BIN=" + test::bin_dir() + " " +
                          test::source_dir() + "/experiments/slurm/local_cluster.sh " + work +
                          " sbatch --wait --array=0-3 --cpus-per-task=1 --output=" + work + "/log/task-%a.out " + test::source_dir() +
                          "/experiments/slurm/infer_array.sh " + cat + " " + out + " --checkpoint " + ckpt + " 2>&1";
  FILE* p = ::popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string log;
  char buf[512];
  while (std::fgets(buf, sizeof buf, p)) log += buf;
  const int rc = ::pclose(p);
  for (int k = 0; k < 4; ++k) log += slurp(work + "/log/task-" + std::to_string(k) + ".out");
  EXPECT_EQ(rc, 0) << log;
  EXPECT_EQ(processes_mentioning(work), 0) << "daemons of the test cluster are still running";
  EXPECT_EQ(find_manifests(out).size(), 4u) << log;
  for (int k = 0; k < 4; ++k) {
    const std::string f = "/q" + std::to_string(k) + ".las";
    ASSERT_TRUE(fs::exists(out + f)) << f << "\n" << log;
    EXPECT_EQ(slurp(ref + f), slurp(out + f)) << f;
  }
  EXPECT_EQ(test::run_binary("terraseg-manifest", {"--output-dir", out, "--verify"}).exit_code, 0);
  EXPECT_TRUE(fs::is_empty(dir.file("tmp"))) << "scratch left behind";
}
