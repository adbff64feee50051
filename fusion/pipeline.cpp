#include "fusion/pipeline.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <limits>
#include <memory>
#include <cmath>
#include <sstream>
#include <unordered_set>

#include "data/core/error.hpp"
#include "data/io/crs.hpp"
#include "data/io/io.hpp"
#include "data/core/log.hpp"
#include "fusion/heatmap.hpp"
#include "fusion/report.hpp"

namespace terraseg::fusion {

namespace {
using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

Eigen::Matrix4d translation(const Eigen::Vector3d& t) {
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  T.block<3, 1>(0, 3) = t;
  return T;
}
// A local-frame transform expressed in world coordinates: world = origin + local.
Eigen::Matrix4d to_world(const Eigen::Matrix4d& local, const Eigen::Vector3d& origin) {
  return translation(origin) * local * translation(-origin);
}

std::vector<Eigen::Vector3d> world_points(const PointCloud& c) {
  std::vector<Eigen::Vector3d> w(c.size());
  const double sxy = c.xy_metres_per_unit(), sz = c.z_metres_per_unit();
#pragma omp parallel for schedule(static)
  for (long i = 0; i < long(c.size()); ++i) {
    Eigen::Vector3d p = c.world(size_t(i));
    w[size_t(i)] = Eigen::Vector3d(p.x() * sxy, p.y() * sxy, p.z() * sz);
  }
  return w;
}

std::string extent_text(const Eigen::Vector2d& lo, const Eigen::Vector2d& hi) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(1);
  s << "[" << lo.x() << ", " << lo.y() << "] - [" << hi.x() << ", " << hi.y() << "]";
  return s.str();
}

void bbox2(const std::vector<Eigen::Vector3d>& p, Eigen::Vector2d& lo, Eigen::Vector2d& hi) {
  lo = Eigen::Vector2d(1e300, 1e300);
  hi = -lo;
  for (const auto& q : p) {
    lo = lo.cwiseMin(q.head<2>());
    hi = hi.cwiseMax(q.head<2>());
  }
}

// true for each ASPRS code listed.
std::array<bool, 256> class_lookup(const std::vector<int>& codes) {
  std::array<bool, 256> lut{};
  for (int k : codes) lut[size_t(k)] = true;
  return lut;
}

size_t count_ground_by_class(const PointCloud& c, const GroundConfig& g) {
  if (!c.has_classification()) return 0;
  const std::array<bool, 256> lut = class_lookup(g.classes);
  size_t n = 0;
  for (size_t i = 0; i < c.size(); ++i) n += lut[c.classification[i]];
  return n;
}

std::vector<size_t> ground_by_class(const PointCloud& c, const GroundConfig& g, const std::string& name) {
  if (!c.has_classification())
    throw Error(name, "no ground found: the cloud has no classification (ground.source: classification needs ASPRS class " +
                          std::to_string(g.classes.empty() ? 2 : g.classes[0]) + "; use ground.source: model, filter or auto)");
  const std::array<bool, 256> lut = class_lookup(g.classes);
  std::vector<size_t> idx;
  for (size_t i = 0; i < c.size(); ++i)
    if (lut[c.classification[i]]) idx.push_back(i);
  return idx;
}

std::vector<size_t> ground_by_filter(const PointCloud& c, const GroundConfig& g, const std::string& name) {
  las::require_metric_crs(c.crs, name, "the ground filter of terraseg-fuse");
  std::vector<Eigen::Vector3f> pts(c.size());
  const float sxy = float(c.xy_metres_per_unit()), sz = float(c.z_metres_per_unit());
  for (size_t i = 0; i < c.size(); ++i) pts[i] = Eigen::Vector3f(c.xyz[i].x() * sxy, c.xyz[i].y() * sxy, c.xyz[i].z() * sz);
  std::vector<uint8_t> m = ground_filter(pts, g.filter);
  std::vector<size_t> idx;
  for (size_t i = 0; i < m.size(); ++i)
    if (m[i]) idx.push_back(i);
  return idx;
}

std::vector<size_t> ground_by_model(const PointCloud& c, const GroundMask& mask, const std::string& name) {
  if (mask.empty())
    throw Error(name, "ground.source: model needs the segmentation model's ground of this input (terraseg-fuse runs "
                      "the checkpoint of --checkpoint; library callers pass it to fuse())");
  if (mask.size() != c.size())
    throw Error(name, "the model's ground has " + std::to_string(mask.size()) + " values for " + std::to_string(c.size()) +
                          " points");
  std::vector<size_t> idx;
  for (size_t i = 0; i < mask.size(); ++i)
    if (mask[i]) idx.push_back(i);
  return idx;
}

// The ground of one input and where it came from (classification | filter | model).
std::vector<size_t> ground_indices(const PointCloud& c, const GroundConfig& g, const GroundMask& model,
                                   const std::string& name, std::string& source) {
  source = g.source;
  if (g.source == "auto") source = !needs_model_ground(c, g) ? "classification" : !model.empty() ? "model" : "filter";
  std::vector<size_t> idx = source == "classification" ? ground_by_class(c, g, name)
                            : source == "filter"       ? ground_by_filter(c, g, name)
                                                       : ground_by_model(c, model, name);
  if (idx.size() < g.min_points)
    throw Error(name, "no ground found: " + std::to_string(idx.size()) + " points are ground" +
                          (source == "classification" ? " by class" : " by the " + source) + " (need at least " +
                          std::to_string(g.min_points) + ")");
  return idx;
}

// Seam-gap record of a stage: the UAV ground moved by T (+ field), against the city ground.
struct GapContext {
  const std::vector<Eigen::Vector3d>* uav_ground = nullptr;  // downsampled, local, before any transform
  const std::vector<Eigen::Vector3d>* uav_hull_pts = nullptr;  // downsampled UAV (local) for the footprint
  const GroundSurface* city = nullptr;
  double cell = 1, band = 10;
};

void measure(const GapContext& g, const Eigen::Matrix4d& T, const SeamField* field, StageRecord& rec,
             std::vector<GroundDiff>* diffs_out = nullptr, Footprint* fp_out = nullptr) {
  std::vector<Eigen::Vector3d> gr = transformed(*g.uav_ground, T);
  std::vector<Eigen::Vector3d> hp = transformed(*g.uav_hull_pts, T);
  if (field) {
    for (auto& p : gr) p.z() += field->eval(p.x(), p.y());
  }
  Footprint fp = Footprint::from_points3(hp);
  std::vector<GroundDiff> d = ground_differences(gr, *g.city, fp, g.cell);
  rec.seam = seam_gap(d, g.band);
  std::vector<double> all;
  all.reserve(d.size());
  for (const auto& x : d) all.push_back(x.gap);
  rec.overlap = gap_stats(all);
  rec.cells = d;
  if (diffs_out) *diffs_out = std::move(d);
  if (fp_out) *fp_out = std::move(fp);
}

std::string gap_text(const SeamGapStats& s) {
  if (!s.valid()) return "no border ground overlap";
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(3);
  o << "seam gap mean " << s.mean << " median " << s.median << " p95 " << s.p95 << " max " << s.max << " m ("
    << s.cells << " cells)";
  return o.str();
}
// Everything the steps share, in the local frame (world = origin + local).
struct Work {
  Work(const FuseConfig& c, const std::string& u, const std::string& ci, FusionResult& res)
      : cfg(c), uav_name(u), city_name(ci), r(res) {}
  const FuseConfig& cfg;
  const std::string& uav_name;
  const std::string& city_name;
  FusionResult& r;
  std::vector<Eigen::Vector3d> U, C, uav_raw;  // georeferenced UAV, city, UAV as read
  Eigen::Vector2d lo_l{0, 0}, hi_l{0, 0};      // UAV extent before registration
  std::vector<Eigen::Vector3d> city_ground, uav_ground, uav_ground_raw;
  std::unique_ptr<GroundSurface> surface;
  std::vector<Eigen::Vector3d> src, hull_pts;  // downsampled UAV for ICP and for the footprint
  GapContext gc;
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();  // rigid transform so far (local)
  std::vector<Eigen::Vector3d> city_crop_ground;
  std::vector<Eigen::Vector3d> uav_stable, city_stable;  // field_stable_classes points (UAV downsampled, city near the UAV)
  std::vector<Eigen::Vector3d> city_crop_stable;
  std::unique_ptr<IcpTarget> crop_target;
  double city_spacing = 1;                     // mean xy spacing of the city crop
  SeamField field;                             // local frame
  std::vector<Eigen::Vector2d> field_obs_xy;   // where the last field fit had observations (local)
};

// A stage after an ICP that replaced T by `total`: step and total transforms, seam, time.
void close_stage(Work& w, StageRecord& s, const Eigen::Matrix4d& total, Clock::time_point t0) {
  const Eigen::Matrix4d step = total * w.T.inverse();
  w.T = total;
  s.step_world = to_world(step, w.r.origin);
  s.total_world = to_world(w.T, w.r.origin);
  measure(w.gc, w.T, nullptr, s);
  s.seconds = since(t0);
}

// z after - z before of the georeference (the vertical datum shift), over a sample of the UAV.
void vertical_shift_stats(const std::vector<Eigen::Vector3d>& before, const std::vector<Eigen::Vector3d>& after,
                          VerticalShift& v) {
  const size_t step = std::max<size_t>(1, before.size() / 5000);
  double sum = 0, lo = std::numeric_limits<double>::infinity(), hi = -lo;
  size_t n = 0;
  for (size_t i = 0; i < before.size(); i += step, ++n) {
    const double dz = after[i].z() - before[i].z();
    sum += dz;
    lo = std::min(lo, dz);
    hi = std::max(hi, dz);
  }
  if (n == 0) return;
  v.mean = sum / double(n);
  v.min = lo;
  v.max = hi;
  log::info("vertical datum shift applied to the UAV: mean " + std::to_string(v.mean) + " m (" + std::to_string(v.min) +
            " .. " + std::to_string(v.max) + ")");
}

// Georeference both inputs into the target CRS, choose the local frame, check the overlap.
void georeference(const PointCloud& uav, const PointCloud& city, Work& w) {
  const FuseConfig& cfg = w.cfg;
  FusionResult& r = w.r;
  r.target_crs = cfg.georef.target_crs.empty() ? city.crs : crs_from_definition(cfg.georef.target_crs, "georef.target_crs");
  r.uav_crs = uav.crs;
  r.city_crs = city.crs;
  if (r.target_crs.geographic)
    throw Error(cfg.georef.target_crs.empty() ? w.city_name : std::string("georef.target_crs"),
                "the target CRS " + describe(r.target_crs) +
                    " is geographic (degrees) and terraseg-fuse works in metres; set georef.target_crs to a projected CRS "
                    "(e.g. the UTM zone of the data)");
  if (crs_definition(uav.crs).empty())
    log::info(w.uav_name + ": no CRS; taken to be in the target frame shifted by georef.uav_offset");
  if (crs_definition(city.crs).empty() && !cfg.georef.target_crs.empty())
    log::info(w.city_name + ": no CRS; taken to be in the target frame shifted by georef.city_offset");
  for (const Crs* c : {&uav.crs, &city.crs})
    if (c->user_defined && crs_definition(*c).empty())
      log::warn((c == &uav.crs ? w.uav_name : w.city_name) + ": user-defined GeoTIFF CRS " + describe(*c) +
                " has no EPSG code and no WKT that PROJ could use; taken to be in the target frame (offsets apply)");
  const GeorefPlan up = plan_georef(uav.crs, r.target_crs), cp = plan_georef(city.crs, r.target_crs);
  r.uav_crs_def = up.from;
  r.target_crs_def = up.from.empty() ? crs_definition(r.target_crs) : up.to;
  r.georef = std::make_shared<Georef>(up.from, up.to, w.uav_name + " -> target CRS");
  r.vertical.applied = up.vertical;
  r.vertical.note = up.note;
  log::info(w.uav_name + ": " + up.note);
  Georef city_georef(cp.from, cp.to, w.city_name + " -> target CRS");
  r.georef_description = r.georef->description();
  r.uav_offset = Eigen::Vector3d(cfg.georef.uav_offset[0], cfg.georef.uav_offset[1], cfg.georef.uav_offset[2]);
  const Eigen::Vector3d city_offset(cfg.georef.city_offset[0], cfg.georef.city_offset[1], cfg.georef.city_offset[2]);

  w.uav_raw = world_points(uav);
  w.U = w.uav_raw;
  r.georef->transform(w.U);
  if (r.vertical.applied) vertical_shift_stats(w.uav_raw, w.U, r.vertical);
  for (auto& p : w.U) p += r.uav_offset;
  w.C = world_points(city);
  city_georef.transform(w.C);
  for (auto& p : w.C) p += city_offset;

  Eigen::Vector2d ulo, uhi, clo, chi;
  bbox2(w.U, ulo, uhi);
  bbox2(w.C, clo, chi);
  double zmean = 0;
  size_t zn = 0;
  const size_t zstep = std::max<size_t>(1, w.U.size() / 1000);
  for (size_t i = 0; i < w.U.size(); i += zstep, ++zn) zmean += w.U[i].z();
  zmean /= double(std::max<size_t>(1, zn));
  r.origin = Eigen::Vector3d(std::round(0.5 * (ulo.x() + uhi.x())), std::round(0.5 * (ulo.y() + uhi.y())), std::round(zmean));
  const double margin = cfg.crop_buffer;
  if (ulo.x() > chi.x() + margin || uhi.x() < clo.x() - margin || ulo.y() > chi.y() + margin || uhi.y() < clo.y() - margin)
    throw Error(w.uav_name, "no overlap with " + w.city_name + ": UAV extent " + extent_text(ulo, uhi) + " and city extent " +
                                extent_text(clo, chi) + " do not meet in the target CRS");
  for (auto* v : {&w.U, &w.C, &w.uav_raw}) {
    std::vector<Eigen::Vector3d>& pts = *v;
#pragma omp parallel for schedule(static)
    for (long i = 0; i < long(pts.size()); ++i) pts[size_t(i)] -= r.origin;
  }
  w.lo_l = ulo - r.origin.head<2>();
  w.hi_l = uhi - r.origin.head<2>();
}

// Points of `pts` within `reach` metres (xy) of the UAV extent.
std::vector<Eigen::Vector3d> near_uav(const Work& w, const std::vector<Eigen::Vector3d>& pts, double reach) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : pts)
    if (p.x() >= w.lo_l.x() - reach && p.x() <= w.hi_l.x() + reach && p.y() >= w.lo_l.y() - reach &&
        p.y() <= w.hi_l.y() + reach)
      out.push_back(p);
  return out;
}

