#include "fusion/report.hpp"

#include <cmath>
#include <cstdio>
#include <fstream>
#include <sstream>

#include "data/core/atomic_file.hpp"
#include "data/core/error.hpp"

#include <yaml-cpp/yaml.h>

namespace terraseg::fusion {

namespace {
std::string num(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.10g", v);
  return b;
}
// Full precision (transforms, origin, field: re-read by read_fusion_result).
std::string full(double v) {
  if (!std::isfinite(v)) return "null";
  char b[64];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
std::string str(const std::string& s) {
  std::string o = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      o += '\\';
      o += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      char b[8];
      std::snprintf(b, sizeof b, "\\u%04x", c);
      o += b;
    } else {
      o += c;
    }
  }
  return o + "\"";
}
std::string mat(const Eigen::Matrix4d& m) {
  std::string o = "[";
  for (int i = 0; i < 4; ++i) {
    o += i ? ", [" : "[";
    for (int j = 0; j < 4; ++j) o += (j ? ", " : "") + full(m(i, j));
    o += "]";
  }
  return o + "]";
}
std::string gap(const SeamGapStats& s) {
  if (!s.valid()) return "{\"cells\": 0, \"mean\": null, \"median\": null, \"p95\": null, \"max\": null, \"signed_mean\": null}";
  return "{\"cells\": " + std::to_string(s.cells) + ", \"mean\": " + num(s.mean) + ", \"median\": " + num(s.median) +
         ", \"p95\": " + num(s.p95) + ", \"max\": " + num(s.max) + ", \"signed_mean\": " + num(s.signed_mean) + "}";
}
}  // namespace

std::string report_json(const FusionResult& r, const ReportExtras& e) {
  std::ostringstream o;
  o << "{\n";
  o << "  \"inputs\": {\"uav\": " << str(e.uav_path) << ", \"city\": " << str(e.city_path)
    << ", \"uav_points\": " << e.uav_points << ", \"city_points\": " << e.city_points
    << ", \"uav_ground_points\": " << r.uav_ground_points << ", \"city_ground_points_near_uav\": " << r.city_ground_points << "},\n";
  o << "  \"outputs\": {\"fused\": " << str(e.output_path) << ", \"uav_out\": " << str(e.uav_out_path) << "},\n";
  o << "  \"target_crs\": {\"epsg\": " << r.target_crs.epsg << ", \"name\": " << str(r.target_crs.name) << "},\n";
  o << "  \"georeference\": " << str(r.georef_description) << ",\n";
  o << "  \"uav_offset\": [" << num(r.uav_offset.x()) << ", " << num(r.uav_offset.y()) << ", " << num(r.uav_offset.z()) << "],\n";
  o << "  \"local_origin\": [" << num(r.origin.x()) << ", " << num(r.origin.y()) << ", " << num(r.origin.z()) << "],\n";
  o << "  \"seam_gap_definition\": \"|median(UAV ground z) - city ground plane height| per cell of " << num(r.cell)
    << " m, over cells of UAV ground in the border band of the footprint; 'overlap' = over every cell with city ground under it\",\n";
  o << "  \"stages\": [\n";
  for (size_t i = 0; i < r.stages.size(); ++i) {
    const StageRecord& s = r.stages[i];
    o << "    {\"name\": " << str(s.name);
    if (s.has_icp) {
      o << ", \"icp\": {\"transform_local\": " << mat(s.icp.transform) << ", \"fitness\": " << num(s.icp.fitness)
        << ", \"rmse\": " << num(s.icp.rmse) << ", \"iterations\": " << s.icp.iterations
        << ", \"converged\": " << (s.icp.converged ? "true" : "false") << ", \"source_points\": " << s.icp.source_points
        << ", \"target_points\": " << s.icp.target_points << "}";
    }
    o << ",\n     \"step_transform\": " << mat(s.step_world) << ",\n     \"total_transform\": " << mat(s.total_world)
      << ",\n     \"seam_gap\": " << gap(s.seam) << ",\n     \"overlap_gap\": " << gap(s.overlap)
      << ",\n     \"seconds\": " << num(s.seconds) << ", \"note\": " << str(s.note) << "}"
      << (i + 1 < r.stages.size() ? "," : "") << "\n";
  }
  o << "  ],\n";
  o << "  \"final_transform\": " << mat(r.transform) << ",\n";
  const auto& f = r.field_stats;
  o << "  \"field\": {\"present\": " << (r.field.empty() ? "false" : "true") << ", \"spacing\": " << num(f.spacing)
    << ", \"grid\": [" << f.grid_x << ", " << f.grid_y << "], \"observations\": " << f.observations
    << ", \"outliers\": " << f.outliers << ", \"rms_residual\": " << num(f.rms_residual) << ", \"min_dz\": " << num(f.min_dz)
    << ", \"max_dz\": " << num(f.max_dz) << "},\n";
  o << "  \"footprint\": {\"area_m2\": " << num(r.footprint.area()) << ", \"hull\": [";
  for (size_t i = 0; i < r.footprint.hull().size(); ++i)
    o << (i ? ", " : "") << "[" << num(r.footprint.hull()[i].x()) << ", " << num(r.footprint.hull()[i].y()) << "]";
  o << "]},\n";
  o << "  \"merge\": {\"city_points\": " << e.merge.city_points << ", \"city_kept\": " << e.merge.city_kept
    << ", \"city_removed_inside_footprint\": " << e.merge.city_removed << ", \"city_kept_in_blend_band\": "
    << e.merge.city_kept_in_blend << ", \"uav_points\": " << e.merge.uav_points << "},\n";
  // Everything needed to apply the result elsewhere (read_fusion_result).
  Eigen::Matrix4d Tl = Eigen::Matrix4d::Identity(), A = Eigen::Matrix4d::Identity(), B = Eigen::Matrix4d::Identity();
  A.block<3, 1>(0, 3) = -r.origin;
  B.block<3, 1>(0, 3) = r.origin;
  Tl = A * r.transform * B;
  o << "  \"apply\": {\"uav_crs\": " << str(r.uav_crs_def) << ", \"target_crs\": " << str(r.target_crs_def)
    << ", \"uav_offset\": [" << full(r.uav_offset.x()) << ", " << full(r.uav_offset.y()) << ", " << full(r.uav_offset.z())
    << "], \"origin\": [" << full(r.origin.x()) << ", " << full(r.origin.y()) << ", " << full(r.origin.z())
    << "], \"transform_local\": " << mat(Tl) << ",\n    \"field\": {\"x0\": " << full(r.field.x0()) << ", \"y0\": "
    << full(r.field.y0()) << ", \"spacing\": " << full(r.field.spacing()) << ", \"nx_cells\": " << r.field.nx_cells()
    << ", \"ny_cells\": " << r.field.ny_cells() << ", \"coefficients\": [";
  for (size_t i = 0; i < r.field.coefficients().size(); ++i) o << (i ? ", " : "") << full(r.field.coefficients()[i]);
  o << "]}},\n";
  o << "  \"seconds\": {\"read\": " << num(e.seconds_read) << ", \"fuse\": " << num(e.seconds_fuse)
    << ", \"write\": " << num(e.seconds_write) << "}\n";
  o << "}\n";
  return o.str();
}

