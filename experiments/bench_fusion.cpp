// terraseg-bench-fusion: benchmark generator and evaluation for terraseg-fuse.
//
//   terraseg-bench-fusion generate --uav-source F... [--city-source F...] --out DIR [options]
//     cuts a UAV-sized crop of the UAV source, adds noise, a bowl distortion of
//     known amplitude and a known rigid offset (yaw about the crop centre +
//     translation); makes the city version (sparser, noisier) of the city source
//     (default: the UAV source); writes DIR/uav.las, DIR/city.las, DIR/truth.las
//     (the crop with its noise, before distortion and offset: same order as uav.las)
//     and DIR/truth.json.
//   terraseg-bench-fusion evaluate --truth T.las --corrected U.las
//     RMSE (3D, xy, z), median and p95 of the point errors.
//   terraseg-bench-fusion pcl-baseline --uav U --city C --truth T [--report R.json]
//     PCL's point-to-point ICP alone on the same pair (downsampled, same distance
//     schedule as step 1 of terraseg-fuse), then the same error and seam-gap figures.
//   terraseg-bench-fusion run --uav-source ... --out DIR [generate options] [--fuse BIN] [--set k=v]...
//     generate, terraseg-fuse (rigid pipeline as published: field disabled; then
//     with the non-rigid step), the PCL baseline; prints one table.
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "data/cli/cli_util.hpp"
#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/io/io.hpp"
#include "data/label/metrics.hpp"
#include "fusion/ground_border.hpp"
#include "fusion/icp.hpp"
#include "fusion/pipeline.hpp"
#include "fusion/report.hpp"
#include "data/core/subprocess.hpp"
#include "fusion/ground_model.hpp"

using namespace terraseg;
using namespace terraseg::fusion;

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

struct GenOptions {
  std::vector<std::string> uav_source, city_source;
  std::string out;
  std::vector<double> crop_center;             // world x, y; default: centre of the UAV source
  std::vector<double> crop_size{70, 50};       // metres
  std::vector<double> offset{5, 5, 1};         // metres
  double yaw_deg = 3.0;
  double bowl = 1.0;                           // metres at the crop corners (dz = bowl * (r / R)^2)
  double uav_noise = 0.02;                     // metres, per axis
  double city_density = 1.0;                   // points per m2 (0 = keep the source density)
  double city_noise = 0.05;                    // metres, per axis
  size_t uav_points = 0, city_points = 0;      // 0 = as cut; else resample (jittered copies) to this count
  uint64_t seed = 1;
};

PointCloud read_many(const std::vector<std::string>& files) {
  PointCloud all;
  for (size_t i = 0; i < files.size(); ++i) {
    PointCloud c = read_cloud(files[i], ReadOptions{true});
    if (i == 0)
      all = std::move(c);
    else
      all.append(c);
  }
  return all;
}

// Resamples to n points: keeps all then adds jittered copies (or a seeded subsample).
PointCloud resample(const PointCloud& c, size_t n, double jitter, std::mt19937_64& rng) {
  std::vector<size_t> idx;
  if (n <= c.size()) {
    std::vector<size_t> all(c.size());
    for (size_t i = 0; i < all.size(); ++i) all[i] = i;
    std::shuffle(all.begin(), all.end(), rng);
    all.resize(n);
    std::sort(all.begin(), all.end());
    return c.subset(all);
  }
  for (size_t i = 0; i < n; ++i) idx.push_back(i % c.size());
  PointCloud r = c.subset(idx);
  std::normal_distribution<double> g(0, jitter);
  for (size_t i = c.size(); i < n; ++i)
    r.xyz[i] += Eigen::Vector3f(float(g(rng)), float(g(rng)), float(0.3 * g(rng)));
  return r;
}

void write_truth_json(const std::string& path, const GenOptions& o, const Eigen::Vector2d& c, double R,
                      const Eigen::Matrix4d& T, size_t nu, size_t nc) {
  Json rigid = Json::array();
  for (int i = 0; i < 4; ++i) rigid.push_back({T(i, 0), T(i, 1), T(i, 2), T(i, 3)});
  Json doc{{"crop_center", {c.x(), c.y()}},
           {"crop_size", o.crop_size},
           {"bowl_amplitude", o.bowl},
           {"bowl_radius", R},
           {"bowl", "dz = amplitude * (distance to crop centre / radius)^2, applied before the rigid offset"},
           {"yaw_deg", o.yaw_deg},
           {"offset", o.offset},
           {"rigid_world", rigid},
           {"uav_noise", o.uav_noise},
           {"city_noise", o.city_noise},
           {"city_density", o.city_density},
           {"uav_points", nu},
           {"city_points", nc},
           {"seed", o.seed}};
  write_json_file(path, doc);
}