// Points of the field_stable_classes (bridge decks: surfaces as stable as the
// ground) of both inputs, by class; none unless both have them.
void select_stable(const PointCloud& uav, const PointCloud& city, double near, Work& w) {
  const FuseConfig& cfg = w.cfg;
  if (cfg.field_stable_classes.empty() || !uav.has_classification() || !city.has_classification()) return;
  const std::array<bool, 256> lut = class_lookup(cfg.field_stable_classes);
  std::vector<Eigen::Vector3d> u, c;
  for (size_t i = 0; i < uav.size(); ++i)
    if (lut[uav.classification[i]]) u.push_back(w.U[i]);
  for (size_t i = 0; i < city.size(); ++i)
    if (lut[city.classification[i]]) c.push_back(w.C[i]);
  c = near_uav(w, c, near);
  if (u.size() < cfg.ground.min_points || c.size() < cfg.ground.min_points) return;
  w.uav_stable = voxel_downsample(u, cfg.ground_voxel);
  w.city_stable = std::move(c);
}

// Ground of both inputs (needed for the seam gap at every stage), the city ground surface, the ICP clouds.
void select_ground(const PointCloud& uav, const PointCloud& city, const ModelGround& model, Work& w) {
  const FuseConfig& cfg = w.cfg;
  std::vector<size_t> ug = ground_indices(uav, cfg.ground, model.uav, w.uav_name, w.r.uav_ground_source);
  std::vector<size_t> cg = ground_indices(city, cfg.ground, model.city, w.city_name, w.r.city_ground_source);
  w.r.uav_ground_points = ug.size();
  // City ground near the UAV (bbox + buffer + a margin for the misalignment).
  const double near = cfg.crop_buffer + 30.0 + (cfg.global.enabled ? cfg.global.max_offset_xy : 0.0);
  for (size_t i : cg) {
    const auto& p = w.C[i];
    if (p.x() >= w.lo_l.x() - near && p.x() <= w.hi_l.x() + near && p.y() >= w.lo_l.y() - near && p.y() <= w.hi_l.y() + near)
      w.city_ground.push_back(p);
  }
  if (w.city_ground.size() < cfg.ground.min_points)
    throw Error(w.city_name, "no ground found near the UAV footprint (" + std::to_string(w.city_ground.size()) +
                                 " city ground points within " + std::to_string(int(near)) + " m of the UAV extent)");
  w.r.city_ground_points = w.city_ground.size();
  std::vector<Eigen::Vector3d> full, raw;
  full.reserve(ug.size());
  for (size_t i : ug) {
    full.push_back(w.U[i]);
    raw.push_back(w.uav_raw[i]);
  }
  w.uav_ground = voxel_downsample(full, cfg.ground_voxel);
  w.uav_ground_raw = voxel_downsample(raw, cfg.ground_voxel);
  select_stable(uav, city, near, w);
  w.surface = std::make_unique<GroundSurface>(w.city_ground, cfg.border.neighbours, 0.0);
  w.r.cell = resolve_cell(cfg.border, *w.surface);
  w.surface->set_max_radius(cfg.border.max_radius > 0 ? cfg.border.max_radius : 3.0 * w.r.cell);
  w.src = voxel_downsample(w.U, cfg.voxel);
  w.hull_pts = voxel_downsample(w.U, std::max(1.0, cfg.voxel));
  w.gc = GapContext{&w.uav_ground, &w.hull_pts, w.surface.get(), w.r.cell, cfg.border.band_width};
}

