// terraseg-bench-prepare [--quick]: throughput of the voxelizer and of terraseg-prepare.
//
// Same run, same points, medians of 3 repetitions (wall clock; OpenMP uses all cores):
//   voxelize      voxelize_cloud (tiling, DTM anchor, all voxel features, labels, point->voxel index)
//   baseline-knn  per-point neighbourhood features (data/features.hpp, radius 1 m), what a
//                 per-point kNN/radius approach costs on the same points
//   baseline-hash occupancy-only voxel hash (std::unordered_map), a lower bound
//   prepare k=1 / k=6  prepare_tiles to HDF5 (read + voxelize + compress + write),
//                 points/s = input points * rotations / seconds
// Inputs: ../shared/data/real/montpellier/*.las when present, and a synthetic
// uav scene (terraseg-synth, seed 1) written to a temp LAS.
#include <omp.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>
#include <unordered_map>
#include <vector>

#include "data/geom/features.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"
#include "data/tiles/prepare.hpp"
#include "data/synth/synth.hpp"
#include "data/tiles/voxel.hpp"

using namespace terraseg;

namespace {
double g_cpu = 0;  // CPU seconds (all threads) of the median run of the last median_seconds call
double cpu_now() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
double median_seconds(int reps, const std::function<void()>& fn) {
  std::vector<std::pair<double, double>> t;
  for (int r = 0; r < reps; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    double c0 = cpu_now();
    fn();
    t.push_back({std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), cpu_now() - c0});
  }
  std::sort(t.begin(), t.end());
  g_cpu = t[t.size() / 2].second;
  return t[t.size() / 2].first;
}

size_t hash_voxelize(const PointCloud& c, double vs) {
  std::unordered_map<uint64_t, uint32_t> m;
  m.reserve(c.size());
  for (size_t i = 0; i < c.size(); ++i) {
    Eigen::Vector3d w = c.world(i);
    uint64_t k = (uint64_t(int64_t(std::floor(w.x() / vs)) & 0x1fffff) << 42) |
                 (uint64_t(int64_t(std::floor(w.y() / vs)) & 0x1fffff) << 21) |
                 uint64_t(int64_t(std::floor(w.z() / vs)) & 0x1fffff);
    m[k]++;
  }
  return m.size();
}

void bench_set(const std::string& name, const std::vector<std::string>& files, bool quick) {
  PointCloud cloud;
  for (const auto& f : files) {
    PointCloud c = read_cloud(f);
    if (cloud.empty()) cloud = c;
    else cloud.append(c);
  }
  const double n = double(cloud.size());
  const int reps = quick ? 1 : 3;
  VoxelConfig vc;
  ClassMap cm;
  size_t voxels = 0;
  double t_vox = median_seconds(reps, [&] {
    std::vector<PointVoxel> own;
    auto tiles = voxelize_cloud(cloud, vc, &cm, &own);
    voxels = 0;
    for (auto& t : tiles) voxels += t.num_voxels();
  });
  double c_vox = g_cpu;
  FeatureConfig fc;
  fc.radius = 1.0;
  double t_knn = median_seconds(reps, [&] { compute_features(cloud, fc); });
  double c_knn = g_cpu;
  size_t hv = 0;
  double t_hash = median_seconds(reps, [&] { hv = hash_voxelize(cloud, vc.voxel_size); });
  double c_hash = g_cpu;
  std::string tmp = (std::filesystem::temp_directory_path() / ("terraseg_bench_prepare_" + name + ".h5")).string();
  PrepareConfig p1;
  p1.rotations = 1;
  PrepareStats s1;
  double t_p1 = median_seconds(reps, [&] { s1 = prepare_tiles(files, tmp, p1); });
  double c_p1 = g_cpu;
  PrepareConfig p6;
  p6.rotations = 6;
  PrepareStats s6;
  double t_p6 = median_seconds(reps, [&] { s6 = prepare_tiles(files, tmp, p6); });
  double c_p6 = g_cpu;
  auto sz = std::filesystem::file_size(tmp);
  std::filesystem::remove(tmp);
  std::printf("\n## %s: %.0f points, %d threads, median of %d\n", name.c_str(), n, omp_get_max_threads(), reps);
  std::printf("| step | wall s | points/s (wall) | CPU s | points per CPU-s | wall vs voxelize |\n|---|---|---|---|---|---|\n");
  auto row = [&](const std::string& what, double w, double c, double pts, const std::string& ratio) {
    std::printf("| %s | %.3f | %.0f | %.3f | %.0f | %s |\n", what.c_str(), w, pts / w, c, pts / c, ratio.c_str());
  };
  char buf[64];
  row("voxelize (" + std::to_string(voxel_feature_names().size()) + " features + labels, " + std::to_string(voxels) + " voxels incl. halo)", t_vox, c_vox, n, "1.00");
  std::snprintf(buf, sizeof buf, "%.2fx", t_knn / t_vox);
  row("baseline-knn per-point features r=1 m", t_knn, c_knn, n, buf);
  std::snprintf(buf, sizeof buf, "%.2fx", t_hash / t_vox);
  row("baseline-hash occupancy only (" + std::to_string(hv) + " voxels)", t_hash, c_hash, n, buf);
  row("prepare k=1 -> HDF5 (" + std::to_string(s1.tiles) + " tiles)", t_p1, c_p1, n, "");
  std::snprintf(buf, sizeof buf, "%.1f MB", double(sz) / 1e6);
  row("prepare k=6 -> HDF5 (" + std::to_string(s6.tiles) + " tiles, " + buf + "), points x 6", t_p6, c_p6, 6 * n, "");
  std::printf("prepare_throughput_points_per_s %s %.0f (input points x 6 rotations / wall s)\n", name.c_str(),
              6 * n / t_p6);
  std::printf("backprojection_agreement %s %.4f\n", name.c_str(), s6.agreement());
}
}  // namespace

int main(int argc, char** argv) {
  bool quick = argc > 1 && std::string(argv[1]) == "--quick";
  log::set_quiet(true);
  try {
    std::string real = "../shared/data/real/montpellier";
    if (const char* e = std::getenv("TERRASEG_REAL_DATA")) real = std::string(e) + "/montpellier";
    if (std::filesystem::exists(real)) {
      std::vector<std::string> files;
      for (const auto& e : std::filesystem::directory_iterator(real))
        if (e.path().extension() == ".las") files.push_back(e.path().string());
      std::sort(files.begin(), files.end());
      bench_set("montpellier", files, quick);
    } else {
      std::printf("(real data not found at %s: montpellier skipped)\n", real.c_str());
    }
    SynthConfig sc;
    sc.style = "uav";
    sc.seed = 1;
    sc.size_m = quick ? 80 : 150;
    sc.density_uav = 40;
    std::string las = (std::filesystem::temp_directory_path() / "terraseg_bench_prepare_synth.las").string();
    synthesize_to_file(sc, las);
    bench_set("synth-uav", {las}, quick);
    std::filesystem::remove(las);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "terraseg-bench-prepare: %s\n", e.what());
    return 1;
  }
  return 0;
}