// A benchmark pair: the distorted, offset UAV crop, the city and the truth.
struct Case {
  PointCloud uav, city, truth;
  Eigen::Vector2d centre{0, 0};
  double radius = 0;
  Eigen::Matrix4d rigid = Eigen::Matrix4d::Identity();
};

// Cuts, noises, distorts and offsets a UAV crop of `src`; thins and noises `city_src` (empty: src).
Case make_case(const PointCloud& src, const PointCloud* city_src, const GenOptions& o) {
  std::mt19937_64 rng(o.seed);
  Case k;
  Eigen::Vector3d lo, hi;
  src.bounds(lo, hi);
  Eigen::Vector2d c = o.crop_center.size() == 2 ? Eigen::Vector2d(o.crop_center[0], o.crop_center[1])
                                                 : Eigen::Vector2d(0.5 * (lo.x() + hi.x()), 0.5 * (lo.y() + hi.y()));
  const double hx = 0.5 * o.crop_size[0], hy = 0.5 * o.crop_size[1];
  std::vector<size_t> in;
  for (size_t i = 0; i < src.size(); ++i) {
    Eigen::Vector3d p = src.world(i);
    if (std::abs(p.x() - c.x()) <= hx && std::abs(p.y() - c.y()) <= hy) in.push_back(i);
  }
  if (in.size() < 100) throw Error("generate", "the crop holds only " + std::to_string(in.size()) + " points");
  PointCloud uav = src.subset(in);
  if (o.uav_points) uav = resample(uav, o.uav_points, 0.05, rng);
  // Noise (the truth keeps it: it is the sensor's, the registration cannot remove it).
  std::normal_distribution<double> gu(0, o.uav_noise);
  for (auto& p : uav.xyz) p += Eigen::Vector3f(float(gu(rng)), float(gu(rng)), float(gu(rng)));
  k.truth = uav;
  k.truth.las.valid = false;
  // Bowl then rigid: yaw about the crop centre, translation.
  const double R = std::sqrt(hx * hx + hy * hy);
  const double a = o.yaw_deg * M_PI / 180.0;
  Eigen::Matrix3d Rz = Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Vector3d off(o.offset[0], o.offset[1], o.offset[2]);
  Eigen::Vector3d cc(c.x(), c.y(), 0);
  for (size_t i = 0; i < uav.size(); ++i) {
    Eigen::Vector3d p = uav.world(i);
    double d = (p.head<2>() - c).norm() / R;
    p.z() += o.bowl * d * d;
    p = Rz * (p - cc) + cc + off;
    uav.xyz[i] = (p - uav.origin).cast<float>();
  }
  uav.las.valid = false;
  k.rigid.block<3, 3>(0, 0) = Rz;
  k.rigid.block<3, 1>(0, 3) = cc + off - Rz * cc;
  k.centre = c;
  k.radius = R;

  // City: the city source thinned to the density and noised.
  PointCloud city = city_src ? *city_src : src;
  if (o.city_density > 0) {
    Eigen::Vector3d clo, chi;
    city.bounds(clo, chi);
    double area = (chi.x() - clo.x()) * (chi.y() - clo.y());
    size_t n = size_t(std::round(o.city_density * area));
    if (n < city.size()) city = resample(city, n, 0.0, rng);
  }
  if (o.city_points) city = resample(city, o.city_points, 0.10, rng);
  std::normal_distribution<double> gc(0, o.city_noise);
  if (o.city_noise > 0)
    for (auto& p : city.xyz) p += Eigen::Vector3f(float(gc(rng)), float(gc(rng)), float(gc(rng)));
  city.las.valid = false;
  k.uav = std::move(uav);
  k.city = std::move(city);
  return k;
}

void generate(const GenOptions& o) {
  if (o.uav_source.empty()) throw Error("generate", "--uav-source is required");
  if (o.out.empty()) throw Error("generate", "--out is required");
  auto t0 = Clock::now();
  PointCloud src = read_many(o.uav_source);
  PointCloud city_src;
  if (!o.city_source.empty()) city_src = read_many(o.city_source);
  Case k = make_case(src, o.city_source.empty() ? nullptr : &city_src, o);
  write_cloud(k.uav, o.out + "/uav.las");
  write_cloud(k.city, o.out + "/city.las");
  write_cloud(k.truth, o.out + "/truth.las");
  write_truth_json(o.out + "/truth.json", o, k.centre, k.radius, k.rigid, k.uav.size(), k.city.size());
  std::fprintf(stderr, "generated %zu UAV, %zu city points in %s (%.2f s)\n", k.uav.size(), k.city.size(), o.out.c_str(),
               since(t0));
}

struct Errors {
  size_t n = 0;
  double rmse = 0, rmse_xy = 0, rmse_z = 0, median = 0, p95 = 0;
};