// Stages before any registration: the UAV as read, and as georeferenced.
void record_coarse_stages(Work& w) {
  StageRecord s0;
  s0.name = "before_coarse";
  std::vector<Eigen::Vector3d> raw_hull = voxel_downsample(w.uav_raw, std::max(1.0, w.cfg.voxel));
  GapContext g0{&w.uav_ground_raw, &raw_hull, w.surface.get(), w.r.cell, w.cfg.border.band_width};
  measure(g0, Eigen::Matrix4d::Identity(), nullptr, s0);
  s0.note = "UAV coordinates as read, without georeference or offsets";
  w.r.stages.push_back(s0);
  StageRecord s;
  s.name = "after_coarse";
  s.step_world = to_world(Eigen::Matrix4d::Identity(), w.r.origin);
  measure(w.gc, Eigen::Matrix4d::Identity(), nullptr, s);
  s.note = w.r.georef_description;
  w.r.stages.push_back(s);
  log::info("coarse (" + w.r.georef_description + "): " + gap_text(s.seam));
}

// Global search: yaw and x/y/z shift from surface-height grids, the start of step 1.
void global_step(Work& w) {
  if (!w.cfg.global.enabled) return;
  auto t0 = Clock::now();
  const double reach = w.cfg.global.max_offset_xy + 10.0;
  std::vector<Eigen::Vector3d> city = voxel_downsample(near_uav(w, w.C, reach), 0.25);
  std::vector<Eigen::Vector3d> uav = voxel_downsample(w.U, 0.25);
  w.r.global = global_search(uav, city, w.cfg.global, w.uav_name + " (global search)");
  w.r.has_global = true;
  const GlobalResult& g = w.r.global;
  StageRecord s;
  s.name = "after_global";
  close_stage(w, s, g.transform, t0);
  std::ostringstream note;
  note.setf(std::ios::fixed);
  note.precision(3);
  note << "yaw " << g.yaw_deg << " deg, shift " << g.dx << ", " << g.dy << ", " << g.dz << " m; score " << g.score
       << " m2 (georeferenced pose " << g.identity_score << "), ambiguity " << g.ambiguity << ", cell " << g.cell << " m";
  s.note = note.str();
  w.r.stages.push_back(s);
  log::info("global search: " + s.note + "; " + gap_text(s.seam));
}

