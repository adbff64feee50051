#include "data/label/annotate.hpp"

#include <omp.h>

#include <algorithm>
#include <cstdio>
#include <cmath>
#include <numeric>
#include <unordered_set>

#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/geom/neighbors.hpp"

namespace terraseg {

const char* step_name(uint8_t s) {
  switch (s) {
    case kStepGround: return "ground";
    case kStepBlue: return "blue";
    case kStepVerticality: return "verticality";
    case kStepRoughness: return "roughness";
    case kStepDensity: return "density";
    case kStepComponent: return "small component";
    case kStepRoof: return "roof";
    case kStepGrown: return "below roof";
    case kStepExcluded: return "excluded";
    default: return "none";
  }
}

std::string step_legend() {
  std::string s;
  for (uint8_t c : {kStepGround, kStepBlue, kStepVerticality, kStepRoughness, kStepDensity, kStepComponent, kStepRoof,
                    kStepGrown, kStepExcluded})
    s += (s.empty() ? "" : " ") + std::to_string(c) + "=" + step_name(c);
  return s;
}

namespace {
int nthreads(int t) { return t > 0 ? t : omp_get_max_threads(); }

std::vector<Eigen::Vector3f> gather(const std::vector<Eigen::Vector3f>& pts, const std::vector<uint32_t>& idx) {
  std::vector<Eigen::Vector3f> o(idx.size());
  for (size_t j = 0; j < idx.size(); ++j) o[j] = pts[idx[j]];
  return o;
}

// Removes candidates whose flag is set, recording `code`; returns the count.
uint64_t drop(AnnotateState& s, const std::vector<uint8_t>& flag, uint8_t code) {
  std::vector<uint32_t> keep;
  keep.reserve(s.candidates.size());
  uint64_t n = 0;
  for (size_t j = 0; j < s.candidates.size(); ++j) {
    uint32_t i = s.candidates[j];
    if (flag[j]) {
      s.removed[i] = code;
      s.step[i] = code;
      ++n;
    } else {
      keep.push_back(i);
    }
  }
  s.candidates.swap(keep);
  return n;
}

// (2G - R - B) / (R + G + B) of an 8-bit colour: the excess green vegetation index over
// chromatic coordinates (0 for black), so shadow (all channels scaled) leaves it nearly unchanged.
double excess_green(const std::array<uint8_t, 3>& q) {
  const double sum = double(q[0]) + q[1] + q[2];
  return sum > 0 ? (2.0 * q[1] - q[0] - q[2]) / sum : 0.0;
}

struct Dsu {
  std::vector<uint32_t> p;
  explicit Dsu(size_t n) : p(n) { std::iota(p.begin(), p.end(), 0u); }
  uint32_t find(uint32_t x) {
    while (p[x] != x) {
      p[x] = p[p[x]];
      x = p[x];
    }
    return x;
  }
  void unite(uint32_t a, uint32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) p[std::max(a, b)] = std::min(a, b);
  }
};
}  // namespace

double measure_density(const std::vector<Eigen::Vector3f>& pts, double cell) {
  if (pts.empty()) return 0;
  std::unordered_set<uint64_t> occ;
  occ.reserve(pts.size() / 4 + 16);
  for (const auto& p : pts) {
    int64_t ix = int64_t(std::floor(p.x() / cell)), iy = int64_t(std::floor(p.y() / cell));
    occ.insert((uint64_t(ix + (1LL << 31)) << 32) ^ uint64_t(iy + (1LL << 31)));
  }
  return double(pts.size()) / (double(occ.size()) * cell * cell);
}

AnnotateState start_annotation(const PointCloud& cloud, const AnnotateConfig& cfg) {
  AnnotateState s;
  s.cloud = &cloud;
  s.pts = metric_points(cloud);
  const size_t n = cloud.size();
  s.cls.assign(n, kIgnore);
  s.step.assign(n, kStepNone);
  s.removed.assign(n, kStepNone);
  s.density = measure_density(s.pts, cfg.density.cell);
  s.density_factor = s.density / cfg.density.reference_density;
  return s;
}