Errors point_errors(const PointCloud& truth, const PointCloud& corrected) {
  if (truth.size() != corrected.size())
    throw Error("evaluate", "truth has " + std::to_string(truth.size()) + " points, corrected " +
                                std::to_string(corrected.size()));
  Errors e;
  e.n = truth.size();
  std::vector<double> d(truth.size());
  double s = 0, sxy = 0, sz = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    Eigen::Vector3d v = corrected.world(i) - truth.world(i);
    s += v.squaredNorm();
    sxy += v.head<2>().squaredNorm();
    sz += v.z() * v.z();
    d[i] = v.norm();
  }
  e.rmse = std::sqrt(s / e.n);
  e.rmse_xy = std::sqrt(sxy / e.n);
  e.rmse_z = std::sqrt(sz / e.n);
  std::sort(d.begin(), d.end());
  e.median = d[d.size() / 2];
  e.p95 = d[size_t(0.95 * double(d.size() - 1))];
  return e;
}

// Seam gap of a cloud (already in the city frame) against the city ground, as terraseg-fuse measures it.
SeamGapStats seam_of(const PointCloud& uav, const PointCloud& city, const FuseConfig& cfg) {
  Eigen::Vector3d o = city.origin;
  std::vector<Eigen::Vector3d> ug, cg, all;
  for (size_t i = 0; i < uav.size(); ++i) {
    Eigen::Vector3d p = uav.world(i) - o;
    all.push_back(p);
    if (uav.has_classification() && uav.classification[i] == 2) ug.push_back(p);
  }
  for (size_t i = 0; i < city.size(); ++i)
    if (city.has_classification() && city.classification[i] == 2) cg.push_back(city.world(i) - o);
  GroundSurface s(cg, cfg.border.neighbours, 0);
  double cell = resolve_cell(cfg.border, s);
  s.set_max_radius(cfg.border.max_radius > 0 ? cfg.border.max_radius : 3 * cell);
  Footprint fp = Footprint::from_points3(voxel_downsample(all, 1.0));
  return seam_gap(ground_differences(voxel_downsample(ug, cfg.ground_voxel), s, fp, cell), cfg.border.band_width);
}

struct Baseline {
  Errors err;
  SeamGapStats seam;
  double seconds = 0;
  Eigen::Matrix4d T;
};

Baseline pcl_baseline(const std::string& uav_path, const std::string& city_path, const std::string& truth_path) {
  FuseConfig cfg;
  PointCloud uav = read_cloud(uav_path, ReadOptions{true});
  PointCloud city = read_cloud(city_path, ReadOptions{true});
  PointCloud truth = read_cloud(truth_path, ReadOptions{true});
  auto t0 = Clock::now();
  Eigen::Vector3d o = city.origin;
  std::vector<Eigen::Vector3d> U(uav.size()), C(city.size());
  for (size_t i = 0; i < uav.size(); ++i) U[i] = uav.world(i) - o;
  for (size_t i = 0; i < city.size(); ++i) C[i] = city.world(i) - o;
  IcpTarget tgt(voxel_downsample(C, cfg.voxel));
  IcpConfig ic = cfg.icp_full;
  ic.variant = "pcl_point_to_point";
  IcpResult r = icp(voxel_downsample(U, cfg.voxel), tgt, Eigen::Matrix4d::Identity(), ic, "PCL ICP baseline");
  Baseline b;
  b.seconds = since(t0);
  b.T = r.transform;
  PointCloud moved = uav;
  moved.origin = o;
  for (size_t i = 0; i < U.size(); ++i)
    moved.xyz[i] = (r.transform.block<3, 3>(0, 0) * U[i] + r.transform.block<3, 1>(0, 3)).cast<float>();
  b.err = point_errors(truth, moved);
  b.seam = seam_of(moved, city, cfg);
  return b;
}

// Each stage's name and seam-gap figures from a terraseg-fuse report.
std::vector<std::pair<std::string, std::string>> stage_lines(const std::string& report) {
  std::ifstream is(report);
  Json doc = Json::parse(is, nullptr, false);
  if (doc.is_discarded() || !doc.contains("stages")) throw Error(report, "not a terraseg-fuse report");
  std::vector<std::pair<std::string, std::string>> out;
  for (const auto& st : doc["stages"]) out.emplace_back(st["name"].get<std::string>(), st["seam_gap"].dump());
  return out;
}

void print_errors(const char* label, const Errors& e, const SeamGapStats& s, double secs) {
  std::printf("%-28s rmse %.4f (xy %.4f z %.4f) median %.4f p95 %.4f | seam mean %.4f median %.4f p95 %.4f max %.4f (%zu cells) | %.2f s\n",
              label, e.rmse, e.rmse_xy, e.rmse_z, e.median, e.p95, s.mean, s.median, s.p95, s.max, s.cells, secs);
}

// --- robustness sweep ---------------------------------------------------------
// One source of the sweep: real files cut into UAV crops and thinned into cities.
struct SweepSource {
  std::string name;
  std::vector<std::string> files;  // relative to the data folder
};