// Step 1: ICP on the full downsampled clouds.
void icp_full_step(Work& w) {
  const FuseConfig& cfg = w.cfg;
  auto t0 = Clock::now();
  // City points farther than this from the UAV extent can never fall within the
  // correspondence distance (nor can the UAV travel that far): leaving them out
  // changes nothing but the time.
  const double reach = *std::max_element(cfg.icp_full.distances.begin(), cfg.icp_full.distances.end()) +
                       cfg.crop_buffer + 30.0 + (w.r.has_global ? cfg.global.max_offset_xy : 0.0);
  IcpTarget tgt(voxel_downsample(near_uav(w, w.C, reach), cfg.voxel_full));
  StageRecord s;
  s.name = "after_icp_full";
  s.has_icp = true;
  s.icp = icp(cfg.voxel_full == cfg.voxel ? w.src : voxel_downsample(w.U, cfg.voxel_full), tgt, w.T, cfg.icp_full,
              "step 1 (ICP, full clouds)");
  close_stage(w, s, s.icp.transform, t0);
  w.r.stages.push_back(s);
  log::info("step 1 ICP full: fitness " + std::to_string(s.icp.fitness) + " rmse " + std::to_string(s.icp.rmse) + ", " +
            gap_text(s.seam));
}

// Step 2: crop the city to the footprint + buffer, ICP again.
void icp_crop_step(Work& w) {
  const FuseConfig& cfg = w.cfg;
  auto t0 = Clock::now();
  Footprint fp = Footprint::from_points3(transformed(w.hull_pts, w.T));
  std::vector<Eigen::Vector3d> crop;
  for (const auto& p : w.C)
    if (fp.contains_buffered(p.x(), p.y(), cfg.crop_buffer)) crop.push_back(p);
  if (crop.size() < 10)
    throw Error(w.city_name, "no overlap: only " + std::to_string(crop.size()) + " city points lie within " +
                                 std::to_string(cfg.crop_buffer) + " m of the UAV footprint");
  for (const auto& p : w.city_ground)
    if (fp.contains_buffered(p.x(), p.y(), cfg.crop_buffer)) w.city_crop_ground.push_back(p);
  for (const auto& p : w.city_stable)
    if (fp.contains_buffered(p.x(), p.y(), cfg.crop_buffer)) w.city_crop_stable.push_back(p);
  Eigen::Vector2d lo, hi;
  bbox2(crop, lo, hi);
  w.city_spacing = std::sqrt(std::max(1.0, (hi - lo).prod()) / double(crop.size()));
  w.crop_target = std::make_unique<IcpTarget>(voxel_downsample(crop, cfg.voxel));
  StageRecord s;
  s.name = "after_icp_crop";
  s.has_icp = true;
  s.icp = icp(w.src, *w.crop_target, w.T, cfg.icp_crop, "step 2 (ICP, city cropped to the footprint)");
  close_stage(w, s, s.icp.transform, t0);
  s.note = std::to_string(crop.size()) + " city points in the crop";
  w.r.stages.push_back(s);
  log::info("step 2 ICP crop: fitness " + std::to_string(s.icp.fitness) + " rmse " + std::to_string(s.icp.rmse) + ", " +
            gap_text(s.seam));
}

