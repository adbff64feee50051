#include "fusion/pipeline.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <memory>
#include <cmath>
#include <sstream>

#include "data/core/error.hpp"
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
  for (size_t i = 0; i < c.size(); ++i) {
    Eigen::Vector3d p = c.world(i);
    w[i] = Eigen::Vector3d(p.x() * sxy, p.y() * sxy, p.z() * sz);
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

std::vector<size_t> ground_indices(const PointCloud& c, const GroundConfig& g, const std::string& name) {
  std::array<bool, 256> lut{};
  for (int k : g.classes) lut[size_t(k)] = true;
  std::vector<size_t> idx;
  if (c.has_classification() && g.source != "filter") {
    for (size_t i = 0; i < c.size(); ++i)
      if (lut[c.classification[i]]) idx.push_back(i);
  }
  bool filtered = false;
  if (g.source == "filter" || (g.source == "auto" && idx.size() < g.min_points)) {
    idx.clear();
    std::vector<Eigen::Vector3f> pts(c.size());
    const float sxy = float(c.xy_metres_per_unit()), sz = float(c.z_metres_per_unit());
    for (size_t i = 0; i < c.size(); ++i) pts[i] = Eigen::Vector3f(c.xyz[i].x() * sxy, c.xyz[i].y() * sxy, c.xyz[i].z() * sz);
    std::vector<uint8_t> m = ground_filter(pts, g.filter);
    for (size_t i = 0; i < m.size(); ++i)
      if (m[i]) idx.push_back(i);
    filtered = true;
  } else if (!c.has_classification()) {
    throw Error(name, "no ground found: the cloud has no classification (ground.source: classification needs ASPRS class " +
                          std::to_string(g.classes.empty() ? 2 : g.classes[0]) + "; use ground.source: filter or auto)");
  }
  if (idx.size() < g.min_points)
    throw Error(name, "no ground found: " + std::to_string(idx.size()) + " points are ground" +
                          (filtered ? " by the ground filter" : " by class") + " (need at least " +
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
}  // namespace

FusionResult fuse(const PointCloud& uav, const PointCloud& city, const FuseConfig& cfg, const std::string& uav_name,
                  const std::string& city_name) {
  if (uav.empty()) throw Error(uav_name, "the UAV cloud has no points");
  if (city.empty()) throw Error(city_name, "the city cloud has no points");
  FusionResult r;
  auto t_all = Clock::now();

  // --- coarse alignment by georeference ------------------------------------
  std::string target_def = cfg.georef.target_crs.empty() ? crs_definition(city.crs) : cfg.georef.target_crs;
  r.target_crs = cfg.georef.target_crs.empty() ? city.crs : crs_from_definition(cfg.georef.target_crs, "georef.target_crs");
  std::string uav_def = crs_definition(uav.crs), city_def = crs_definition(city.crs);
  if (uav_def.empty())
    log::info(uav_name + ": no CRS; taken to be in the target frame shifted by georef.uav_offset");
  if (city_def.empty() && !cfg.georef.target_crs.empty())
    log::info(city_name + ": no CRS; taken to be in the target frame shifted by georef.city_offset");
  r.uav_crs_def = uav_def.empty() || target_def.empty() ? std::string() : uav_def;
  r.target_crs_def = target_def;
  r.georef = std::make_shared<Georef>(r.uav_crs_def, target_def, uav_name + " -> target CRS");
  Georef city_georef(city_def.empty() || target_def.empty() ? std::string() : city_def, target_def,
                     city_name + " -> target CRS");
  r.georef_description = r.georef->description();
  r.uav_offset = Eigen::Vector3d(cfg.georef.uav_offset[0], cfg.georef.uav_offset[1], cfg.georef.uav_offset[2]);
  const Eigen::Vector3d city_offset(cfg.georef.city_offset[0], cfg.georef.city_offset[1], cfg.georef.city_offset[2]);

  std::vector<Eigen::Vector3d> uav_raw = world_points(uav);
  std::vector<Eigen::Vector3d> uav_w = uav_raw;
  r.georef->transform(uav_w);
  for (auto& p : uav_w) p += r.uav_offset;
  std::vector<Eigen::Vector3d> city_w = world_points(city);
  city_georef.transform(city_w);
  for (auto& p : city_w) p += city_offset;

  // --- local frame and overlap ----------------------------------------------
  Eigen::Vector2d ulo, uhi, clo, chi;
  bbox2(uav_w, ulo, uhi);
  bbox2(city_w, clo, chi);
  double zmean = 0;
  size_t zn = 0;
  const size_t zstep = std::max<size_t>(1, uav_w.size() / 1000);
  for (size_t i = 0; i < uav_w.size(); i += zstep, ++zn) zmean += uav_w[i].z();
  zmean /= double(std::max<size_t>(1, zn));
  r.origin = Eigen::Vector3d(std::round(0.5 * (ulo.x() + uhi.x())), std::round(0.5 * (ulo.y() + uhi.y())), std::round(zmean));
  const double margin = cfg.crop_buffer;
  if (ulo.x() > chi.x() + margin || uhi.x() < clo.x() - margin || ulo.y() > chi.y() + margin || uhi.y() < clo.y() - margin)
    throw Error(uav_name, "no overlap with " + city_name + ": UAV extent " + extent_text(ulo, uhi) + " and city extent " +
                              extent_text(clo, chi) + " do not meet in the target CRS");
  for (auto& p : uav_w) p -= r.origin;  // now local
  for (auto& p : city_w) p -= r.origin;
  for (auto& p : uav_raw) p -= r.origin;
  const std::vector<Eigen::Vector3d>& U = uav_w;
  const std::vector<Eigen::Vector3d>& C = city_w;

  // --- ground of both inputs (needed for the seam gap at every stage) --------
  std::vector<size_t> ug = ground_indices(uav, cfg.ground, uav_name);
  std::vector<size_t> cg = ground_indices(city, cfg.ground, city_name);
  r.uav_ground_points = ug.size();
  // City ground near the UAV (bbox + buffer + a margin for the misalignment).
  std::vector<Eigen::Vector3d> city_ground;
  const Eigen::Vector2d lo_l = ulo - r.origin.head<2>(), hi_l = uhi - r.origin.head<2>();
  const double near = cfg.crop_buffer + 30.0;
  for (size_t i : cg) {
    const auto& p = C[i];
    if (p.x() >= lo_l.x() - near && p.x() <= hi_l.x() + near && p.y() >= lo_l.y() - near && p.y() <= hi_l.y() + near)
      city_ground.push_back(p);
  }
  if (city_ground.size() < cfg.ground.min_points)
    throw Error(city_name, "no ground found near the UAV footprint (" + std::to_string(city_ground.size()) +
                               " city ground points within " + std::to_string(int(near)) + " m of the UAV extent)");
  r.city_ground_points = city_ground.size();
  std::vector<Eigen::Vector3d> uav_ground_full;
  uav_ground_full.reserve(ug.size());
  for (size_t i : ug) uav_ground_full.push_back(U[i]);
  std::vector<Eigen::Vector3d> uav_ground = voxel_downsample(uav_ground_full, cfg.ground_voxel);
  std::vector<Eigen::Vector3d> uav_ground_raw;
  for (size_t i : ug) uav_ground_raw.push_back(uav_raw[i]);
  uav_ground_raw = voxel_downsample(uav_ground_raw, cfg.ground_voxel);

  GroundSurface surface(city_ground, cfg.border.neighbours, 0.0);
  r.cell = resolve_cell(cfg.border, surface);
  surface.set_max_radius(cfg.border.max_radius > 0 ? cfg.border.max_radius : 3.0 * r.cell);

  // Downsampled clouds for ICP.
  std::vector<Eigen::Vector3d> src = voxel_downsample(U, cfg.voxel);
  std::vector<Eigen::Vector3d> hull_pts = voxel_downsample(U, std::max(1.0, cfg.voxel));
  GapContext gc{&uav_ground, &hull_pts, &surface, r.cell, cfg.border.band_width};

  // --- stage: before coarse alignment (raw UAV coordinates read in the target frame)
  {
    StageRecord s;
    s.name = "before_coarse";
    std::vector<Eigen::Vector3d> raw_hull = voxel_downsample(uav_raw, std::max(1.0, cfg.voxel));
    GapContext g0{&uav_ground_raw, &raw_hull, &surface, r.cell, cfg.border.band_width};
    measure(g0, Eigen::Matrix4d::Identity(), nullptr, s);
    s.note = "UAV coordinates as read, without georeference or offsets";
    r.stages.push_back(s);
  }
  {
    StageRecord s;
    s.name = "after_coarse";
    s.step_world = to_world(Eigen::Matrix4d::Identity(), r.origin);
    measure(gc, Eigen::Matrix4d::Identity(), nullptr, s);
    s.note = r.georef_description;
    r.stages.push_back(s);
    log::info("coarse (" + r.georef_description + "): " + gap_text(s.seam));
  }

  // --- step 1: ICP on the full downsampled clouds ----------------------------
  Eigen::Matrix4d T = Eigen::Matrix4d::Identity();
  {
    auto t0 = Clock::now();
    // City points farther than this from the UAV extent can never fall within the
    // correspondence distance (nor can the UAV travel that far): leaving them out
    // changes nothing but the time.
    const double reach = *std::max_element(cfg.icp_full.distances.begin(), cfg.icp_full.distances.end()) +
                         cfg.crop_buffer + 30.0;
    std::vector<Eigen::Vector3d> reachable;
    reachable.reserve(C.size());
    for (const auto& p : C)
      if (p.x() >= lo_l.x() - reach && p.x() <= hi_l.x() + reach && p.y() >= lo_l.y() - reach && p.y() <= hi_l.y() + reach)
        reachable.push_back(p);
    IcpTarget tgt(voxel_downsample(reachable, cfg.voxel_full));
    StageRecord s;
    s.name = "after_icp_full";
    s.has_icp = true;
    s.icp = icp(cfg.voxel_full == cfg.voxel ? src : voxel_downsample(U, cfg.voxel_full), tgt, T, cfg.icp_full,
                "step 1 (ICP, full clouds)");
    T = s.icp.transform;
    s.step_world = to_world(T, r.origin);
    s.total_world = s.step_world;
    measure(gc, T, nullptr, s);
    s.seconds = since(t0);
    r.stages.push_back(s);
    log::info("step 1 ICP full: fitness " + std::to_string(s.icp.fitness) + " rmse " + std::to_string(s.icp.rmse) + ", " +
              gap_text(s.seam));
  }

  // --- step 2: crop the city to the footprint + buffer, ICP again ------------
  std::vector<Eigen::Vector3d> city_crop_ground;
  std::unique_ptr<IcpTarget> crop_target;
  {
    auto t0 = Clock::now();
    Footprint fp = Footprint::from_points3(transformed(hull_pts, T));
    std::vector<Eigen::Vector3d> crop;
    for (const auto& p : C)
      if (fp.contains_buffered(p.x(), p.y(), cfg.crop_buffer)) crop.push_back(p);
    if (crop.size() < 10)
      throw Error(city_name, "no overlap: only " + std::to_string(crop.size()) + " city points lie within " +
                                 std::to_string(cfg.crop_buffer) + " m of the UAV footprint");
    for (const auto& p : city_ground)
      if (fp.contains_buffered(p.x(), p.y(), cfg.crop_buffer)) city_crop_ground.push_back(p);
    crop_target = std::make_unique<IcpTarget>(voxel_downsample(crop, cfg.voxel));
    const IcpTarget& tgt = *crop_target;
    StageRecord s;
    s.name = "after_icp_crop";
    s.has_icp = true;
    s.icp = icp(src, tgt, T, cfg.icp_crop, "step 2 (ICP, city cropped to the footprint)");
    Eigen::Matrix4d step = s.icp.transform * T.inverse();
    T = s.icp.transform;
    s.step_world = to_world(step, r.origin);
    s.total_world = to_world(T, r.origin);
    measure(gc, T, nullptr, s);
    s.seconds = since(t0);
    s.note = std::to_string(crop.size()) + " city points in the crop";
    r.stages.push_back(s);
    log::info("step 2 ICP crop: fitness " + std::to_string(s.icp.fitness) + " rmse " + std::to_string(s.icp.rmse) + ", " +
              gap_text(s.seam));
  }

  // --- steps 3-5: ground border ICP, x/y translation zeroed, composed ---------
  {
    auto t0 = Clock::now();
    if (city_crop_ground.size() < cfg.ground.min_points)
      throw Error(city_name, "no ground found in the city crop around the UAV footprint (" +
                                 std::to_string(city_crop_ground.size()) + " points)");
    std::vector<Eigen::Vector3d> g = transformed(uav_ground, T);
    Footprint fp = Footprint::from_points3(transformed(hull_pts, T));
    std::vector<Eigen::Vector3d> band;
    for (const auto& p : g)
      if (fp.in_border_band(p.x(), p.y(), cfg.border.band_width)) band.push_back(p);
    if (band.size() < 10)
      throw Error(uav_name, "no ground found in the border band (" + std::to_string(band.size()) +
                                " UAV ground points within " + std::to_string(cfg.border.band_width) + " m of the footprint edge)");
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& p : band) c += p;
    c /= double(band.size());
    for (auto& p : band) p -= c;
    std::vector<Eigen::Vector3d> tg = voxel_downsample(city_crop_ground, cfg.ground_voxel);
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
    Eigen::Matrix4d step = zero_xy_translation(T3, c);
    T3(0, 3) = 0;
    T3(1, 3) = 0;
    s.icp.transform = T3;
    T = step * T;
    s.step_world = to_world(step, r.origin);
    s.total_world = to_world(T, r.origin);
    measure(gc, T, nullptr, s);
    s.seconds = since(t0);
    s.note = note.str();
    r.stages.push_back(s);
    log::info("steps 3-5 ground border: " + gap_text(s.seam));
  }

  // --- beyond the paper: non-rigid vertical field -----------------------------
  SeamField field_local;
  if (cfg.field.enabled) {
    auto t0 = Clock::now();
    auto fit = [&](const Eigen::Matrix4d& Tc) {
      StageRecord tmp;
      std::vector<GroundDiff> diffs;
      Footprint fp;
      measure(gc, Tc, nullptr, tmp, &diffs, &fp);
      std::vector<FieldObservation> obs;
      obs.reserve(diffs.size());
      for (const auto& d : diffs) {
        if (d.border_distance < -cfg.border.band_width) continue;  // far outside the footprint: not UAV ground
        double w = d.border_distance <= cfg.border.band_width ? cfg.field.border_weight : 1.0;
        obs.push_back({d.x, d.y, -d.gap, w * std::min(1.0, d.count / 3.0)});
      }
      if (obs.empty()) throw Error(uav_name, "no ground found where the UAV and city ground overlap (non-rigid step)");
      return fit_seam_field(obs, fp.min(), fp.max(), cfg.field, &r.field_stats);
    };
    field_local = fit(T);
    // Refinement: the bowl biased the rigid ICPs; with the field applied, a
    // rigid ICP of the corrected UAV against the city crop fixes x, y and yaw,
    // then the field is fitted again under the refined transform.
    IcpResult refine;
    bool refined = false;
    Eigen::Matrix4d step = Eigen::Matrix4d::Identity();
    for (int round = 0; round < cfg.refine_rounds; ++round) {
      std::vector<Eigen::Vector3d> corr = transformed(src, T);
      for (auto& p : corr) p.z() += field_local.eval(p.x(), p.y());
      refine = icp(corr, *crop_target, Eigen::Matrix4d::Identity(), cfg.icp_refine, "non-rigid refinement ICP");
      refined = true;
      step = refine.transform * step;
      T = refine.transform * T;
      field_local = fit(T);
    }
    StageRecord s;
    s.name = "after_nonrigid";
    if (refined) {
      s.has_icp = true;
      s.icp = refine;
      s.icp.transform = step;
      s.step_world = to_world(step, r.origin);
    }
    s.total_world = to_world(T, r.origin);
    measure(gc, T, &field_local, s);
    s.seconds = since(t0);
    std::ostringstream note;
    note.setf(std::ios::fixed);
    note.precision(3);
    note << "B-spline field, spacing " << r.field_stats.spacing << " m, " << r.field_stats.observations
         << " observations, " << r.field_stats.outliers << " outliers, dz in [" << r.field_stats.min_dz << ", "
         << r.field_stats.max_dz << "] m";
    s.note = note.str();
    r.stages.push_back(s);
    log::info("non-rigid: " + gap_text(s.seam) + "; " + s.note);
  }

  r.transform = to_world(T, r.origin);
  r.field = field_local.empty() ? SeamField() : field_local.shifted(r.origin.x(), r.origin.y());
  // Final footprint: hull of every corrected UAV point (world).
  {
    std::vector<Eigen::Vector2d> xy(U.size());
    const Eigen::Matrix3d R = T.block<3, 3>(0, 0);
    const Eigen::Vector3d t = T.block<3, 1>(0, 3);
    for (size_t i = 0; i < U.size(); ++i) {
      Eigen::Vector3d p = R * U[i] + t;
      xy[i] = p.head<2>() + r.origin.head<2>();
    }
    r.footprint = Footprint::from_points(xy);
  }
  log::info("fusion registration done in " + std::to_string(since(t_all)) + " s");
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
  for (size_t i = 0; i < w.size(); ++i) {
    Eigen::Vector3d l = R * (w[i] + r.uav_offset - r.origin) + tl;
    l.z() += r.field.eval(l.x() + r.origin.x(), l.y() + r.origin.y());
    out.xyz[i] = l.cast<float>();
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
  Georef g(crs_definition(city.crs).empty() || crs_definition(r.target_crs).empty() ? std::string() : crs_definition(city.crs),
           crs_definition(r.target_crs), "city -> target CRS");
  g.transform(cw);
  const Eigen::Vector3d off(cfg.georef.city_offset[0], cfg.georef.city_offset[1], cfg.georef.city_offset[2]);
  for (auto& p : cw) p += off - r.origin;
  std::vector<Eigen::Vector3d> uw(uav_corrected.size());
  for (size_t i = 0; i < uw.size(); ++i) uw[i] = uav_corrected.world(i) - r.origin;
  Footprint fp = r.footprint.translated(-r.origin.x(), -r.origin.y());
  std::vector<size_t> keep = city_points_to_keep(cw, uw, fp, cfg.merge, stats);

  PointCloud fused = city.subset(keep);
  fused.origin = r.origin;
  for (size_t k = 0; k < keep.size(); ++k) fused.xyz[k] = cw[keep[k]].cast<float>();
  fused.crs = r.target_crs;
  fused.crs.horizontal_units = LinearUnit::metre;
  fused.crs.vertical_units = LinearUnit::metre;
  fused.las.valid = false;
  fused.add_extra("source_id", 1, "0 = city, 1 = UAV");  // zeros for the city points
  PointCloud u = uav_corrected;
  ExtraDim& sid = u.add_extra("source_id", 1, "0 = city, 1 = UAV");
  std::fill(sid.values.begin(), sid.values.end(), 1.0);
  fused.append(u);
  return fused;
}

FusionResult fuse_files(const FuseFiles& f, const FuseConfig& cfg) {
  auto t0 = Clock::now();
  PointCloud uav = read_cloud(f.uav);
  PointCloud city = read_cloud(f.city);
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
  ex.seconds_read = since(t0);
  auto t1 = Clock::now();
  FusionResult r = fuse(uav, city, cfg, f.uav, f.city);
  PointCloud uc = corrected_uav(uav, r);
  PointCloud fused = merged_cloud(city, uc, r, cfg, &ex.merge);
  ex.seconds_fuse = since(t1);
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
