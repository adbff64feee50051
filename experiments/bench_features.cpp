// terraseg-bench-features [FILE.las] [--radius R] [--repeats N] [--threads T] | --ground
// Times the neighbourhood features of data/features.hpp against PCL's
// NormalEstimationOMP (same radius, same points, same threads, same run),
// and the three neighbour searches (PCL KdTreeFLANN, nanoflann, voxel hash)
// on radius queries (count + covariance). Prints medians and ratios.
// With --ground: instead, the PMF and CSF ground filters of
// data/ground_filter.hpp (default configs) against PCL's ProgressiveMorphologicalFilter (the PCL
// tutorial's parameters, cell 1 m) on isprs/samp11 and samp12: ISPRS type I /
// type II / total errors and seconds, same run.
// Default input: $TERRASEG_REAL_DATA (or ../shared/data/real, run from the
// repository root)/montpellier/77050_627755.las.
#include <omp.h>
#include <pcl/features/normal_3d_omp.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/progressive_morphological_filter.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <functional>
#include <string>
#include <vector>

#include "data/geom/features.hpp"
#include "data/label/ground_filter.hpp"
#include "data/io/io.hpp"
#include "data/geom/neighbors.hpp"

using namespace terraseg;

namespace {
double median_time(int repeats, const std::function<void()>& f) {
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    auto a = std::chrono::steady_clock::now();
    f();
    t.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count());
  }
  std::sort(t.begin(), t.end());
  return t[t.size() / 2];
}
int ground_bench(const std::string& dir) {
  std::printf("| sample | filter | type I (%%) | type II (%%) | total (%%) | seconds |\n|---|---|---|---|---|---|\n");
  for (const char* s : {"samp11", "samp12"}) {
    PointCloud c = read_cloud(dir + "/isprs/" + s + ".las");
    auto pts = metric_points(c);
    std::vector<uint8_t> truth(c.size());
    for (size_t i = 0; i < c.size(); ++i) truth[i] = c.classification[i] == 2;
    std::vector<uint8_t> ours;
    double t_ours = median_time(1, [&] { ours = csf_ground(pts, CsfConfig()); });
    pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
    pc->resize(pts.size());
    for (size_t i = 0; i < pts.size(); ++i) (*pc)[i] = pcl::PointXYZ(pts[i].x(), pts[i].y(), pts[i].z());
    std::vector<uint8_t> pmf(c.size(), 0);
    double t_pmf = median_time(1, [&] {
      pcl::ProgressiveMorphologicalFilter<pcl::PointXYZ> f;
      f.setInputCloud(pc);
      f.setMaxWindowSize(20);
      f.setSlope(1.0f);
      f.setInitialDistance(0.5f);
      f.setMaxDistance(3.0f);
      f.setCellSize(1.0f);
      pcl::Indices g;
      f.extract(g);
      for (auto i : g) pmf[size_t(i)] = 1;
    });
    std::vector<uint8_t> ours_pmf;
    double t_ours_pmf = median_time(1, [&] { ours_pmf = pmf_ground(pts, PmfConfig()); });
    GroundErrors a = ground_errors(truth, ours), b = ground_errors(truth, pmf), d = ground_errors(truth, ours_pmf);
    std::printf("| %s | terraseg PMF (default config) | %.2f | %.2f | %.2f | %.2f |\n", s, d.type1(), d.type2(),
                d.total(), t_ours_pmf);
    std::printf("| %s | terraseg CSF (default config) | %.2f | %.2f | %.2f | %.2f |\n", s, a.type1(), a.type2(),
                a.total(), t_ours);
    std::printf("| %s | PCL ProgressiveMorphologicalFilter (window 20, slope 1, dist 0.5-3 m, cell 1 m) | %.2f | "
                "%.2f | %.2f | %.2f |\n",
                s, b.type1(), b.type2(), b.total(), t_pmf);
  }
  return 0;
}
}  // namespace