// Steps 3-5: ICP of the UAV border-band ground against the city ground, x/y translation zeroed, composed.
void ground_step(Work& w) {
  const FuseConfig& cfg = w.cfg;
  auto t0 = Clock::now();
  if (w.city_crop_ground.size() < cfg.ground.min_points)
    throw Error(w.city_name, "no ground found in the city crop around the UAV footprint (" +
                                 std::to_string(w.city_crop_ground.size()) + " points)");
  std::vector<Eigen::Vector3d> g = transformed(w.uav_ground, w.T);
  Footprint fp = Footprint::from_points3(transformed(w.hull_pts, w.T));
  std::vector<Eigen::Vector3d> band;
  for (const auto& p : g)
    if (fp.in_border_band(p.x(), p.y(), cfg.border.band_width)) band.push_back(p);
  if (band.size() < 10)
    throw Error(w.uav_name, "no ground found in the border band (" + std::to_string(band.size()) +
                                " UAV ground points within " + std::to_string(cfg.border.band_width) + " m of the footprint edge)");
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : band) c += p;
  c /= double(band.size());
  for (auto& p : band) p -= c;
  std::vector<Eigen::Vector3d> tg = voxel_downsample(w.city_crop_ground, cfg.ground_voxel);
  for (auto& p : tg) p -= c;
  IcpTarget tgt(std::move(tg));
  StageRecord s;
  s.name = "after_ground";
  s.has_icp = true;
  s.icp = icp(band, tgt, Eigen::Matrix4d::Identity(), cfg.icp_ground, "step 4 (ICP, border-band ground)");
  Eigen::Matrix4d T3 = s.icp.transform;  // about the band centroid
  std::ostringstream note;
  note.setf(std::ios::fixed);
  note.precision(4);
  note << "border band " << band.size() << " ground points; zeroed x/y translation " << T3(0, 3) << ", " << T3(1, 3) << " m";
  const Eigen::Matrix4d step = zero_xy_translation(T3, c);
  T3(0, 3) = 0;
  T3(1, 3) = 0;
  s.icp.transform = T3;
  close_stage(w, s, step * w.T, t0);
  s.note = note.str();
  w.r.stages.push_back(s);
  log::info("steps 3-5 ground border: " + gap_text(s.seam));
}

// Per cell of the city ground inside the footprint fp: the median of (city
// ground z - the height of the UAV ground surface under it), the UAV moved by
// Tc and then `field`. The UAV ground is dense, so its local planes do not
// smooth the terrain the way planes through a sparse city's points do.
std::vector<GroundDiff> surface_differences(const Work& w, const std::vector<Eigen::Vector3d>& uav_pts,
                                            const std::vector<Eigen::Vector3d>& city_pts, const Eigen::Matrix4d& Tc,
                                            const SeamField* field, const Footprint& fp) {
  std::vector<Eigen::Vector3d> ug = transformed(uav_pts, Tc);
  if (field)
    for (auto& p : ug) p.z() += field->eval(p.x(), p.y());
  GroundSurface uav_surface(ug, w.cfg.border.neighbours, std::max(1.0, 4.0 * w.cfg.ground_voxel));
  std::vector<Eigen::Vector3d> city;
  for (const auto& p : city_pts)
    if (fp.contains(p.x(), p.y())) city.push_back(p);
  return ground_differences(city, uav_surface, fp, w.r.cell, size_t(w.cfg.border.max_points_per_cell));
}
std::vector<GroundDiff> city_ground_differences(const Work& w, const Eigen::Matrix4d& Tc, const SeamField* field,
                                                const Footprint& fp) {
  return surface_differences(w, w.uav_ground, w.city_crop_ground, Tc, field, fp);
}

// The seam field fitted to the ground differences under the rigid transform Tc:
// city ground points against the UAV ground surface (field_observations
// city_points), or UAV ground cells against the city ground surface (uav_cells).
SeamField fit_field(Work& w, const Eigen::Matrix4d& Tc) {
  const FuseConfig& cfg = w.cfg;
  const Footprint fp = Footprint::from_points3(transformed(w.hull_pts, Tc));
  std::vector<GroundDiff> diffs;
  double sign = -1;  // the field value is city minus UAV
  if (cfg.field_observations == "city_points") {
    diffs = city_ground_differences(w, Tc, nullptr, fp);
    // Bridge decks (field_stable_classes) against the same class of the UAV:
    // observations over water or cuttings that have no ground.
    if (!w.uav_stable.empty() && !w.city_crop_stable.empty()) {
      std::vector<GroundDiff> d = surface_differences(w, w.uav_stable, w.city_crop_stable, Tc, nullptr, fp);
      diffs.insert(diffs.end(), d.begin(), d.end());
    }
    sign = 1;
  } else {
    StageRecord tmp;
    measure(w.gc, Tc, nullptr, tmp, &diffs);
  }
  std::vector<FieldObservation> obs;
  obs.reserve(diffs.size());
  for (const auto& d : diffs) {
    if (d.border_distance < -cfg.border.band_width) continue;  // far outside the footprint: not UAV ground
    double wt = d.border_distance <= cfg.border.band_width ? cfg.field.border_weight : 1.0;
    obs.push_back({d.x, d.y, sign * d.gap, wt * std::min(1.0, d.count / 3.0)});
  }
  if (obs.empty()) throw Error(w.uav_name, "no ground found where the UAV and city ground overlap (non-rigid step)");
  w.field_obs_xy.clear();
  for (const auto& o : obs) w.field_obs_xy.emplace_back(o.x, o.y);
  return fit_seam_field(obs, fp.min(), fp.max(), cfg.field, &w.r.field_stats);
}

// The refinement ICP: the field-corrected UAV (rigid T, then the field) and the
// city crop. city_to_uav registers the city points inside the footprint onto
// the dense UAV surface (accurate normals) and inverts the result.
IcpResult refine_icp(Work& w) {
  const FuseConfig& cfg = w.cfg;
  std::vector<Eigen::Vector3d> corr = transformed(w.src, w.T);
  for (auto& p : corr) p.z() += w.field.eval(p.x(), p.y());
  const Eigen::Matrix4d I = Eigen::Matrix4d::Identity();
  if (cfg.refine_direction == "uav_to_city") return icp(corr, *w.crop_target, I, cfg.icp_refine, "non-rigid refinement ICP");
  const Footprint fp = Footprint::from_points3(corr);
  std::vector<Eigen::Vector3d> city;
  for (const auto& p : w.crop_target->points())
    if (fp.signed_distance(p.x(), p.y()) >= 1.0) city.push_back(p);
  IcpTarget uav(std::move(corr));
  IcpResult r = icp(city, uav, I, cfg.icp_refine, "non-rigid refinement ICP (city onto UAV)");
  r.transform = r.transform.inverse().eval();
  return r;
}