void step_ground(AnnotateState& s, const GroundStepConfig& c, const ClassMap& classes) {
  const PointCloud& cloud = *s.cloud;
  const size_t n = cloud.size();
  StepReport r;
  r.name = "1 ground (" + c.source + ")";
  std::vector<uint8_t> excluded(n, 0);
  if (cloud.has_classification() && !c.exclude_codes.empty()) {
    std::array<uint8_t, 256> ex{};
    for (int code : c.exclude_codes) ex[uint8_t(code)] = 1;
    for (size_t i = 0; i < n; ++i) excluded[i] = ex[cloud.classification[i]];
  }
  std::vector<uint8_t> ground(n, 0);
  if (c.source == "classification") {
    if (!cloud.has_classification())
      throw Error("ground step", "source is 'classification' but the input has no classification");
    auto lut = classes.make_lut();
    for (size_t i = 0; i < n; ++i) ground[i] = lut[cloud.classification[i]] == kGround;
  } else {
    std::vector<uint32_t> idx;
    for (uint32_t i = 0; i < n; ++i)
      if (!excluded[i]) idx.push_back(i);
    auto g = ground_filter(gather(s.pts, idx), c.filter);
    for (size_t j = 0; j < idx.size(); ++j) ground[idx[j]] = g[j];
    char b[96];
    if (c.filter.method == "csf")
      std::snprintf(b, sizeof b, "CSF cloth %.2f m, rigidness %d", c.filter.csf.cloth_resolution, c.filter.csf.rigidness);
    else
      std::snprintf(b, sizeof b, "PMF cell %.2f m, windows up to %.1f m", c.filter.pmf.cell_size,
                    c.filter.pmf.max_window_size);
    r.note = b;
  }
  s.non_ground.clear();
  uint64_t nex = 0;
  for (uint32_t i = 0; i < n; ++i) {
    if (excluded[i]) {
      s.cls[i] = kIgnore;
      s.step[i] = kStepExcluded;
      ++nex;
    } else if (ground[i]) {
      s.cls[i] = kGround;
      s.step[i] = kStepGround;
      ++r.labelled;
    } else {
      s.non_ground.push_back(i);
    }
  }
  if (nex) r.note += (r.note.empty() ? "" : "; ") + std::to_string(nex) + " excluded points (codes kept)";
  r.input = n;
  s.candidates = s.non_ground;
  s.report.push_back(r);
}

void step_blue(AnnotateState& s, const BlueStepConfig& c) {
  StepReport r;
  const bool exg = c.rule == "excess_green";
  r.name = exg ? "2 blue step: excess green > " + std::to_string(c.min_excess_green).substr(0, 4)
               : "2 blue < " + std::to_string(int(c.min_blue));
  r.input = s.candidates.size();
  const PointCloud& cloud = *s.cloud;
  if (!c.enabled) {
    r.skipped = true;
    r.note = "disabled in the config";
  } else if (!cloud.has_rgb()) {
    r.skipped = true;
    r.note = "skipped: the input has no RGB";
  } else if (!cloud.rgb_nonzero()) {
    r.skipped = true;
    r.note = "skipped: RGB fields are all zero";
  } else {
    auto c8 = rgb8(cloud);
    std::vector<uint8_t> flag(s.candidates.size());
    for (size_t j = 0; j < s.candidates.size(); ++j) {
      const auto& q = c8[s.candidates[j]];
      flag[j] = exg ? excess_green(q) > c.min_excess_green : q[2] < c.min_blue;
    }
    r.removed = drop(s, flag, kStepBlue);
    r.note = rgb_is_16bit(cloud) ? "16-bit colour scaled to 8 bits" : "colour values are 8-bit";
  }
  if (r.skipped) log::info("annotate: blue step " + r.note);
  s.report.push_back(r);
}

