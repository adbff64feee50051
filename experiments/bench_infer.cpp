// terraseg-bench-infer: inference benchmarks and the post-processing ablation.
//
//   terraseg-bench-infer ablation  --checkpoint C [--threads T] FILE...
//       For every FILE (labelled LAS), runs terraseg-infer's job with the
//       post-processing steps off / each alone / cumulative / all, and prints
//       per-class F1 and weighted F1 of each variant (terraseg-eval's
//       definitions, data/metrics.hpp) summed over the files.
//   terraseg-bench-infer ground    --checkpoint C FILE...
//       Ground / non-ground total error (ISPRS: (wrong)/(all)) of our model G
//       (+ ground post-processing) side by side with PCL's progressive
//       morphological filter on the same points, plus type I / II errors.
//   terraseg-bench-infer speed     --checkpoint C [--threads T] FILE
//       End-to-end throughput (read -> write, points/s), the time split
//       between read+bucket / features+voxelize / model / post-processing /
//       write, and a plain streaming copy (read -> write, same file) as the
//       baseline in the same run. Peak RSS of this process (ru_maxrss).
//   terraseg-bench-infer init OUT_DIR --checkpoint unused
//       Writes a seeded, randomly initialised checkpoint with the default
//       architecture (same compute cost as a trained one), for speed and
//       memory runs before/without a trained model. Its labels mean nothing.
#include <sys/resource.h>

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/segmentation/progressive_morphological_filter.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <string>
#include <vector>

#include "data/cli/cli_util.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"
#include "data/label/metrics.hpp"
#include "data/tiles/voxel.hpp"
#include "infer/runner.hpp"
#include "model/hierarchy.hpp"

using namespace terraseg;
namespace fs = std::filesystem;
using clk = std::chrono::steady_clock;