// The rigid roll/pitch (about the footprint's ground centroid, local frame) that
// produces the tilt of the field's best-fit plane over the supported footprint.
Eigen::Matrix4d field_tilt(const Work& w) {
  const std::vector<Eigen::Vector3d> hull = transformed(w.hull_pts, w.T);
  const Footprint fp = Footprint::from_points3(hull);
  const double step = std::max(1.0, 0.5 * w.field.spacing());
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero(), c = Eigen::Vector3d::Zero();
  // Only where the field rests on observations: elsewhere it is the smoothness
  // term's extrapolation (water, large buildings), not a measured tilt.
  std::unordered_set<int64_t> seen;
  auto key = [step](double x, double y) {
    return (int64_t(std::floor(x / step)) << 32) ^ (int64_t(std::floor(y / step)) & 0xffffffff);
  };
  for (const auto& o : w.field_obs_xy) seen.insert(key(o.x(), o.y()));
  auto supported = [&](double x, double y) {
    for (int dj = -1; dj <= 1; ++dj)
      for (int di = -1; di <= 1; ++di)
        if (seen.count(key(x + di * step, y + dj * step))) return true;
    return false;
  };
  std::vector<Eigen::Vector2d> xy;
  for (double y = fp.min().y(); y <= fp.max().y(); y += step)
    for (double x = fp.min().x(); x <= fp.max().x(); x += step)
      if (fp.contains(x, y) && supported(x, y)) xy.emplace_back(x, y);
  if (xy.size() < 3) return Eigen::Matrix4d::Identity();
  for (const auto& p : xy) c.head<2>() += p;
  c.head<2>() /= double(xy.size());
  for (const auto& p : xy) {
    const Eigen::Vector3d row(1, p.x() - c.x(), p.y() - c.y());
    A += row * row.transpose();
    b += row * w.field.eval(p.x(), p.y());
  }
  const Eigen::Vector3d plane = A.ldlt().solve(b);  // dz = a + gx (x - cx) + gy (y - cy)
  for (const auto& p : transformed(w.uav_ground, w.T)) c.z() += p.z();
  c.z() /= double(std::max<size_t>(1, w.uav_ground.size()));
  const Eigen::Vector3d omega(plane[2], -plane[1], 0);  // (omega x d).z = gx dx + gy dy
  if (!omega.allFinite() || omega.norm() < 1e-12) return Eigen::Matrix4d::Identity();
  Eigen::Matrix4d R = Eigen::Matrix4d::Identity();
  R.block<3, 3>(0, 0) = Eigen::AngleAxisd(omega.norm(), omega.normalized()).toRotationMatrix();
  return translation(c) * R * translation(-c);
}

// Field fit under w.T, its tilt moved into w.T (tilt_to_rigid) and the field refitted; returns that rigid step.
Eigen::Matrix4d fit_field_and_tilt(Work& w) {
  w.field = fit_field(w, w.T);
  if (!w.cfg.tilt_to_rigid) return Eigen::Matrix4d::Identity();
  const Eigen::Matrix4d tilt = field_tilt(w);
  w.T = tilt * w.T;
  w.field = fit_field(w, w.T);
  return tilt;
}

// Beyond the paper: the non-rigid vertical field. The bowl biased the rigid
// ICPs; with the field applied, a rigid ICP of the corrected UAV against the
// city crop fixes x, y and yaw, then the field is fitted again.
void nonrigid_step(Work& w) {
  const FuseConfig& cfg = w.cfg;
  if (!cfg.field.enabled) return;
  auto t0 = Clock::now();
  Eigen::Matrix4d step = fit_field_and_tilt(w);
  IcpResult refine;
  for (int round = 0; round < cfg.refine_rounds; ++round) {
    refine = refine_icp(w);
    step = refine.transform * step;
    w.T = refine.transform * w.T;
    step = fit_field_and_tilt(w) * step;
  }
  StageRecord s;
  s.name = "after_nonrigid";
  s.step_world = to_world(step, w.r.origin);
  if (cfg.refine_rounds > 0) {
    s.has_icp = true;
    s.icp = refine;
    s.icp.transform = step;
  }
  s.total_world = to_world(w.T, w.r.origin);
  measure(w.gc, w.T, &w.field, s);
  s.seconds = since(t0);
  const FieldFitStats& f = w.r.field_stats;
  std::ostringstream note;
  note.setf(std::ios::fixed);
  note.precision(3);
  note << "B-spline field, spacing " << f.spacing << " m, smoothness " << f.smoothness << ", " << f.observations << " observations, " << f.outliers
       << " outliers, dz in [" << f.min_dz << ", " << f.max_dz << "] m";
  s.note = note.str();
  w.r.stages.push_back(s);
  log::info("non-rigid: " + gap_text(s.seam) + "; " + s.note);
}

// Final transform, field and footprint in world coordinates; quality figures and verdict.
void finish(Work& w) {
  FusionResult& r = w.r;
  r.transform = to_world(w.T, r.origin);
  r.field = w.field.empty() ? SeamField() : w.field.shifted(r.origin.x(), r.origin.y());
  std::vector<Eigen::Vector2d> xy(w.U.size());
  const Eigen::Matrix3d R = w.T.block<3, 3>(0, 0);
  const Eigen::Vector3d t = w.T.block<3, 1>(0, 3);
  for (size_t i = 0; i < w.U.size(); ++i) xy[i] = (R * w.U[i] + t).head<2>() + r.origin.head<2>();
  r.footprint = Footprint::from_points(xy);

  Quality& q = r.quality;
  std::vector<Eigen::Vector3d> corr = transformed(w.src, w.T);
  for (auto& p : corr) {
    const double dz = w.field.eval(p.x(), p.y());
    q.field_max_abs_dz = std::max(q.field_max_abs_dz, std::abs(dz));
    p.z() += dz;
  }
  const double dist = w.cfg.quality.overlap_distance > 0 ? w.cfg.quality.overlap_distance
                                                         : std::max(1.0, 2.5 * w.city_spacing);
  q.city_spacing = w.city_spacing;
  q.has_field = !w.field.empty();
  const FieldFitStats& fs = r.field_stats;
  q.field_support = q.has_field ? double(fs.observations) / double(std::max(1, fs.grid_x * fs.grid_y)) : 0.0;
  measure_overlap(corr, *w.crop_target, w.cfg.icp_crop.neighbours, dist, q);
  // The seam of the verdict: city ground points against the corrected UAV ground surface
  // (the stages' seam gap, UAV ground against planes through the city ground, also
  // measures how rough the terrain is between sparse city points).
  const Footprint fp = Footprint::from_points3(transformed(w.hull_pts, w.T));
  const SeamGapStats seam = seam_gap(city_ground_differences(w, w.T, &w.field, fp), w.cfg.border.band_width);
  q.seam_valid = seam.valid();
  q.seam_p95 = seam.p95;
  q.has_ambiguity = r.has_global;
  q.ambiguity = r.global.ambiguity;
  judge(q, w.cfg.quality);
  std::string why;
  for (const auto& s : q.reasons) why += (why.empty() ? "" : "; ") + s;
  if (q.verdict == "ok")
    log::info("verdict ok");
  else  // told even with --quiet: a fusion not to be trusted blindly
    log::warn(w.uav_name + ": fusion verdict " + q.verdict + " (" + why + ")");
}
}  // namespace