void step_shape(AnnotateState& s, const ShapeStepConfig& c, const std::string& search, int threads) {
  StepReport rv, rr;
  rv.name = "3a verticality > " + std::to_string(c.max_verticality).substr(0, 4);
  rr.name = "3b roughness > " + std::to_string(c.max_roughness).substr(0, 4);
  rv.input = s.candidates.size();
  auto pts = gather(s.pts, s.candidates);
  FeatureConfig fc = c.features;
  if (fc.search == "auto") fc.search = search;
  if (fc.threads == 0) fc.threads = threads;
  Features f = compute_features(pts, fc);
  std::vector<uint8_t> vflag(pts.size()), rflag(pts.size());
  uint64_t invalid = 0;
  for (size_t j = 0; j < pts.size(); ++j) {
    if (!f.valid[j]) {
      ++invalid;
      continue;
    }
    vflag[j] = f.verticality[j] > c.max_verticality;
    rflag[j] = !vflag[j] && f.roughness[j] > c.max_roughness;
  }
  rv.removed = drop(s, vflag, kStepVerticality);
  // rflag is indexed like the step's input; rebuild it for the survivors.
  std::vector<uint8_t> rflag2;
  rflag2.reserve(s.candidates.size());
  for (size_t j = 0; j < pts.size(); ++j)
    if (!vflag[j]) rflag2.push_back(rflag[j]);
  rr.input = s.candidates.size();
  rr.removed = drop(s, rflag2, kStepRoughness);
  rv.note = (fc.knn > 0 ? std::to_string(fc.knn) + " nearest neighbours" : "radius " + std::to_string(fc.radius).substr(0, 4) + " m") + "; " + std::to_string(invalid) +
            " points with < " + std::to_string(fc.min_neighbors) + " neighbours kept (no plane)";
  s.report.push_back(rv);
  s.report.push_back(rr);
}

void step_density(AnnotateState& s, const DensityStepConfig& c, const std::string& search, int threads) {
  StepReport r;
  int thr = c.min_neighbors;
  if (c.scale_with_density) thr = std::max(1, int(std::lround(c.min_neighbors * s.density_factor)));
  r.name = "4 < " + std::to_string(thr) + " neighbours in " + std::to_string(c.radius).substr(0, 4) + " m";
  r.input = s.candidates.size();
  auto pts = gather(s.pts, s.candidates);
  NeighborSearch ns(pts, false, parse_backend(search), float(c.radius));
  auto cnt = neighbor_counts(ns, pts, float(c.radius), threads);
  std::vector<uint8_t> flag(pts.size());
  for (size_t j = 0; j < pts.size(); ++j) flag[j] = (cnt[j] - 1) < uint32_t(thr);  // self excluded
  r.removed = drop(s, flag, kStepDensity);
  char b[160];
  std::snprintf(b, sizeof b, "measured density %.2f pts/m^2%s", s.density,
                c.scale_with_density ? (", threshold scaled from " + std::to_string(c.min_neighbors)).c_str() : "");
  r.note = b;
  s.report.push_back(r);
}

void step_components(AnnotateState& s, const ComponentStepConfig& c, const std::string& search) {
  StepReport r;
  int minp = c.min_points;
  if (c.scale_with_density) minp = std::max(1, int(std::lround(c.min_points * s.density_factor)));
  r.name = "5 components < " + std::to_string(minp) + " points (link " + std::to_string(c.distance).substr(0, 4) +
           " m)";
  r.input = s.candidates.size();
  auto pts = gather(s.pts, s.candidates);
  NeighborSearch ns(pts, false, parse_backend(search), float(c.distance));
  Dsu dsu(pts.size());
  for (uint32_t j = 0; j < pts.size(); ++j)
    ns.for_each_in_radius(pts[j], float(c.distance), [&](uint32_t k, float, const Eigen::Vector3f&) {
      if (k > j) dsu.unite(j, k);
    });
  std::vector<uint32_t> size(pts.size(), 0);
  for (uint32_t j = 0; j < pts.size(); ++j) ++size[dsu.find(j)];
  std::vector<uint8_t> flag(pts.size());
  uint64_t ncomp = 0, kept = 0;
  for (uint32_t j = 0; j < pts.size(); ++j) {
    if (dsu.find(j) == j) {
      ++ncomp;
      if (size[j] >= uint32_t(minp)) ++kept;
    }
    flag[j] = size[dsu.find(j)] < uint32_t(minp);
  }
  r.removed = drop(s, flag, kStepComponent);
  for (uint32_t i : s.candidates) {
    s.cls[i] = kBuilding;
    s.step[i] = kStepRoof;
  }
  r.labelled = s.candidates.size();
  r.note = std::to_string(ncomp) + " components, " + std::to_string(kept) + " kept as roofs";
  s.report.push_back(r);
}