FusionResult read_fusion_result(const std::string& path) {
  YAML::Node root;
  try {
    root = YAML::LoadFile(path);
  } catch (const YAML::Exception& e) {
    throw Error(path, std::string("not a readable fusion report: ") + e.what());
  }
  const YAML::Node a = root["apply"];
  if (!a || !a.IsMap()) throw Error(path, "not a terraseg-fuse report (no 'apply' section)");
  try {
    FusionResult r;
    r.uav_crs_def = a["uav_crs"].as<std::string>();
    r.target_crs_def = a["target_crs"].as<std::string>();
    r.georef = std::make_shared<Georef>(r.uav_crs_def, r.target_crs_def, path);
    r.georef_description = r.georef->description();
    if (!r.target_crs_def.empty()) r.target_crs = crs_from_definition(r.target_crs_def, path);
    for (int k = 0; k < 3; ++k) {
      r.uav_offset[k] = a["uav_offset"][k].as<double>();
      r.origin[k] = a["origin"][k].as<double>();
    }
    Eigen::Matrix4d Tl;
    for (int i = 0; i < 4; ++i)
      for (int j = 0; j < 4; ++j) Tl(i, j) = a["transform_local"][i][j].as<double>();
    Eigen::Matrix4d A = Eigen::Matrix4d::Identity(), B = Eigen::Matrix4d::Identity();
    A.block<3, 1>(0, 3) = r.origin;
    B.block<3, 1>(0, 3) = -r.origin;
    r.transform = A * Tl * B;
    const YAML::Node f = a["field"];
    int nx = f["nx_cells"].as<int>(), ny = f["ny_cells"].as<int>();
    if (nx > 0 && ny > 0) {
      r.field = SeamField(f["x0"].as<double>(), f["y0"].as<double>(), f["spacing"].as<double>(), nx, ny);
      const YAML::Node c = f["coefficients"];
      if (!c.IsSequence() || c.size() != r.field.coefficients().size())
        throw Error(path, "the seam field has the wrong number of coefficients");
      for (size_t i = 0; i < c.size(); ++i) r.field.coefficients()[i] = c[i].as<double>();
    }
    std::vector<Eigen::Vector2d> hull;
    for (const auto& p : root["footprint"]["hull"]) hull.emplace_back(p[0].as<double>(), p[1].as<double>());
    r.footprint = Footprint::from_polygon(hull);
    return r;
  } catch (const YAML::Exception& e) {
    throw Error(path, std::string("malformed fusion report: ") + e.what());
  }
}

void write_report(const std::string& path, const FusionResult& r, const ReportExtras& extras) {
  AtomicFile af(path);
  {
    std::ofstream os(af.temp_path());
    if (!os) throw Error(path, "cannot write the report");
    os << report_json(r, extras);
    if (!os) throw Error(path, "writing the report failed");
  }
  af.commit();
}

}  // namespace terraseg::fusion