bool needs_model_ground(const PointCloud& cloud, const GroundConfig& g) {
  return g.source == "model" || (g.source == "auto" && count_ground_by_class(cloud, g) < g.min_points);
}

namespace {
// One registration, georeference to verdict.
FusionResult register_pair(const PointCloud& uav, const PointCloud& city, const FuseConfig& cfg,
                           const std::string& uav_name, const std::string& city_name, const ModelGround& model_ground) {
  FusionResult r;
  auto t_all = Clock::now();
  Work w(cfg, uav_name, city_name, r);
  georeference(uav, city, w);
  select_ground(uav, city, model_ground, w);
  record_coarse_stages(w);
  global_step(w);
  icp_full_step(w);
  icp_crop_step(w);
  ground_step(w);
  nonrigid_step(w);
  finish(w);
  log::info("fusion registration done in " + std::to_string(since(t_all)) + " s");
  return r;
}

// When the global search had no distinct peak (global_ambiguity above
// quality.ambiguity_ok) its pose is a guess among look-alikes: the ICP stages
// are also run from the georeferenced pose, and that result is kept when it
// fits the city better on both the overlap ratio and the median residual. The
// search's ambiguity stays a figure of the verdict either way, so such a
// fusion is never `ok`.
void retry_from_georeference(const PointCloud& uav, const PointCloud& city, const FuseConfig& cfg,
                             const std::string& uav_name, const std::string& city_name, const ModelGround& model_ground,
                             FusionResult& r) {
  FuseConfig c = cfg;
  c.global.enabled = false;
  FusionResult g;
  try {
    g = register_pair(uav, city, c, uav_name, city_name, model_ground);
  } catch (const Error& e) {
    log::info(std::string("from the georeferenced pose: ") + e.what() + "; the global search's pose is kept");
    return;
  }
  const Quality &a = r.quality, &b = g.quality;
  const bool better = b.overlap_ratio >= a.overlap_ratio && b.residual_median < a.residual_median;
  std::ostringstream o;
  o.setf(std::ios::fixed);
  o.precision(3);
  o << "global search ambiguous (" << r.global.ambiguity << "): from the georeferenced pose, overlap " << b.overlap_ratio
    << " and residual " << b.residual_median << " m against " << a.overlap_ratio << " and " << a.residual_median
    << " m from the search's pose; kept: " << (better ? "the georeferenced start" : "the search's pose");
  if (better) {
    g.has_global = true;
    g.global = r.global;
    g.start = "georeference (global search ambiguous)";
    g.quality.has_ambiguity = true;
    g.quality.ambiguity = r.global.ambiguity;
    judge(g.quality, cfg.quality);
    r = std::move(g);
  }
  log::warn(uav_name + ": " + o.str() + "; fusion verdict " + r.quality.verdict);
}
}  // namespace

FusionResult fuse(const PointCloud& uav, const PointCloud& city, const FuseConfig& cfg, const std::string& uav_name,
                  const std::string& city_name, const ModelGround& model_ground) {
  if (uav.empty()) throw Error(uav_name, "the UAV cloud has no points");
  if (city.empty()) throw Error(city_name, "the city cloud has no points");
  FusionResult r = register_pair(uav, city, cfg, uav_name, city_name, model_ground);
  if (cfg.ambiguous_retry && r.has_global && r.global.ambiguity > cfg.quality.ambiguity_ok)
    retry_from_georeference(uav, city, cfg, uav_name, city_name, model_ground, r);
  return r;
}

PointCloud corrected_uav(const PointCloud& uav, const FusionResult& r) {
  PointCloud out = uav;
  std::vector<Eigen::Vector3d> w = world_points(uav);
  r.georef->transform(w);
  const Eigen::Matrix3d R = r.transform.block<3, 3>(0, 0);
  // Apply in the local frame to keep the numbers small: local' = R local + t_local.
  Eigen::Matrix4d Tl = translation(-r.origin) * r.transform * translation(r.origin);
  const Eigen::Vector3d tl = Tl.block<3, 1>(0, 3);
  out.origin = r.origin;
#pragma omp parallel for schedule(static)
  for (long i = 0; i < long(w.size()); ++i) {
    Eigen::Vector3d l = R * (w[size_t(i)] + r.uav_offset - r.origin) + tl;
    l.z() += r.field.eval(l.x() + r.origin.x(), l.y() + r.origin.y());
    out.xyz[size_t(i)] = l.cast<float>();
  }
  out.crs = r.target_crs;
  out.crs.horizontal_units = LinearUnit::metre;
  out.crs.vertical_units = LinearUnit::metre;
  out.las.valid = false;  // coordinates changed: let the writer choose offset/scale
  return out;
}