namespace {

double since(clk::time_point t) { return std::chrono::duration<double>(clk::now() - t).count(); }

std::string tmp_dir() {
  std::string t = (fs::temp_directory_path() / "terraseg-bench-infer-XXXXXX").string();
  std::vector<char> b(t.begin(), t.end());
  b.push_back(0);
  if (!mkdtemp(b.data())) throw Error(t, "cannot create temp folder");
  return b.data();
}

// Truth class per point (default class map) and predicted class from the output codes.
void score(const std::string& truth_file, const std::string& pred_file, ConfusionMatrix& cm) {
  ClassMap map;
  auto lut = map.make_lut();
  auto rt = open_reader(truth_file), rp = open_reader(pred_file);
  PointCloud a, b;
  while (true) {
    size_t n = rt->read(a, 1 << 20), m = rp->read(b, 1 << 20);
    if (n != m) throw Error(pred_file, "point count differs from " + truth_file);
    if (n == 0) break;
    for (size_t i = 0; i < n; ++i) {
      const int c = b.classification[i];
      const int pred = c == map.out_ground ? kGround : c == map.out_building ? kBuilding : c == map.out_tree ? kTree : 3;
      cm.add(lut[a.classification[i]], pred);
    }
  }
}

struct Variant {
  std::string name;
  bool gc, crf, clean;
  double crf_scale = 1.0;  // multiplies the CRF kernel weights
  bool floating = true;
  int tta = 1;  // test-time augmentation (InferConfig::tta)
};

int ablation(const std::string& ckpt, int threads, const std::vector<std::string>& files) {
  Hierarchy model = Hierarchy::load(ckpt);
  const std::vector<Variant> vars = {{"none", false, false, false},
                                     {"ground_cc (small components only)", true, false, false, 1.0, false},
                                     {"ground_cc", true, false, false},
                                     {"crf", false, true, false},
                                     {"crf (weights x0.5)", false, true, false, 0.5},
                                     {"building_clean", false, false, true},
                                     {"ground_cc+crf", true, true, false},
                                     {"ground_cc+building_clean", true, false, true},
                                     {"all = ground_cc+crf+building_clean (default)", true, true, true},
                                     {"default + tta 4 (mirrors averaged)", true, true, true, 1.0, true, 4}};
  const std::string tmp = tmp_dir();
  std::printf("| variant | ground F1 | building F1 | tree F1 | weighted F1 | accuracy | seconds |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  for (const auto& v : vars) {
    ConfusionMatrix cm(kNumClasses);
    InferConfig cfg;
    cfg.threads = threads;
    cfg.post.ground_components.enabled = v.gc;
    cfg.post.crf.enabled = v.crf;
    cfg.post.building_clean.enabled = v.clean;
    cfg.post.ground_components.floating = v.floating;
    cfg.post.crf.w_appearance *= v.crf_scale;
    cfg.post.crf.w_smooth *= v.crf_scale;
    cfg.tta = v.tta;
    auto t0 = clk::now();
    bool any_rgb = false;
    for (const auto& f : files) {
      const std::string out = tmp + "/out.las";
      InferReport r = run_inference(f, out, model, cfg);
      any_rgb = any_rgb || r.used_rgb;
      score(f, out, cm);
    }
    Metrics m = compute_metrics(cm);
    auto f1 = [&](int c) { return m.per_class.size() > size_t(c) ? m.per_class[c].f1 : 0.0; };
    std::printf("| %s%s | %.4f | %.4f | %.4f | %.4f | %.4f | %.1f |\n", v.name.c_str(),
                (v.clean && !any_rgb) ? " (clean skipped: no RGB)" : "", f1(0), f1(1), f1(2), m.weighted.f1,
                m.accuracy, since(t0));
    std::fflush(stdout);
  }
  fs::remove_all(tmp);
  return 0;
}

int ground(const std::string& ckpt, const std::vector<std::string>& files) {
  Hierarchy model = Hierarchy::load(ckpt);
  const std::string tmp = tmp_dir();
  std::printf("| file | points | ours total err %% | ours type I %% | ours type II %% | PMF total err %% | PMF type I %% | PMF type II %% | ours s | PMF s |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& f : files) {
    PointCloud c = read_cloud(f);
    std::vector<uint8_t> truth(c.size());  // 1 = ground (code 2), 0 = object
    for (size_t i = 0; i < c.size(); ++i) truth[i] = c.classification[i] == 2;
    // Ours.
    auto t0 = clk::now();
    InferConfig cfg;
    cfg.post.crf.enabled = false;
    cfg.post.building_clean.enabled = false;
    run_inference(f, tmp + "/o.las", model, cfg);
    const double s_ours = since(t0);
    PointCloud o = read_cloud(tmp + "/o.las");
    std::vector<uint8_t> ours(c.size());
    for (size_t i = 0; i < c.size(); ++i) ours[i] = o.classification[i] == 2;
    // PCL progressive morphological filter (parameters of PCL's tutorial).
    t0 = clk::now();
    pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
    pc->resize(c.size());
    for (size_t i = 0; i < c.size(); ++i) (*pc)[i] = pcl::PointXYZ(c.xyz[i].x(), c.xyz[i].y(), c.xyz[i].z());
    pcl::ProgressiveMorphologicalFilter<pcl::PointXYZ> pmf;
    pmf.setInputCloud(pc);
    pmf.setMaxWindowSize(20);
    pmf.setSlope(1.0f);
    pmf.setInitialDistance(0.5f);
    pmf.setMaxDistance(3.0f);
    pcl::Indices g;
    pmf.extract(g);
    std::vector<uint8_t> pm(c.size(), 0);
    for (auto i : g) pm[i] = 1;
    const double s_pmf = since(t0);
    auto errs = [&](const std::vector<uint8_t>& p, double& tot, double& t1, double& t2) {
      size_t ng = 0, no = 0, e1 = 0, e2 = 0;
      for (size_t i = 0; i < c.size(); ++i) {
        if (truth[i]) {
          ++ng;
          e1 += !p[i];  // type I: ground rejected
        } else {
          ++no;
          e2 += p[i];  // type II: object accepted as ground
        }
      }
      tot = 100.0 * (e1 + e2) / c.size();
      t1 = ng ? 100.0 * e1 / ng : 0;
      t2 = no ? 100.0 * e2 / no : 0;
    };
    double a, b, d, e, h, k;
    errs(ours, a, b, d);
    errs(pm, e, h, k);
    std::printf("| %s | %zu | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f | %.2f |\n",
                fs::path(f).filename().c_str(), c.size(), a, b, d, e, h, k, s_ours, s_pmf);
    std::fflush(stdout);
  }
  fs::remove_all(tmp);
  return 0;
}

int speed(const std::string& ckpt, int threads, const std::string& file, const std::string& keep) {
  Hierarchy model = Hierarchy::load(ckpt);
  const std::string tmp = tmp_dir();
  // Baseline: plain streaming copy read -> write.
  auto t0 = clk::now();
  {
    auto r = open_reader(file);
    PointCloud c;
    std::unique_ptr<PointWriter> w;
    while (r->read(c, 1000000) > 0) {
      if (!w) w = open_writer(tmp + "/copy.las", c);
      w->write(c);
    }
    w->close();
  }
  const double s_copy = since(t0);
  InferConfig cfg;
  cfg.threads = threads;
  fs::remove(tmp + "/copy.las");
  const std::string out = keep.empty() ? tmp + "/out.las" : keep;
  InferReport rep = run_inference(file, out, model, cfg);
  struct rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  std::printf("points %llu\n", (unsigned long long)rep.points);
  std::printf("baseline streaming copy (read->write): %.2f s = %.0f pts/s\n", s_copy, rep.points / s_copy);
  std::printf("terraseg-infer job: %.2f s = %.0f pts/s (%.1fx the copy time)\n", rep.seconds_total,
              rep.points / rep.seconds_total, rep.seconds_total / s_copy);
  std::printf("%s\n", rep.summary().c_str());
  const double cpu = rep.seconds_voxelize + rep.seconds_model + rep.seconds_post;
  std::printf("split of tile cpu-seconds: features+voxelize %.0f%%, model %.0f%%, post %.0f%%\n",
              100 * rep.seconds_voxelize / cpu, 100 * rep.seconds_model / cpu, 100 * rep.seconds_post / cpu);
  std::printf("peak RSS of this process: %.0f MB\n", ru.ru_maxrss / 1024.0);
  fs::remove_all(tmp);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return cli::run("terraseg-bench-infer", [&]() -> int {
    CLI::App app{"inference benchmarks: ablation | ground | speed"};
    std::string mode, ckpt;
    int threads = 0;
    bool quiet = false;
    std::vector<std::string> files;
    app.add_option("mode", mode, "ablation, ground or speed")->required();
    app.add_option("files", files, "input files")->required();
    app.add_option("--checkpoint", ckpt, "checkpoint folder");
    app.add_option("--threads", threads, "threads (0 = all)");
    std::string keep;
    app.add_option("--output", keep, "speed: keep the segmented file here");
    app.add_flag("--quiet", quiet, "no progress");
    if (int rc = cli::parse(app, argc, argv); rc >= 0) return rc;
    log::set_quiet(quiet);
    if (mode != "init" && ckpt.empty()) throw Error("terraseg-bench-infer", "--checkpoint is required");
    if (mode == "ablation") return ablation(ckpt, threads, files);
    if (mode == "ground") return ground(ckpt, files);
    if (mode == "speed") return speed(ckpt, threads, files.front(), keep);
    if (mode == "init") {
      CheckpointMeta m;
      m.norm.names = voxel_feature_names();
      m.norm.mean.assign(m.norm.names.size(), 0.f);
      m.norm.std.assign(m.norm.names.size(), 1.f);
      m.command = "terraseg-bench-infer init (random weights, for speed runs only)";
      Hierarchy(m, 1).save(files.front());
      return 0;
    }
    throw Error("terraseg-bench-infer", "unknown mode " + mode);
  });
}