const std::vector<SweepSource>& sweep_sources() {
  static const std::vector<SweepSource> s = {
      {"montpellier",
       {"montpellier/77050_627755.las", "montpellier/77050_627760.las", "montpellier/77055_627755.las",
        "montpellier/77055_627760.las", "montpellier/77060_627755.las", "montpellier/77060_627760.las"}},
      {"montpellier_dense/mnx_bridge", {"montpellier_dense/mnx_bridge.las"}},
      {"delft", {"delft/ahn3_delft_2.las"}},
      {"stbarth", {"stbarth/stbarth_100m.las"}},
      {"lidarprod", {"rgb/lidarprod_870000_6618000.las"}},
      {"sparse", {"sparse/semis_2021_0382_6565.las"}},
  };
  return s;
}

struct SweepCase {
  int id = 0;
  std::string source;
  GenOptions gen;
  double source_density = 0;
  // results
  std::string verdict = "error", error, reasons;
  Errors err;
  double seam_p95 = 0, floor_p95 = 0, seconds = 0;
  Quality quality;
  double global_ambiguity = 0;
  std::vector<double> stage_xy;  // xy RMSE (m) of the rigid pose after global, ICP 1, ICP 2, the last step
  // --ground-model: F1 of the model's ground against the files' ground class (-1: not run), its seconds
  double ground_f1_uav = -1, ground_f1_city = -1, seconds_model = 0;
};

// F1 of a ground mask against the cloud's own ground class (2).
double ground_f1(const GroundMask& mask, const PointCloud& c) {
  ConfusionMatrix cm(2, {"other", "ground"});
  for (size_t i = 0; i < mask.size(); ++i)
    cm.add(c.has_classification() && c.classification[i] == 2 ? 1 : 0, mask[i] ? 1 : 0);
  return compute_metrics(cm).per_class[1].f1;
}

// xy RMSE of the UAV moved by the rigid world transform T against the truth (every 7th point).
double rigid_xy_rmse(const PointCloud& uav, const PointCloud& truth, const Eigen::Matrix4d& T) {
  double s = 0;
  size_t n = 0;
  for (size_t i = 0; i < uav.size(); i += 7, ++n) {
    const Eigen::Vector3d p = T.block<3, 3>(0, 0) * uav.world(i) + T.block<3, 1>(0, 3);
    s += (p - truth.world(i)).head<2>().squaredNorm();
  }
  return n ? std::sqrt(s / double(n)) : 0;
}

// Random case within the capture range: offsets <= 30 m horizontally and 10 m vertically,
// yaw <= 15 deg, bowl <= 1.5 m, city density 0.3-4 pts/m2 (log-uniform, at most the source's), crops 60-150 m.
GenOptions random_case(const PointCloud& src, double density, std::mt19937_64& rng, uint64_t seed) {
  std::uniform_real_distribution<double> u(0, 1);
  Eigen::Vector3d lo, hi;
  src.bounds(lo, hi);
  GenOptions g;
  g.seed = seed;
  for (int k = 0; k < 2; ++k) {
    const double ext = hi[k] - lo[k];
    const double smax = std::min(150.0, ext - 2.0), smin = std::min(60.0, smax);
    g.crop_size[size_t(k)] = smin + u(rng) * (smax - smin);
  }
  g.crop_center = {lo.x() + 0.5 * g.crop_size[0] + 1 + u(rng) * (hi.x() - lo.x() - g.crop_size[0] - 2),
                   lo.y() + 0.5 * g.crop_size[1] + 1 + u(rng) * (hi.y() - lo.y() - g.crop_size[1] - 2)};
  const double r = 30.0 * u(rng), a = 2 * M_PI * u(rng);
  g.offset = {r * std::cos(a), r * std::sin(a), -10.0 + 20.0 * u(rng)};
  g.yaw_deg = -15.0 + 30.0 * u(rng);
  g.bowl = (u(rng) < 0.5 ? -1.0 : 1.0) * 1.5 * u(rng);
  const double dmax = std::min(4.0, density);
  g.city_density = dmax <= 0.3 ? 0.0 : std::exp(std::log(0.3) + u(rng) * (std::log(dmax) - std::log(0.3)));
  return g;
}

