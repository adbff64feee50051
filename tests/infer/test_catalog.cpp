// Catalog inference (infer/catalog_job.hpp) on a small synthetic scene cut
// into 4 LAS files, with a seeded random model: labels at the file borders
// equal those of the merged file, the shard split is deterministic and
// points-balanced, 2 shards + a merge give the bytes of 1 process, a shard
// killed with SIGKILL and re-run with --resume completes with the same bytes
// and its scratch is removed, mixed CRSs are refused.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <thread>

#include "data/core/error.hpp"
#include "data/io/io.hpp"
#include "infer/catalog_job.hpp"
#include "infer/manifest.hpp"
#include "infer/scratch.hpp"
#include "model/hierarchy.hpp"
#include "test_support.hpp"
#include "infer/tiny_model.hpp"

namespace fs = std::filesystem;
using namespace terraseg;

namespace {

const char* kWktL93 =
    "PROJCS[\"RGF93 / Lambert-93\",GEOGCS[\"RGF93\",DATUM[\"RGF93\",SPHEROID[\"GRS 1980\",6378137,298.257222101]],"
    "PRIMEM[\"Greenwich\",0],UNIT[\"degree\",0.0174532925199433]],PROJECTION[\"Lambert_Conformal_Conic_2SP\"],"
    "UNIT[\"metre\",1],AUTHORITY[\"EPSG\",\"2154\"]]";

// 60 x 44 m of sloped ground, two roofs and a tree blob; gps_time = point number.
PointCloud town(size_t n = 24000) {
  PointCloud c;
  c.origin = Eigen::Vector3d(771003.0, 6279011.0, 55.0);
  c.crs.wkt = kWktL93;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> U(0, 1);
  for (size_t i = 0; i < n; ++i) {
    const float x = 60 * U(rng), y = 44 * U(rng);
    float z = 0.03f * y + 0.04f * U(rng);
    if ((x > 8 && x < 22 && y > 6 && y < 20) || (x > 28 && x < 40 && y > 24 && y < 38)) z += 7;
    if (std::hypot(x - 50, y - 12) < 4) z += 2 + 5 * U(rng);
    c.xyz.push_back({x, y, z});
    c.gps_time.push_back(double(i));
    c.intensity.push_back(uint16_t(i % 4000));
    c.rgb.push_back({uint16_t(z > 3 ? 40000 : 12000), uint16_t(20000 + i % 7), uint16_t(30000)});
  }
  return c;
}


// The merged file and its 4 quarters (cut off the tile grid) in dir/cat.
struct Scene {
  std::string whole, cat_dir;
};
Scene write_scene(const test::TempDir& dir, size_t n = 24000) {
  Scene s{dir.file("whole.las"), dir.file("cat")};
  write_cloud(town(n), s.whole);
  const PointCloud w = read_cloud(s.whole);  // with its LAS header: the quarters keep scale/offset
  fs::create_directories(s.cat_dir);
  std::vector<size_t> q[4];
  for (size_t i = 0; i < w.size(); ++i) {
    const Eigen::Vector3d p = w.world(i);
    q[(p.x() >= 771003.0 + 27.3 ? 1 : 0) + (p.y() >= 6279011.0 + 19.1 ? 2 : 0)].push_back(i);
  }
  for (int k = 0; k < 4; ++k) write_cloud(w.subset(q[k]), s.cat_dir + "/q" + std::to_string(k) + ".las");
  return s;
}

std::string save_model(const test::TempDir& dir) {
  const std::string p = dir.file("ckpt");
  Hierarchy(test::tiny_meta(48), 7).save(p);
  return p;
}

InferConfig two_threads() {
  InferConfig cfg;
  cfg.threads = 2;
  return cfg;
}

std::string slurp(const std::string& p) {
  std::ifstream f(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// gps_time (the point number) -> classification and quantised probabilities
// (the random model's labels alone vary little), over several files.
std::map<double, std::vector<double>> labels_of(const std::vector<std::string>& files) {
  std::map<double, std::vector<double>> out;
  for (const auto& f : files) {
    const PointCloud c = read_cloud(f);
    for (size_t i = 0; i < c.size(); ++i) {
      std::vector<double> v{double(c.classification[i])};
      for (const auto& e : c.extra) v.push_back(e.values[i]);
      out[c.gps_time[i]] = v;
    }
  }
  return out;
}

std::vector<std::string> outputs(const std::string& dir) {
  std::vector<std::string> v;
  for (int k = 0; k < 4; ++k) v.push_back(dir + "/q" + std::to_string(k) + ".las");
  return v;
}

CatalogJob job_for(const Scene& s, const std::string& out, const std::string& ckpt, Shard sh = {}) {
  CatalogJob j;
  j.inputs = {s.cat_dir};
  j.output_dir = out;
  j.shard = sh;
  j.model_digest = checkpoint_digest(ckpt);
  return j;
}

}  // namespace

TEST(Catalog, BorderLabelsEqualTheMergedFile) {
  test::TempDir dir;
  const Scene s = write_scene(dir);
  const std::string ckpt = save_model(dir);
  const Hierarchy model = Hierarchy::load(ckpt);
  InferConfig cfg = two_threads();
  cfg.temp_dir = dir.path();
  cfg.probabilities = true;
  run_inference(s.whole, dir.file("whole_out.las"), model, cfg);
  const CatalogJobReport rep = run_catalog(job_for(s, dir.file("out"), ckpt), model, cfg);
  EXPECT_EQ(rep.done, 4u);
  EXPECT_GT(rep.context_read, 0u);
  const auto whole = labels_of({dir.file("whole_out.las")});
  const auto parts = labels_of(outputs(dir.file("out")));
  ASSERT_EQ(parts.size(), whole.size());
  size_t differ = 0;
  for (const auto& [t, c] : parts) differ += whole.at(t) != c;
  EXPECT_EQ(differ, 0u) << "of " << whole.size() << " points";
  // Without the neighbours' context the tiles at the borders see less: the
  // comparison above is able to fail.
  CatalogJob blind = job_for(s, dir.file("blind"), ckpt);
  blind.context = false;
  run_catalog(blind, model, cfg);
  size_t blind_differ = 0;
  for (const auto& [t, c] : labels_of(outputs(dir.file("blind")))) blind_differ += whole.at(t) != c;
  EXPECT_GT(blind_differ, 0u);
  EXPECT_EQ(whole.begin()->second.size(), 4u);  // label + 3 probabilities compared
}

TEST(Catalog, IndexFromHeadersAndMixedCrsIsAnError) {
  test::TempDir dir;
  const Scene s = write_scene(dir, 4000);
  const Catalog cat = build_catalog(expand_inputs({s.cat_dir + "/q*.las"}));
  ASSERT_EQ(cat.files.size(), 4u);
  EXPECT_EQ(cat.points(), 4000u);
  EXPECT_EQ(cat.crs.epsg, 2154);
  EXPECT_TRUE(cat.grid.valid);
  EXPECT_EQ(cat.files[0].name, "q0.las");
  PointCloud other = read_cloud(s.cat_dir + "/q3.las");
  other.crs = Crs{};
  other.las.vlrs.clear();  // the WKT record would be carried over
  other.crs.wkt = std::string(kWktL93).replace(std::string(kWktL93).find("2154"), 4, "2975");
  write_cloud(other, dir.file("q9.las"));
  try {
    build_catalog(expand_inputs({s.cat_dir, dir.file("q9.las")}));
    FAIL() << "mixed CRS accepted";
  } catch (const Error& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("mixed CRS"), std::string::npos) << m;
    EXPECT_NE(m.find("q9.las"), std::string::npos) << m;
    EXPECT_EQ(m.find('\n'), std::string::npos) << m;
  }
  EXPECT_THROW(expand_inputs({dir.file("nothing*.las")}), Error);
}

TEST(Catalog, ShardsAreDeterministicAndBalancedByPoints) {
  Catalog cat;
  const uint64_t sizes[] = {900, 100, 400, 400, 300, 250, 50, 700, 120};
  for (size_t i = 0; i < 9; ++i) {
    CatalogFile f;
    f.name = "f" + std::to_string(i);
    f.points = sizes[i];
    cat.files.push_back(f);
  }
  for (int n : {1, 2, 3, 4}) {
    const std::vector<int> a = assign_shards(cat, n), b = assign_shards(cat, n);
    EXPECT_EQ(a, b);
    std::vector<uint64_t> load(n, 0);
    for (size_t i = 0; i < a.size(); ++i) {
      ASSERT_GE(a[i], 0);
      ASSERT_LT(a[i], n);
      load[a[i]] += cat.files[i].points;
    }
    const auto [lo, hi] = std::minmax_element(load.begin(), load.end());
    EXPECT_LE(*hi - *lo, 900u) << n;  // at most the largest file apart
    if (n == 2) EXPECT_LE(*hi - *lo, 100u);  // 3220 points: 1610 / 1610 is reachable, greedy gets within 100
  }
  EXPECT_EQ(parse_shard("1/4").index, 1);
  EXPECT_EQ(parse_shard("1/4").count, 4);
  EXPECT_THROW(parse_shard("4/4"), Error);
  EXPECT_THROW(parse_shard("1-4"), Error);
  ::setenv("SLURM_ARRAY_TASK_ID", "6", 1);
  ::setenv("SLURM_ARRAY_TASK_COUNT", "4", 1);
  ::setenv("SLURM_ARRAY_TASK_MIN", "4", 1);
  EXPECT_EQ(shard_from_env().index, 2);
  EXPECT_EQ(shard_from_env().count, 4);
  ::unsetenv("SLURM_ARRAY_TASK_ID");
  ::unsetenv("SLURM_ARRAY_TASK_COUNT");
  ::unsetenv("SLURM_ARRAY_TASK_MIN");
  EXPECT_EQ(shard_from_env().count, 1);
}

TEST(Catalog, TwoShardsPlusMergeGiveTheBytesOfOneProcess) {
  test::TempDir dir;
  const Scene s = write_scene(dir, 12000);
  const std::string ckpt = save_model(dir);
  const Hierarchy model = Hierarchy::load(ckpt);
  const InferConfig cfg = two_threads();
  run_catalog(job_for(s, dir.file("one"), ckpt), model, cfg);
  run_catalog(job_for(s, dir.file("two"), ckpt, {0, 2}), model, cfg);
  MergeReport half = merge_manifests(find_manifests(dir.file("two")), false);
  EXPECT_FALSE(half.complete());  // shard 1 has not run yet
  EXPECT_FALSE(half.missing.empty());
  run_catalog(job_for(s, dir.file("two"), ckpt, {1, 2}), model, cfg);
  const MergeReport r = merge_manifests(find_manifests(dir.file("two")), true);
  EXPECT_TRUE(r.complete()) << r.missing.size() << " missing";
  EXPECT_EQ(r.merged.files.size(), 4u);
  for (const auto& f : outputs("")) EXPECT_EQ(slurp(dir.file("one") + f), slurp(dir.file("two") + f)) << f;
  // The merge command says the same, and reports a removed output.
  EXPECT_EQ(test::run_binary("terraseg-manifest", {"--output-dir", dir.file("two"), "--verify"}).exit_code, 0);
  fs::remove(dir.file("two") + "/q2.las");
  const test::RunResult bad = test::run_binary("terraseg-manifest", {"--output-dir", dir.file("two")});
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.out.find("broken q2.las"), std::string::npos) << bad.out;
}

