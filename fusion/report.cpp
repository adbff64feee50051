#include "fusion/report.hpp"

#include <cmath>
#include <fstream>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"
#include "data/core/json.hpp"

namespace terraseg::fusion {

namespace {
Json mat(const Eigen::Matrix4d& m) {
  Json o = Json::array();
  for (int i = 0; i < 4; ++i) o.push_back({m(i, 0), m(i, 1), m(i, 2), m(i, 3)});
  return o;
}
Json vec(const Eigen::Vector3d& v) { return Json::array({v.x(), v.y(), v.z()}); }

Json icp_json(const IcpResult& i) {
  return Json{{"transform_local", mat(i.transform)}, {"fitness", i.fitness},          {"rmse", i.rmse},
              {"iterations", i.iterations},          {"converged", i.converged},       {"source_points", i.source_points},
              {"target_points", i.target_points}};
}

Json stage_json(const StageRecord& s) {
  Json o{{"name", s.name}};
  if (s.has_icp) o["icp"] = icp_json(s.icp);
  o["step_transform"] = mat(s.step_world);
  o["total_transform"] = mat(s.total_world);
  o["seam_gap"] = gap_json(s.seam);
  o["overlap_gap"] = gap_json(s.overlap);
  o["seconds"] = s.seconds;
  o["note"] = s.note;
  return o;
}

Json global_json(const FusionResult& r) {
  const GlobalResult& g = r.global;
  if (!r.has_global) return Json{{"ran", false}};
  return Json{{"ran", true},           {"yaw_deg", g.yaw_deg},   {"shift", {g.dx, g.dy, g.dz}},
              {"score_m2", g.score},   {"identity_score_m2", g.identity_score},
              {"ambiguity", g.ambiguity}, {"cell", g.cell},     {"uav_cells", g.uav_cells},
              {"poses", g.poses},      {"icp_start", r.start}};
}

Json quality_json(const Quality& q) {
  Json figs = Json::array();
  for (const auto& f : q.figures) {
    Json o{{"name", f.name}, {"value", f.value}, {"ok", f.ok}};
    o["failed"] = std::isfinite(f.failed) ? Json(f.failed) : Json(nullptr);
    o["higher_is_better"] = f.higher_is_better;
    o["verdict"] = f.verdict;
    o["meaning"] = f.meaning;
    figs.push_back(o);
  }
  return Json{{"verdict", q.verdict},
              {"reasons", q.reasons},
              {"overlap_ratio", q.overlap_ratio},
              {"city_spacing", q.city_spacing},
              {"overlap_distance", q.overlap_distance},
              {"points_tested", q.points},
              {"residual_median", q.residual_median},
              {"residual_p90", q.residual_p90},
              {"seam_p95", q.seam_valid ? Json(q.seam_p95) : Json(nullptr)},
              {"field_max_abs_dz", q.field_max_abs_dz},
              {"field_support", q.has_field ? Json(q.field_support) : Json(nullptr)},
              {"xy_constraint", q.xy_constraint},
              {"global_ambiguity", q.has_ambiguity ? Json(q.ambiguity) : Json(nullptr)},
              {"figures", figs}};
}

Json apply_json(const FusionResult& r) {
  Eigen::Matrix4d A = Eigen::Matrix4d::Identity(), B = Eigen::Matrix4d::Identity();
  A.block<3, 1>(0, 3) = -r.origin;
  B.block<3, 1>(0, 3) = r.origin;
  Json field{{"x0", r.field.x0()},           {"y0", r.field.y0()},           {"spacing", r.field.spacing()},
             {"nx_cells", r.field.nx_cells()}, {"ny_cells", r.field.ny_cells()}, {"coefficients", r.field.coefficients()}};
  return Json{{"uav_crs", r.uav_crs_def}, {"target_crs", r.target_crs_def}, {"uav_offset", vec(r.uav_offset)},
              {"origin", vec(r.origin)},  {"transform_local", mat(A * r.transform * B)}, {"field", field}};
}
}  // namespace

Json gap_json(const SeamGapStats& s) {
  auto v = [&](double x) { return s.valid() ? Json(x) : Json(nullptr); };
  return Json{{"cells", s.cells}, {"mean", v(s.mean)}, {"median", v(s.median)}, {"p95", v(s.p95)}, {"max", v(s.max)},
              {"signed_mean", v(s.signed_mean)}};
}

Json report_document(const FusionResult& r, const ReportExtras& e) {
  Json o;
  o["verdict"] = r.quality.verdict;
  o["inputs"] = Json{{"uav", e.uav_path},
                     {"city", e.city_path},
                     {"uav_points", e.uav_points},
                     {"city_points", e.city_points},
                     {"uav_ground_points", r.uav_ground_points},
                     {"city_ground_points_near_uav", r.city_ground_points},
                     {"uav_ground_source", r.uav_ground_source},
                     {"city_ground_source", r.city_ground_source}};
  o["outputs"] = Json{{"fused", e.output_path}, {"uav_out", e.uav_out_path}};
  o["target_crs"] = crs_json(r.target_crs);
  o["uav_crs"] = crs_json(r.uav_crs);
  o["city_crs"] = crs_json(r.city_crs);
  o["georeference"] = r.georef_description;
  o["vertical_datum"] = Json{{"applied", r.vertical.applied},
                             {"note", r.vertical.note},
                             {"shift_mean", r.vertical.mean},
                             {"shift_min", r.vertical.min},
                             {"shift_max", r.vertical.max}};
  o["uav_offset"] = vec(r.uav_offset);
  o["local_origin"] = vec(r.origin);
  o["seam_gap_definition"] = "|median(UAV ground z) - city ground plane height| per cell of " + std::to_string(r.cell) +
                             " m, over cells of UAV ground in the border band of the footprint; 'overlap' = over every "
                             "cell with city ground under it";
  o["global_search"] = global_json(r);
  Json stages = Json::array();
  for (const auto& s : r.stages) stages.push_back(stage_json(s));
  o["stages"] = stages;
  o["final_transform"] = mat(r.transform);
  const FieldFitStats& f = r.field_stats;
  o["field"] = Json{{"present", !r.field.empty()},   {"spacing", f.spacing},   {"grid", {f.grid_x, f.grid_y}},
                    {"smoothness", f.smoothness},
                    {"observations", f.observations}, {"outliers", f.outliers}, {"rms_residual", f.rms_residual},
                    {"min_dz", f.min_dz},             {"max_dz", f.max_dz}};
  o["quality"] = quality_json(r.quality);
  Json hull = Json::array();
  for (const auto& p : r.footprint.hull()) hull.push_back({p.x(), p.y()});
  o["footprint"] = Json{{"area_m2", r.footprint.area()}, {"hull", hull}};
  o["merge"] = Json{{"city_points", e.merge.city_points},
                    {"city_kept", e.merge.city_kept},
                    {"city_removed_inside_footprint", e.merge.city_removed},
                    {"city_kept_in_blend_band", e.merge.city_kept_in_blend},
                    {"uav_points", e.merge.uav_points}};
  o["apply"] = apply_json(r);
  o["seconds"] = Json{{"read", e.seconds_read}, {"fuse", e.seconds_fuse}, {"register", e.seconds_register},
                      {"ground_model", e.seconds_ground_model}, {"write", e.seconds_write}};
  return o;
}

std::string report_json(const FusionResult& r, const ReportExtras& e) { return report_document(r, e).dump(2) + "\n"; }

FusionResult read_fusion_result(const std::string& path) {
  Json root;
  {
    std::ifstream is(path, std::ios::binary);
    if (!is) throw Error(path, "cannot open the fusion report");
    root = Json::parse(is, nullptr, false);
  }
  if (root.is_discarded()) throw Error(path, "not a readable fusion report (not JSON)");
  if (!root.is_object() || !root.contains("apply") || !root["apply"].is_object())
    throw Error(path, "not a terraseg-fuse report (no 'apply' section)");
  try {
    const Json& a = root["apply"];
    FusionResult r;
    r.uav_crs_def = a.at("uav_crs").get<std::string>();
    r.target_crs_def = a.at("target_crs").get<std::string>();
    r.georef = std::make_shared<Georef>(r.uav_crs_def, r.target_crs_def, path);
    r.georef_description = r.georef->description();
    if (!r.target_crs_def.empty()) r.target_crs = crs_from_definition(r.target_crs_def, path);
    for (int k = 0; k < 3; ++k) {
      r.uav_offset[k] = a.at("uav_offset").at(size_t(k)).get<double>();
      r.origin[k] = a.at("origin").at(size_t(k)).get<double>();
    }
    Eigen::Matrix4d Tl;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) Tl(i, j) = a.at("transform_local").at(size_t(i)).at(size_t(j)).get<double>();
    Eigen::Matrix4d A = Eigen::Matrix4d::Identity(), B = Eigen::Matrix4d::Identity();
    A.block<3, 1>(0, 3) = r.origin;
    B.block<3, 1>(0, 3) = -r.origin;
    r.transform = A * Tl * B;
    const Json& f = a.at("field");
    const int nx = f.at("nx_cells").get<int>(), ny = f.at("ny_cells").get<int>();
    if (nx > 0 && ny > 0) {
      r.field = SeamField(f.at("x0").get<double>(), f.at("y0").get<double>(), f.at("spacing").get<double>(), nx, ny);
      const Json& c = f.at("coefficients");
      if (!c.is_array() || c.size() != r.field.coefficients().size())
        throw Error(path, "the seam field has the wrong number of coefficients");
      for (size_t i = 0; i < c.size(); ++i) r.field.coefficients()[i] = c[i].get<double>();
    }
    std::vector<Eigen::Vector2d> hull;
    for (const auto& p : root.at("footprint").at("hull")) hull.emplace_back(p.at(0).get<double>(), p.at(1).get<double>());
    r.footprint = Footprint::from_polygon(hull);
    return r;
  } catch (const nlohmann::json::exception& e) {
    throw Error(path, std::string("malformed fusion report: ") + e.what());
  }
}

void write_json_file(const std::string& path, const Json& doc) {
  AtomicFile af(path);
  {
    std::ofstream os(af.temp_path());
    if (!os) throw Error(path, "cannot write the report");
    os << doc.dump(2) << "\n";
    if (!os) throw Error(path, "writing the report failed");
  }
  af.commit();
}

void write_report(const std::string& path, const FusionResult& r, const ReportExtras& extras) {
  write_json_file(path, report_document(r, extras));
}

}  // namespace terraseg::fusion