// segmenter: the model's ground of both inputs (ground.source model), else the files' classes.
// SWEEP_DEBUG: where the corrected UAV's z error sits, in one pass: mean per crop corner (within
// 15 m of it), RMSE within 5 m of the crop edge and inside, RMSE per class of the truth (ground,
// water, decks, roofs). hx, hy: half the crop's sides about `centre`.
void print_z_error_by_place(const PointCloud& uc, const PointCloud& truth, const Eigen::Vector2d& centre, double hx,
                            double hy) {
  std::map<int, std::pair<double, size_t>> by_class;
  double edge_ss = 0, inside_ss = 0, corner_sum[4] = {0, 0, 0, 0};
  size_t edge_n = 0, inside_n = 0, corner_n[4] = {0, 0, 0, 0};
  for (size_t i = 0; i < uc.size(); ++i) {
    const Eigen::Vector3d t = truth.world(i);
    const double dz = uc.world(i).z() - t.z();
    if (truth.has_classification()) {
      auto& a = by_class[truth.classification[i]];
      a.first += dz * dz;
      ++a.second;
    }
    const double dx = t.x() - centre.x(), dy = t.y() - centre.y();
    const bool edge = std::min(hx - std::abs(dx), hy - std::abs(dy)) < 5.0;
    (edge ? edge_ss : inside_ss) += dz * dz;
    ++(edge ? edge_n : inside_n);
    if (hx - std::abs(dx) <= 15 && hy - std::abs(dy) <= 15) {
      const int q = (dx > 0) + 2 * (dy > 0);
      corner_sum[q] += dz;
      ++corner_n[q];
    }
  }
  auto mean = [](double sum, size_t n) { return sum / double(std::max<size_t>(1, n)); };
  std::fprintf(stderr, "debug: corner mean z error %.4f %.4f %.4f %.4f m\n", mean(corner_sum[0], corner_n[0]),
               mean(corner_sum[1], corner_n[1]), mean(corner_sum[2], corner_n[2]), mean(corner_sum[3], corner_n[3]));
  std::fprintf(stderr, "debug: z rmse within 5 m of the crop edge %.4f m (%zu points), inside %.4f m\n",
               std::sqrt(mean(edge_ss, edge_n)), edge_n, std::sqrt(mean(inside_ss, inside_n)));
  for (const auto& [cls, a] : by_class)
    std::fprintf(stderr, "debug: class %3d: %7zu points, z rmse %.4f m\n", cls, a.second, std::sqrt(a.first / double(a.second)));
}

void run_case(SweepCase& c, const PointCloud& src, const FuseConfig& cfg, const GroundModel& segmenter) {
  Case k = make_case(src, nullptr, c.gen);
  c.floor_p95 = seam_of(k.truth, k.city, cfg).p95;
  auto t0 = Clock::now();
  try {
    FuseConfig use = cfg;
    ModelGround mg;
    if (segmenter) {
      mg.uav = segmenter(k.uav, "case " + std::to_string(c.id) + " uav");
      mg.city = segmenter(k.city, "case " + std::to_string(c.id) + " city");
      c.ground_f1_uav = ground_f1(mg.uav, k.uav);
      c.ground_f1_city = ground_f1(mg.city, k.city);
      c.seconds_model = since(t0);
      use.ground.source = "model";
      t0 = Clock::now();
    }
    FusionResult r = fuse(k.uav, k.city, use, "case " + std::to_string(c.id) + " uav", "city", mg);
    c.seconds = since(t0);
    PointCloud uc = corrected_uav(k.uav, r);
    c.err = point_errors(k.truth, uc);
    c.seam_p95 = seam_of(uc, k.city, cfg).p95;
    c.verdict = r.quality.verdict;
    c.quality = r.quality;
    for (const char* st : {"after_global", "after_icp_full", "after_icp_crop"})
      for (const auto& rec : r.stages)
        if (rec.name == st) c.stage_xy.push_back(rigid_xy_rmse(k.uav, k.truth, rec.total_world));
    c.stage_xy.push_back(c.err.rmse_xy);
    for (const auto& s : r.quality.reasons) c.reasons += (c.reasons.empty() ? "" : "; ") + s;
    if (std::getenv("SWEEP_DEBUG")) {
      // Residual error split: mean xy offset, yaw about the centroid, z mean.
      Eigen::Vector3d m = Eigen::Vector3d::Zero(), ct = Eigen::Vector3d::Zero();
      for (size_t i = 0; i < uc.size(); ++i) {
        m += uc.world(i) - k.truth.world(i);
        ct += k.truth.world(i);
      }
      m /= double(uc.size());
      ct /= double(uc.size());
      double num = 0, den = 0;
      for (size_t i = 0; i < uc.size(); ++i) {
        Eigen::Vector2d a = (k.truth.world(i) - ct).head<2>(), d = (uc.world(i) - k.truth.world(i)).head<2>() - m.head<2>();
        num += a.x() * d.y() - a.y() * d.x();
        den += a.squaredNorm();
      }
      std::fprintf(stderr, "debug: mean error %.3f %.3f %.3f m, yaw error %.4f deg\n", m.x(), m.y(), m.z(),
                   num / den * 180 / M_PI);
      print_z_error_by_place(uc, k.truth, k.centre, 0.5 * c.gen.crop_size[0], 0.5 * c.gen.crop_size[1]);
      for (const auto& rec : r.stages)
        std::fprintf(stderr, "debug: stage %-15s its %3d conv %d fit %.3f rmse %.3f %.3f s %s\n", rec.name.c_str(),
                     rec.icp.iterations, int(rec.icp.converged), rec.icp.fitness, rec.icp.rmse, rec.seconds, rec.note.c_str());
      std::fprintf(stderr, "debug: overlap gap median %.3f p95 %.3f cells %zu; field rms %.3f obs %zu outliers %zu\n",
                   r.stages.back().overlap.median, r.stages.back().overlap.p95, r.stages.back().overlap.cells,
                   r.field_stats.rms_residual, r.field_stats.observations, r.field_stats.outliers);
    }
  } catch (const Error& e) {
    c.seconds = since(t0);
    c.verdict = "error";
    c.error = e.what();
  }
}