int main(int argc, char** argv) {
  const char* env = std::getenv("TERRASEG_REAL_DATA");
  std::string path = std::string(env ? env : "../shared/data/real") + "/montpellier/77050_627755.las";
  double radius = 1.0;
  int repeats = 5, threads = omp_get_max_threads();
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--ground")) {
      try {
        return ground_bench(env ? env : "../shared/data/real");
      } catch (const std::exception& e) {
        std::fprintf(stderr, "terraseg-bench-features: %s\n", e.what());
        return 1;
      }
    }
    if (!std::strcmp(argv[i], "--radius") && i + 1 < argc) radius = std::atof(argv[++i]);
    else if (!std::strcmp(argv[i], "--repeats") && i + 1 < argc) repeats = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--threads") && i + 1 < argc) threads = std::atoi(argv[++i]);
    else path = argv[i];
  }
  PointCloud cloud;
  try {
    cloud = read_cloud(path);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "terraseg-bench-features: %s\n", e.what());
    return 1;
  }
  std::vector<Eigen::Vector3f> pts = metric_points(cloud);
  const float r = float(radius);
  std::printf("terraseg-bench-features: %s, %zu points, radius %.2f m, %d threads, median of %d runs\n", path.c_str(),
              pts.size(), radius, threads, repeats);

  pcl::PointCloud<pcl::PointXYZ>::Ptr pc(new pcl::PointCloud<pcl::PointXYZ>);
  pc->resize(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) (*pc)[i] = pcl::PointXYZ(pts[i].x(), pts[i].y(), pts[i].z());

  // 1. Full features (ours) vs PCL NormalEstimationOMP.
  FeatureConfig cfg;
  cfg.radius = radius;
  cfg.threads = threads;
  Features f;
  std::printf("\n| method | median s | speed-up vs PCL NormalEstimationOMP (PCL time / this time) |\n|---|---|---|\n");
  pcl::PointCloud<pcl::Normal> normals;
  double t_pcl = median_time(repeats, [&] {
    pcl::NormalEstimationOMP<pcl::PointXYZ, pcl::Normal> ne(threads);
    pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
    ne.setInputCloud(pc);
    ne.setSearchMethod(tree);
    ne.setRadiusSearch(radius);
    ne.compute(normals);
  });
  std::printf("| PCL NormalEstimationOMP (KdTree, normals + curvature, tree build included) | %.4f | 1.00 |\n", t_pcl);
  for (const char* b : {"voxel_hash", "kdtree"}) {
    cfg.search = b;
    double t = median_time(repeats, [&] { f = compute_features(pts, cfg); });
    std::printf("| terraseg compute_features (%s; eigenvalues, e3, verticality, roughness, counts; index build "
                "included) | %.4f | %.2f |\n",
                b, t, t_pcl / t);
  }
  // Agreement of the normals (same neighbourhood definition up to <= vs <).
  size_t agree = 0, both = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    const auto& n = normals[i];
    if (!std::isfinite(n.normal_z) || !f.valid[i]) continue;
    ++both;
    float dot = std::abs(n.normal_x * f.normal[i].x() + n.normal_y * f.normal[i].y() + n.normal_z * f.normal[i].z());
    agree += dot > 0.99f;
  }
  std::printf("\nnormals agreeing with PCL (|cos| > 0.99): %zu of %zu (%.2f %%)\n", agree, both,
              both ? 100.0 * agree / both : 0.0);

  // 2. Search backends: per-point covariance over radius neighbourhoods.
  std::printf("\n| search backend (radius queries + covariance, %d threads) | median s | speed-up vs PCL KdTreeFLANN |\n"
              "|---|---|---|\n",
              threads);
  std::vector<double> sink(pts.size());
  double t_flann = median_time(repeats, [&] {
    pcl::KdTreeFLANN<pcl::PointXYZ> kd;
    kd.setInputCloud(pc);
#pragma omp parallel num_threads(threads)
    {
      std::vector<int> idx;
      std::vector<float> d2;
#pragma omp for schedule(dynamic, 256)
      for (long long i = 0; i < (long long)pts.size(); ++i) {
        kd.radiusSearch((*pc)[i], radius, idx, d2);
        Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
        for (int j : idx) {
          Eigen::Vector3d d = (pts[j] - pts[i]).cast<double>();
          c += d * d.transpose();
        }
        sink[i] = c.trace();
      }
    }
  });
  std::printf("| PCL KdTreeFLANN | %.4f | 1.00 |\n", t_flann);
  for (int v = 0; v < 4; ++v) {
    const SearchBackend b = v == 0 ? SearchBackend::kdtree : SearchBackend::voxel_hash;
    const float cell = v == 1 ? r : v == 2 ? r / 2 : r / 3;
    double t = median_time(repeats, [&] {
      NeighborSearch ns(pts, false, b, cell);
#pragma omp parallel for schedule(dynamic, 256) num_threads(threads)
      for (long long i = 0; i < (long long)pts.size(); ++i) {
        Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
        ns.for_each_in_radius(pts[i], r, [&](uint32_t, float, const Eigen::Vector3f& p) {
          Eigen::Vector3d d = (p - pts[i]).cast<double>();
          c += d * d.transpose();
        });
        sink[i] = c.trace();
      }
    });
    const char* names[4] = {"nanoflann KD-tree", "voxel hash, cell = r", "voxel hash, cell = r/2", "voxel hash, cell = r/3"};
    std::printf("| %s | %.4f | %.2f |\n", names[v], t, t_flann / t);
  }
  // 3. Neighbour counts at 3 m (the annotation's density step).
  std::printf("\n| neighbour counts within 3 m | median s |\n|---|---|\n");
  for (auto b : {SearchBackend::kdtree, SearchBackend::voxel_hash}) {
    double t = median_time(repeats, [&] {
      NeighborSearch ns(pts, false, b, 3.f);
      auto c = neighbor_counts(ns, pts, 3.f, threads);
      sink[0] = c[0];
    });
    std::printf("| %s | %.4f |\n", to_string(b), t);
  }
  return 0;
}