void step_grow(AnnotateState& s, const GrowStepConfig& c, const std::string& search, int threads) {
  StepReport r;
  r.name = "6 below a roof point within " + std::to_string(c.radius).substr(0, 4) + " m (xy)";
  auto roof = gather(s.pts, s.candidates);
  std::vector<uint32_t> candidates;
  for (uint32_t i : s.non_ground)
    if (s.cls[i] != kBuilding) candidates.push_back(i);
  r.input = candidates.size();
  if (roof.empty()) {
    r.note = "no roof points";
    s.report.push_back(r);
    return;
  }
  NeighborSearch ns(roof, true, parse_backend(search), float(c.radius));
  std::vector<uint8_t> below(candidates.size(), 0);
  const float rad = float(c.radius), tol = float(c.z_tolerance);
#pragma omp parallel for schedule(dynamic, 256) num_threads(nthreads(threads))
  for (long long j = 0; j < (long long)candidates.size(); ++j) {
    const Eigen::Vector3f& p = s.pts[candidates[j]];
    float top = -INFINITY;
    ns.for_each_in_radius(p, rad, [&](uint32_t, float, const Eigen::Vector3f& q) { top = std::max(top, q.z()); });
    below[j] = top - tol > p.z();
  }
  for (size_t j = 0; j < candidates.size(); ++j)
    if (below[j]) {
      s.cls[candidates[j]] = kBuilding;
      s.step[candidates[j]] = kStepGrown;
      ++r.labelled;
    }
  s.report.push_back(r);
}

void step_rest(AnnotateState& s) {
  StepReport r;
  r.name = "7 rest -> tree";
  for (uint32_t i : s.non_ground)
    if (s.cls[i] != kBuilding) {
      ++r.input;
      s.cls[i] = kTree;  // step[i] keeps the removal step that made it non-roof
      ++r.labelled;
    }
  s.report.push_back(r);
}

AnnotateResult annotate(const PointCloud& cloud, const AnnotateConfig& cfg) {
  AnnotateState s = start_annotation(cloud, cfg);
  step_ground(s, cfg.ground, cfg.classes);
  step_blue(s, cfg.blue);
  step_shape(s, cfg.shape, cfg.search, cfg.threads);
  step_density(s, cfg.density, cfg.search, cfg.threads);
  step_components(s, cfg.components, cfg.search);
  step_grow(s, cfg.grow, cfg.search, cfg.threads);
  step_rest(s);
  AnnotateResult r;
  r.cls = std::move(s.cls);
  r.step = std::move(s.step);
  r.removed = std::move(s.removed);
  r.report = std::move(s.report);
  r.density = s.density;
  return r;
}

void apply_annotation(PointCloud& cloud, const AnnotateResult& r, const ClassMap& classes, bool explain) {
  if (r.cls.size() != cloud.size()) throw Error("annotate", "result and cloud differ in size");
  if (!cloud.has_classification()) cloud.classification.assign(cloud.size(), 0);
  for (size_t i = 0; i < cloud.size(); ++i)
    if (r.cls[i] != kIgnore || r.step[i] != kStepExcluded) cloud.classification[i] = uint8_t(classes.to_asprs(r.cls[i]));
  if (explain) {
    ExtraDim& st = cloud.add_extra("annotate_step", 1, "rule step that labelled/removed");
    ExtraDim& rm = cloud.add_extra("annotate_removed", 1, "rule step that removed it");
    st.values.assign(r.step.begin(), r.step.end());
    rm.values.assign(r.removed.begin(), r.removed.end());
  }
}

std::string report_table(const AnnotateResult& r) {
  std::string s = "| step | input | removed | labelled | note |\n|---|---|---|---|---|\n";
  for (const auto& x : r.report)
    s += "| " + x.name + " | " + std::to_string(x.input) + " | " + (x.skipped ? "skipped" : std::to_string(x.removed)) +
         " | " + std::to_string(x.labelled) + " | " + x.note + " |\n";
  return s;
}

}  // namespace terraseg