double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[size_t(q * double(v.size() - 1))];
}

void print_sweep(const std::vector<SweepCase>& cases, double rmse_ok, double seam_ratio_ok) {
  std::printf("%3s %-28s %-13s %5s %6s %6s %6s %6s %6s | %7s %6s %6s %6s %6s %5s %7s %6s %6s %6s %5s %-23s %-8s %s\n", "id", "source",
              "crop (m)", "dens", "dx", "dy", "dz", "yaw", "bowl", "rmse", "xy", "z", "seam95", "floor", "ratio", "overlap", "resid",
              "xy_c", "ambig", "s", "xy: global/icp1/icp2/end", "verdict", "reasons / error");
  std::vector<double> rmse_all, rmse_succ, ratio_all, secs;
  size_t success = 0, ok_bad = 0, n_ok = 0, n_suspect = 0, n_failed = 0, n_error = 0, fail_flagged = 0, fail_total = 0;
  for (const auto& c : cases) {
    const double ratio = c.floor_p95 > 0 ? c.seam_p95 / c.floor_p95 : 0;
    const bool ran = c.verdict != "error";
    const bool succ = ran && c.err.rmse <= rmse_ok && ratio <= seam_ratio_ok;
    char crop[32];
    std::snprintf(crop, sizeof crop, "%.0fx%.0f", c.gen.crop_size[0], c.gen.crop_size[1]);
    std::string stages;
    for (double x : c.stage_xy) {
      char b[16];
      std::snprintf(b, sizeof b, "%s%.3f", stages.empty() ? "" : "/", x);
      stages += b;
    }
    std::printf("%3d %-28s %-13s %5.2f %6.1f %6.1f %6.1f %6.1f %6.2f | %7.4f %6.3f %6.3f %6.3f %6.3f %5.2f %7.3f %6.3f %6.3f %6.3f %5.2f %-23s %-8s %s\n",
                c.id, c.source.c_str(), crop, c.gen.city_density > 0 ? c.gen.city_density : c.source_density,
                c.gen.offset[0], c.gen.offset[1], c.gen.offset[2], c.gen.yaw_deg, c.gen.bowl, ran ? c.err.rmse : NAN,
                ran ? c.err.rmse_xy : NAN, ran ? c.err.rmse_z : NAN,
                ran ? c.seam_p95 : NAN, c.floor_p95, ran ? ratio : NAN, c.quality.overlap_ratio, c.quality.residual_median,
                c.quality.xy_constraint, c.quality.ambiguity, c.seconds, stages.c_str(), c.verdict.c_str(),
                ran ? c.reasons.c_str() : c.error.c_str());
    secs.push_back(c.seconds);
    if (ran) {
      rmse_all.push_back(c.err.rmse);
      ratio_all.push_back(ratio);
    }
    success += succ;
    if (succ) rmse_succ.push_back(c.err.rmse);
    n_ok += c.verdict == "ok";
    n_suspect += c.verdict == "suspect";
    n_failed += c.verdict == "failed";
    n_error += c.verdict == "error";
    ok_bad += c.verdict == "ok" && c.err.rmse > 0.10;
    if (!succ) {
      ++fail_total;
      fail_flagged += c.verdict != "ok";
    }
  }
  double mean_succ = 0;
  for (double x : rmse_succ) mean_succ += x;
  mean_succ = rmse_succ.empty() ? 0 : mean_succ / double(rmse_succ.size());
  std::printf("\ncases %zu; success (RMSE <= %.3f m and seam p95 <= %.2f x floor) %zu = %.1f%%\n", cases.size(), rmse_ok,
              seam_ratio_ok, success, 100.0 * double(success) / double(cases.size()));
  std::printf("RMSE (m): median %.4f p90 %.4f max %.4f; mean of the successes %.4f\n", quantile(rmse_all, 0.5),
              quantile(rmse_all, 0.9), quantile(rmse_all, 1.0), mean_succ);
  std::printf("seam p95 / floor: median %.3f p90 %.3f max %.3f\n", quantile(ratio_all, 0.5), quantile(ratio_all, 0.9),
              quantile(ratio_all, 1.0));
  std::printf("verdicts: ok %zu, suspect %zu, failed %zu, error (exited with a message) %zu; ok with RMSE > 0.10 m: %zu; "
              "unsuccessful cases flagged (not ok): %zu of %zu\n",
              n_ok, n_suspect, n_failed, n_error, ok_bad, fail_flagged, fail_total);
  std::printf("registration seconds (fuse()): median %.2f p90 %.2f max %.2f\n", quantile(secs, 0.5), quantile(secs, 0.9),
              quantile(secs, 1.0));
  std::vector<double> f1u, f1c, secm;
  for (const auto& c : cases)
    if (c.ground_f1_uav >= 0) {
      f1u.push_back(c.ground_f1_uav);
      f1c.push_back(c.ground_f1_city);
      secm.push_back(c.seconds_model);
    }
  if (!f1u.empty())
    std::printf("ground from the model (F1 against the files' class 2): UAV median %.3f min %.3f; city median %.3f min %.3f; "
                "model seconds per case median %.2f\n",
                quantile(f1u, 0.5), quantile(f1u, 0.0), quantile(f1c, 0.5), quantile(f1c, 0.0), quantile(secm, 0.5));
}