TEST(Catalog, KilledShardResumesToTheSameBytesAndItsScratchIsRemoved) {
  test::TempDir dir;
  const Scene s = write_scene(dir, 24000);
  const std::string ckpt = save_model(dir);
  const std::string tmp = dir.file("scratch");
  fs::create_directories(tmp);
  const std::string bin = test::bin_dir() + "/terraseg-infer";
  auto args = [&](const std::string& out, bool resume) {
    std::vector<std::string> a = {bin, "--input", s.cat_dir, "--output-dir", out, "--checkpoint", ckpt,
                                  "--tmp-dir", tmp, "--quiet", "--set", "threads=1"};
    if (resume) a.push_back("--resume");
    return a;
  };
  auto spawn = [](const std::vector<std::string>& a) {
    const pid_t pid = ::fork();
    if (pid == 0) {
      std::vector<char*> v;
      for (const auto& x : a) v.push_back(const_cast<char*>(x.c_str()));
      v.push_back(nullptr);
      ::execv(v[0], v.data());
      ::_exit(127);
    }
    return pid;
  };
  ASSERT_EQ(test::run_binary("terraseg-infer", {"--input", s.cat_dir, "--output-dir", dir.file("ref"), "--checkpoint",
                                                ckpt, "--quiet"})
                .exit_code,
            0);
  const std::string out = dir.file("out"), manifest = manifest_path(out, 0, 1);
  const pid_t pid = spawn(args(out, false));
  size_t ok_at_kill = 0;
  for (int i = 0; i < 12000 && ok_at_kill == 0; ++i) {  // up to 60 s for the first output
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (fs::exists(manifest))
      for (const auto& e : read_manifest(manifest).files) ok_at_kill += e.status == "ok";
  }
  ::kill(pid, SIGKILL);
  int st = 0;
  ::waitpid(pid, &st, 0);
  ASSERT_TRUE(WIFSIGNALED(st)) << "the run ended before it was killed";
  ASSERT_GE(ok_at_kill, 1u);
  ASSERT_LT(ok_at_kill, 4u) << "all outputs done before the kill: nothing left to resume";
  size_t stale = 0;
  for (const auto& e : fs::directory_iterator(tmp)) stale += e.path().filename().string().rfind(".terraseg-infer-", 0) == 0;
  EXPECT_EQ(stale, 1u);  // the killed run's scratch
  const pid_t again = spawn(args(out, true));
  ::waitpid(again, &st, 0);
  ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  size_t resumed = 0;
  for (const auto& e : read_manifest(manifest).files) resumed += e.resumed;
  EXPECT_GE(resumed, ok_at_kill);
  for (const auto& f : outputs("")) EXPECT_EQ(slurp(dir.file("ref") + f), slurp(out + f)) << f;
  EXPECT_TRUE(fs::is_empty(tmp)) << "scratch of the killed run left behind";
}

TEST(Scratch, FoldersOfDeadRunsAreRemovedLiveOnesKept) {
  test::TempDir dir;
  const std::string dead = dir.file(".terraseg-infer-dead01");
  fs::create_directories(dead);
  std::ofstream(dead + "/owner.lock") << "";
  std::ofstream(dead + "/tile_0.bin") << "stale";
  const std::string other = dir.file("unrelated");
  fs::create_directories(other);
  {
    RunScratch live(dir.path());  // removes the dead one on creation
    EXPECT_FALSE(fs::exists(dead));
    EXPECT_TRUE(fs::exists(live.path() + "/owner.lock"));
    EXPECT_EQ(RunScratch::remove_stale(dir.path()), 0);  // its lock is held
    EXPECT_TRUE(fs::exists(live.path()));
  }
  EXPECT_TRUE(fs::exists(other));
  size_t left = 0;
  for (const auto& e : fs::directory_iterator(dir.path())) left += e.path().filename() != "unrelated";
  EXPECT_EQ(left, 0u);
  EXPECT_THROW(RunScratch(dir.file("no_such_folder")), Error);
}