PointCloud merged_cloud(const PointCloud& city, const PointCloud& uav_corrected, const FusionResult& r,
                        const FuseConfig& cfg, MergeStats* stats) {
  // City in the target frame (local to r.origin).
  std::vector<Eigen::Vector3d> cw = world_points(city);
  const GeorefPlan cp = plan_georef(city.crs, r.target_crs);
  Georef g(cp.from, cp.to, "city -> target CRS");
  g.transform(cw);
  const Eigen::Vector3d off(cfg.georef.city_offset[0], cfg.georef.city_offset[1], cfg.georef.city_offset[2]);
  for (auto& p : cw) p += off - r.origin;
  std::vector<Eigen::Vector3d> uw(uav_corrected.size());
#pragma omp parallel for schedule(static)
  for (long i = 0; i < long(uw.size()); ++i) uw[size_t(i)] = uav_corrected.world(size_t(i)) - r.origin;
  Footprint fp = r.footprint.translated(-r.origin.x(), -r.origin.y());
  std::vector<size_t> keep = city_points_to_keep(cw, uw, fp, cfg.merge, stats);

  // Room for the UAV points from the start: the append then copies nothing twice.
  const size_t total = keep.size() + uav_corrected.size();
  PointCloud fused = city.subset(keep, total);
  fused.origin = r.origin;
  for (size_t k = 0; k < keep.size(); ++k) fused.xyz[k] = cw[keep[k]].cast<float>();
  fused.crs = r.target_crs;
  fused.crs.horizontal_units = LinearUnit::metre;
  fused.crs.vertical_units = LinearUnit::metre;
  fused.las.valid = false;
  fused.add_extra("source_id", 1, "0 = city, 1 = UAV").values.reserve(total);  // zeros for the city points
  fused.append(uav_corrected);
  ExtraDim& sid = *fused.find_extra("source_id");
  std::fill(sid.values.begin() + long(keep.size()), sid.values.end(), 1.0);
  return fused;
}

FusionResult fuse_files(const FuseFiles& f, const FuseConfig& cfg) {
  auto t0 = Clock::now();
  PointCloud uav = read_cloud(f.uav);
  PointCloud city = read_cloud(f.city);
  // The model sees each input as read (its own units and CRS).
  const auto t_model = Clock::now();
  ModelGround model_ground;
  if (f.ground_model) {
    if (needs_model_ground(uav, cfg.ground)) model_ground.uav = f.ground_model(uav, f.uav);
    if (needs_model_ground(city, cfg.ground)) model_ground.city = f.ground_model(city, f.city);
  }
  const double seconds_ground_model = since(t_model);
  // Feet-based inputs are converted to metres (every option is in metres). The
  // CRS then still names feet, so such an input cannot also be reprojected.
  {
    const std::string target = cfg.georef.target_crs.empty() ? crs_definition(city.crs) : cfg.georef.target_crs;
    auto feet = [](const PointCloud& c) {
      return c.crs.horizontal_units == LinearUnit::foot_international || c.crs.horizontal_units == LinearUnit::foot_us ||
             c.crs.vertical_units == LinearUnit::foot_international || c.crs.vertical_units == LinearUnit::foot_us;
    };
    for (auto* pc : {&uav, &city}) {
      const std::string& name = pc == &uav ? f.uav : f.city;
      const std::string def = crs_definition(pc->crs);
      if (feet(*pc) && !def.empty() && !target.empty() && def != target)
        throw Error(name, "a feet-based CRS (" + (pc->crs.name.empty() ? def.substr(0, 60) : pc->crs.name) +
                              ") cannot be reprojected here; reproject it to a metric CRS first, or give both inputs the same CRS");
      if (feet(*pc)) convert_to_metres(*pc);
    }
  }
  log::info("read " + std::to_string(uav.size()) + " UAV and " + std::to_string(city.size()) + " city points in " +
            std::to_string(since(t0)) + " s");
  ReportExtras ex;
  ex.uav_path = f.uav;
  ex.city_path = f.city;
  ex.output_path = f.output;
  ex.uav_out_path = f.uav_out;
  ex.uav_points = uav.size();
  ex.city_points = city.size();
  ex.seconds_ground_model = seconds_ground_model;
  ex.seconds_read = since(t0) - seconds_ground_model;
  auto t1 = Clock::now();
  FusionResult r = fuse(uav, city, cfg, f.uav, f.city, model_ground);
  ex.seconds_register = since(t1);
  PointCloud uc = corrected_uav(uav, r);
  PointCloud fused = merged_cloud(city, uc, r, cfg, &ex.merge);
  ex.seconds_fuse = since(t1);
  if (f.strict && r.quality.verdict != "ok") {
    // The report says why; no cloud is written.
    if (!f.report.empty()) write_report(f.report, r, ex);
    std::string why;
    for (const auto& s : r.quality.reasons) why += (why.empty() ? "" : "; ") + s;
    throw Error(f.uav, "fusion verdict " + r.quality.verdict + " (--strict): " + why +
                           (f.report.empty() ? std::string() : "; see " + f.report));
  }
  auto t2 = Clock::now();
  // Every output or none: a failure after the first file removes what was written.
  std::vector<std::string> written;
  try {
    write_cloud(fused, f.output);
    written.push_back(f.output);
    if (!f.uav_out.empty()) {
      write_cloud(uc, f.uav_out);
      written.push_back(f.uav_out);
    }
    ex.seconds_write = since(t2);
    if (!f.report.empty()) write_report(f.report, r, ex);
    if (!f.heatmap.empty()) {
      std::vector<HeatmapPanel> panels;
      for (const auto& s : r.stages)
        if (s.name == "after_ground" || s.name == "after_nonrigid") panels.push_back({s.name, s.cells});
      write_seam_heatmap(f.heatmap, panels, r.cell, cfg.border.band_width);
    }
  } catch (...) {
    for (const auto& w : written) std::remove(w.c_str());
    throw;
  }
  log::info("fused cloud: " + std::to_string(fused.size()) + " points (" + std::to_string(ex.merge.city_kept) +
            " city, " + std::to_string(ex.merge.uav_points) + " UAV; " + std::to_string(ex.merge.city_removed) +
            " city points inside the footprint removed) in " + std::to_string(since(t0)) + " s");
  return r;
}

}  // namespace terraseg::fusion