void sweep(const std::string& data, int n, uint64_t seed, const FuseConfig& cfg, int only, const GroundModel& segmenter) {
  std::mt19937_64 rng(seed);
  const auto& sources = sweep_sources();
  std::vector<SweepCase> cases;
  for (size_t si = 0; si < sources.size(); ++si) {
    PointCloud src;
    for (size_t i = 0; i < sources[si].files.size(); ++i) {
      PointCloud c = read_cloud(data + "/" + sources[si].files[i], ReadOptions{true});
      if (i == 0)
        src = std::move(c);
      else
        src.append(c);
    }
    Eigen::Vector3d lo, hi;
    src.bounds(lo, hi);
    const double density = double(src.size()) / ((hi.x() - lo.x()) * (hi.y() - lo.y()));
    // Cases are dealt to the sources in turn.
    for (int id = int(si); id < n; id += int(sources.size())) {
      SweepCase c;
      c.id = id;
      c.source = sources[si].name;
      c.source_density = density;
      c.gen = random_case(src, density, rng, seed * 1000 + uint64_t(id));
      if (only >= 0 && id != only) continue;
      run_case(c, src, cfg, segmenter);
      std::fprintf(stderr, "case %d (%s): %s rmse %.4f seam %.3f floor %.3f %.2f s\n", id, c.source.c_str(),
                   c.verdict.c_str(), c.err.rmse, c.seam_p95, c.floor_p95, c.seconds);
      cases.push_back(c);
    }
  }
  std::sort(cases.begin(), cases.end(), [](const SweepCase& a, const SweepCase& b) { return a.id < b.id; });
  print_sweep(cases, 0.03, 1.2);
}

int sh(const std::string& cmd) {
  std::fprintf(stderr, "+ %s\n", cmd.c_str());
  return std::system(cmd.c_str());
}
}  // namespace

