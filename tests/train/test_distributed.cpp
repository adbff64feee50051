// Data-parallel training on loopback: terraseg-train started as 2 ranks
// (RANK / WORLD_SIZE / MASTER_ADDR / MASTER_PORT, children of this test) at
// batch 3 gives the loss curve of 1 process at batch 6.
//  - Without BatchNorm and dropout (group norm, dropout 0) the two are the same
//    computation up to float summation order.
//  - With the default BatchNorm and dropout they differ by exactly one thing:
//    batch statistics and dropout draws are per slice of 3 tiles. One process at
//    batch 6 with micro_batches 2 (two slices of 3) reproduces that exactly.
//  - A run started on 2 ranks and resumed on 1 continues the same curve.
// The determinism this needs: one seed, one shuffled order of the global
// minibatches, augmentation seeded per tile, dropout seeded per slice index.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

#include "data/core/error.hpp"
#include "data/core/subprocess.hpp"
#include "data/tiles/tiles_h5.hpp"
#include "synth_tiles.hpp"
#include "test_support.hpp"

extern char** environ;
using namespace terraseg;

namespace {

// A TCP port nobody listens on right now (bound to port 0, then released).
int free_port() {
  int s = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof(a);
  if (s < 0 || bind(s, reinterpret_cast<sockaddr*>(&a), sizeof(a)) != 0 ||
      getsockname(s, reinterpret_cast<sockaddr*>(&a), &len) != 0)
    return -1;
  const int port = ntohs(a.sin_port);
  close(s);
  return port;
}

// Starts terraseg-train with extra environment entries; returns its pid.
pid_t spawn_train(const std::vector<std::string>& args, const std::vector<std::string>& env_extra,
                  const std::string& log) {
  std::vector<std::string> env_s;
  for (char** e = environ; *e; ++e) {
    std::string kv = *e;
    bool ours = false;
    for (const char* k : {"RANK=", "WORLD_SIZE=", "MASTER_ADDR=", "MASTER_PORT=", "SLURM_PROCID=", "SLURM_NTASKS="})
      ours = ours || kv.rfind(k, 0) == 0;
    if (!ours) env_s.push_back(kv);
  }
  env_s.insert(env_s.end(), env_extra.begin(), env_extra.end());
  try {
    return pid_t(terraseg::start_process(test::bin_dir() + "/terraseg-train", args, log, &env_s));
  } catch (const terraseg::Error&) {
    return -1;
  }
}

// Waits for all pids (exit codes, in order); kills the remaining ones by pid after `limit_s`.
std::vector<int> wait_all(const std::vector<pid_t>& pids, double limit_s = 120) {
  std::vector<int> rc(pids.size(), -1);
  std::vector<bool> done(pids.size(), false);
  const auto t0 = std::chrono::steady_clock::now();
  size_t left = pids.size();
  while (left > 0) {
    for (size_t i = 0; i < pids.size(); ++i) {
      if (done[i]) continue;
      int st = 0;
      if (waitpid(pids[i], &st, WNOHANG) == pids[i]) {
        done[i] = true, --left;
        rc[i] = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      }
    }
    if (left > 0 && std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > limit_s) {
      for (size_t i = 0; i < pids.size(); ++i)
        if (!done[i]) {
          kill(pids[i], SIGKILL);
          waitpid(pids[i], nullptr, 0);
        }
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return rc;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// Column "loss" of RUN/log.csv.
std::vector<double> loss_curve(const std::string& run) {
  std::ifstream f(run + "/log.csv");
  std::vector<double> out;
  std::string line;
  std::getline(f, line);
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::string cell;
    for (int c = 0; c < 3 && std::getline(ss, cell, ','); ++c) {
    }
    out.push_back(std::stod(cell));
  }
  return out;
}

class Distributed : public ::testing::Test {
 protected:
  void SetUp() override {
    TileStoreMeta meta;
    meta.voxel = test::tiny_voxel_config();
    TileStoreWriter w(tmp.file("train.h5"), meta);
    for (const auto& t : test::synth_tiles(10, 5)) w.write(t);  // 10 = 6 + 4: a partial last minibatch
    w.close();
  }
  std::vector<std::string> args(const std::string& run, int batch, const std::vector<std::string>& extra) const {
    std::vector<std::string> a{"--data", tmp.file("train.h5"), "--output", tmp.file(run), "--set", "epochs=3",
                               "--set", "threads=1", "--set", "lr_schedule=constant", "--set",
                               "batch_size=" + std::to_string(batch), "--set", "prefetch_workers=1"};
    for (const char* n : {"ground_net", "split_net"})
      for (const char* kv : {"base_channels=4", "depth=2", "point_channels=4", "head_channels=8"})
        a.insert(a.end(), {"--set", std::string(n) + "." + kv});
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  }
  // One process; returns its loss curve.
  std::vector<double> single(const std::string& run, int batch, const std::vector<std::string>& extra,
                             bool resume = false) {
    auto a = args(run, batch, extra);
    if (resume) a.push_back("--resume");
    std::vector<int> rc = wait_all({spawn_train(a, {}, tmp.file(run + ".log"))});
    EXPECT_EQ(rc[0], 0) << slurp(tmp.file(run + ".log"));
    return loss_curve(tmp.file(run));
  }
  // Two ranks on loopback; returns rank 0's loss curve.
  std::vector<double> two_ranks(const std::string& run, int batch, const std::vector<std::string>& extra) {
    const int port = free_port();
    EXPECT_GT(port, 0);
    std::vector<pid_t> pids;
    for (int r = 0; r < 2; ++r)
      pids.push_back(spawn_train(args(run, batch, extra),
                                 {"RANK=" + std::to_string(r), "WORLD_SIZE=2", "MASTER_ADDR=127.0.0.1",
                                  "MASTER_PORT=" + std::to_string(port)},
                                 tmp.file(run + ".rank" + std::to_string(r) + ".log")));
    std::vector<int> rc = wait_all(pids);
    for (int r = 0; r < 2; ++r)
      EXPECT_EQ(rc[size_t(r)], 0) << "rank " << r << ": "
                                  << slurp(tmp.file(run + ".rank" + std::to_string(r) + ".log"));
    return loss_curve(tmp.file(run));
  }
  test::TempDir tmp;
};

void expect_same_curve(const std::vector<double>& a, const std::vector<double>& b, double tol) {
  ASSERT_EQ(a.size(), 3u);
  ASSERT_EQ(b.size(), a.size());
  for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(a[i], b[i], tol) << "epoch " << i + 1;
}

const std::vector<std::string> kNoBatchNorm = {"--set", "ground_net.norm=group", "--set", "split_net.norm=group",
                                               "--set", "ground_net.dropout=0",  "--set", "split_net.dropout=0"};

}  // namespace

TEST_F(Distributed, TwoRanksAtBatch3MatchOneProcessAtBatch6) {
  auto one = single("one", 6, kNoBatchNorm);
  auto two = two_ranks("two", 3, kNoBatchNorm);
  expect_same_curve(one, two, 1e-4);
  EXPECT_LT(one.back(), one.front());  // it trains
  // Rank 0 alone wrote the run folder; the other rank logged nothing.
  EXPECT_TRUE(std::ifstream(tmp.file("two/last/trainer_state.yaml")).good());
  EXPECT_EQ(slurp(tmp.file("two.rank1.log")), "");
}

TEST_F(Distributed, WithBatchNormAndDropoutTheDifferenceIsTheSlices) {
  // Default networks: BatchNorm statistics and dropout per slice of 3 tiles.
  auto one_sliced = single("sliced", 6, {"--set", "micro_batches=2"});
  auto two = two_ranks("two", 3, {});
  expect_same_curve(one_sliced, two, 1e-4);
  auto one_whole = single("whole", 6, {});
  double diff = 0;
  for (size_t i = 0; i < one_whole.size() && i < two.size(); ++i) diff = std::max(diff, std::abs(one_whole[i] - two[i]));
  EXPECT_GT(diff, 1e-4) << "statistics over 6 tiles should differ from statistics over 3";
}

TEST_F(Distributed, ResumeOnAnotherWorldSizeContinuesTheCurve) {
  auto one = single("one", 6, kNoBatchNorm);
  // Epoch 1 on 2 ranks at batch 3, epochs 2-3 resumed on 1 process at batch 6.
  std::vector<std::string> first = kNoBatchNorm;
  first.insert(first.end(), {"--set", "stop_after=1"});
  auto part = two_ranks("mixed", 3, first);
  ASSERT_EQ(part.size(), 1u);
  auto resumed = single("mixed", 6, kNoBatchNorm, /*resume=*/true);
  expect_same_curve(one, resumed, 1e-4);
}

TEST(DistributedSetup, BadEnvironmentIsAOneLineError) {
  test::TempDir tmp;
  auto r = test::run_binary("terraseg-train", {"--data", tmp.file("x.h5"), "--output", tmp.file("run")});
  EXPECT_NE(r.exit_code, 0);
  std::vector<int> rc = wait_all({spawn_train({"--data", tmp.file("x.h5"), "--output", tmp.file("run")},
                                              {"RANK=2", "WORLD_SIZE=2"}, tmp.file("log"))});
  EXPECT_NE(rc[0], 0);
  EXPECT_NE(slurp(tmp.file("log")).find("outside world size"), std::string::npos) << slurp(tmp.file("log"));
}