int main(int argc, char** argv) {
  return cli::run("terraseg-bench-fusion", [&]() -> int {
    CLI::App app("terraseg-bench-fusion: fusion benchmark generator / evaluation");
    app.require_subcommand(1);
    GenOptions g;
    auto add_gen = [&](CLI::App* a) {
      a->add_option("--uav-source", g.uav_source, "real cloud(s) the UAV crop is cut from")->required();
      a->add_option("--city-source", g.city_source, "real cloud(s) for the city (default: the UAV source)");
      a->add_option("--out", g.out, "output folder")->required();
      a->add_option("--crop-center", g.crop_center, "crop centre x y (world)")->expected(2);
      a->add_option("--crop-size", g.crop_size, "crop size x y in metres")->expected(2);
      a->add_option("--offset", g.offset, "rigid offset dx dy dz in metres")->expected(3);
      a->add_option("--yaw", g.yaw_deg, "rigid yaw in degrees about the crop centre");
      a->add_option("--bowl", g.bowl, "bowl amplitude in metres (at the crop corners)");
      a->add_option("--uav-noise", g.uav_noise, "UAV noise sigma per axis (m)");
      a->add_option("--city-density", g.city_density, "city density in pts/m2 (0 = keep)");
      a->add_option("--city-noise", g.city_noise, "city noise sigma per axis (m)");
      a->add_option("--uav-points", g.uav_points, "resample the UAV crop to this many points (0 = as cut)");
      a->add_option("--city-points", g.city_points, "resample the city to this many points (0 = as thinned)");
      a->add_option("--seed", g.seed, "random seed");
    };
    CLI::App* gen = app.add_subcommand("generate", "write a benchmark pair with ground truth");
    add_gen(gen);
    CLI::App* run = app.add_subcommand("run", "generate, fuse (rigid and non-rigid), PCL baseline, table");
    add_gen(run);
    std::string fuse_bin = std::string(argv[0]).substr(0, std::string(argv[0]).rfind('/') + 1) + "terraseg-fuse";
    std::vector<std::string> sets;
    std::string config;
    run->add_option("--fuse", fuse_bin, "terraseg-fuse binary");
    run->add_option("--set", sets, "key=value passed to terraseg-fuse");
    run->add_option("--config", config, "config passed to terraseg-fuse");
    std::string truth, corrected, uav, city;
    CLI::App* ev = app.add_subcommand("evaluate", "error of a corrected UAV cloud against the truth");
    ev->add_option("--truth", truth)->required();
    ev->add_option("--corrected", corrected)->required();
    CLI::App* pb = app.add_subcommand("pcl-baseline", "PCL ICP alone on a pair");
    pb->add_option("--uav", uav)->required();
    pb->add_option("--city", city)->required();
    pb->add_option("--truth", truth)->required();
    std::string data = "../shared/data/real";
    int n_cases = 36;
    uint64_t sweep_seed = 1;
    std::vector<std::string> sweep_sets;
    int only = -1;
    CLI::App* sw = app.add_subcommand("sweep", "robustness sweep: random cases from several real files, fused in memory");
    sw->add_option("--data", data, "folder of the shared real data");
    sw->add_option("--cases", n_cases, "number of cases (dealt to the sources in turn)");
    sw->add_option("--seed", sweep_seed, "seed of the case draw");
    sw->add_option("--only", only, "run only this case id (the draw is the same)");
    sw->add_option("--set", sweep_sets, "key=value of the fusion config (as terraseg-fuse --set)");
    std::string ground_model;
    sw->add_option("--ground-model", ground_model,
                   "checkpoint: both inputs' ground from its model G (ground.source model) instead of the files' classes");
    int rc = cli::parse(app, argc, argv);
    if (rc >= 0) return rc;
    if (sw->parsed()) {
      FuseConfig cfg;
      for (const auto& kv : sweep_sets) config::apply(cfg, config::override_node(kv), "--set " + kv);
      config::validate(cfg, "sweep --set");
      log::set_quiet(true);
      GroundModel segmenter;  // none: the files' classes
      if (!ground_model.empty()) segmenter = infer_ground_model(sibling_binary("terraseg-infer"), ground_model);
      sweep(data, n_cases, sweep_seed, cfg, only, segmenter);
    } else if (gen->parsed()) {
      generate(g);
    } else if (ev->parsed()) {
      Errors e = point_errors(read_cloud(truth, ReadOptions{true}), read_cloud(corrected, ReadOptions{true}));
      std::printf("points %zu rmse %.4f rmse_xy %.4f rmse_z %.4f median %.4f p95 %.4f\n", e.n, e.rmse, e.rmse_xy,
                  e.rmse_z, e.median, e.p95);
    } else if (pb->parsed()) {
      Baseline b = pcl_baseline(uav, city, truth);
      print_errors("pcl_icp_alone", b.err, b.seam, b.seconds);
    } else if (run->parsed()) {
      generate(g);
      const std::string d = g.out;
      std::string extra;
      if (!config.empty()) extra += " --config " + config;
      for (const auto& s : sets) extra += " --set '" + s + "'";
      PointCloud tr = read_cloud(d + "/truth.las", ReadOptions{true});
      PointCloud ci = read_cloud(d + "/city.las", ReadOptions{true});
      FuseConfig cfg;
      // Before any registration: the generated UAV against the truth.
      PointCloud u0 = read_cloud(d + "/uav.las", ReadOptions{true});
      print_errors("input (no registration)", point_errors(tr, u0), seam_of(u0, ci, cfg), 0.0);
      Baseline b = pcl_baseline(d + "/uav.las", d + "/city.las", d + "/truth.las");
      print_errors("pcl_icp_alone", b.err, b.seam, b.seconds);
      struct Variant {
        const char* label;
        const char* tag;
        const char* set;
      } vs[] = {{"rigid pipeline (published)", "rigid", " --set field.enabled=false"},
                {"rigid + non-rigid field", "nonrigid", ""}};
      for (const auto& v : vs) {
        std::string rep = d + "/report_" + v.tag + ".json", out = d + "/uav_" + v.tag + ".las";
        auto t0 = Clock::now();
        int r = sh(fuse_bin + " --quiet --uav " + d + "/uav.las --city " + d + "/city.las --output " + d + "/fused_" +
                   v.tag + ".las --uav-out " + out + " --report " + rep + " --heatmap " + d + "/seam_" + v.tag + ".png" + extra + v.set);
        double secs = since(t0);
        if (r != 0) throw Error(fuse_bin, "terraseg-fuse failed (" + std::to_string(r) + ")");
        PointCloud uc = read_cloud(out, ReadOptions{true});
        print_errors(v.label, point_errors(tr, uc), seam_of(uc, ci, cfg), secs);
        for (const auto& [name, gap] : stage_lines(rep)) std::printf("    %-16s seam_gap %s\n", name.c_str(), gap.c_str());
      }
    }
    return 0;
  });
}
