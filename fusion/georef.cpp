#include "fusion/georef.hpp"

#include <proj.h>

#include <cmath>

#include "data/core/error.hpp"

namespace terraseg::fusion {

std::string crs_definition(const Crs& crs) {
  if (crs.epsg > 0) return "EPSG:" + std::to_string(crs.epsg);
  return crs.wkt;
}

Georef::Georef(const std::string& from_def, const std::string& to_def, const std::string& where) : where_(where) {
  if (from_def.empty() || to_def.empty() || from_def == to_def) {
    description_ = "identity";
    return;
  }
  PJ_CONTEXT* ctx = proj_context_create();
  proj_log_level(ctx, PJ_LOG_NONE);
  ctx_ = ctx;
  PJ* src = proj_create(ctx, from_def.c_str());
  PJ* dst = proj_create(ctx, to_def.c_str());
  auto fail = [&](const std::string& what) {
    if (src) proj_destroy(src);
    if (dst) proj_destroy(dst);
    proj_context_destroy(ctx);
    ctx_ = nullptr;
    throw Error(where, what);
  };
  if (!src) fail("PROJ does not understand the source CRS '" + from_def.substr(0, 80) + "'");
  if (!dst) fail("PROJ does not understand the target CRS '" + to_def.substr(0, 80) + "'");
  auto is_crs = [](PJ* p) {
    PJ_TYPE t = proj_get_type(p);
    return t == PJ_TYPE_GEOGRAPHIC_2D_CRS || t == PJ_TYPE_GEOGRAPHIC_3D_CRS || t == PJ_TYPE_GEOCENTRIC_CRS ||
           t == PJ_TYPE_PROJECTED_CRS || t == PJ_TYPE_COMPOUND_CRS || t == PJ_TYPE_BOUND_CRS ||
           t == PJ_TYPE_GEODETIC_CRS || t == PJ_TYPE_VERTICAL_CRS ||
           t == PJ_TYPE_ENGINEERING_CRS || t == PJ_TYPE_OTHER_CRS || t == PJ_TYPE_CRS;
  };
  if (!is_crs(src) || !is_crs(dst)) fail("a CRS definition is not a coordinate reference system");
  if (proj_is_equivalent_to(src, dst, PJ_COMP_EQUIVALENT_EXCEPT_AXIS_ORDER_GEOGCRS)) {
    proj_destroy(src);
    proj_destroy(dst);
    proj_context_destroy(ctx);
    ctx_ = nullptr;
    description_ = "identity (equivalent CRSs)";
    return;
  }
  PJ* op = proj_create_crs_to_crs_from_pj(ctx, src, dst, nullptr, nullptr);
  if (!op) {
    std::string n1 = proj_get_name(src) ? proj_get_name(src) : "?", n2 = proj_get_name(dst) ? proj_get_name(dst) : "?";
    fail("PROJ cannot relate the CRSs '" + n1 + "' and '" + n2 + "' (no transformation between them)");
  }
  PJ* norm = proj_normalize_for_visualization(ctx, op);
  proj_destroy(op);
  if (!norm) fail("PROJ could not normalise the axis order of the transformation");
  const char* name1 = proj_get_name(src);
  const char* name2 = proj_get_name(dst);
  description_ = std::string(name1 ? name1 : "?") + " -> " + (name2 ? name2 : "?");
  proj_destroy(src);
  proj_destroy(dst);
  pj_ = norm;
}

Georef::~Georef() {
  if (pj_) proj_destroy(static_cast<PJ*>(pj_));
  if (ctx_) proj_context_destroy(static_cast<PJ_CONTEXT*>(ctx_));
}

void Georef::transform(std::vector<Eigen::Vector3d>& pts) const {
  if (!pj_ || pts.empty()) return;
  std::lock_guard<std::mutex> lock(mutex_);  // PROJ objects must not be used by two threads at once
  double* base = pts[0].data();
  size_t stride = sizeof(Eigen::Vector3d);
  size_t n = pts.size();
  proj_trans_generic(static_cast<PJ*>(pj_), PJ_FWD, base, stride, n, base + 1, stride, n, base + 2, stride, n,
                     nullptr, 0, 0);
  for (const auto& p : pts)
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z()))
      throw Error(where_, "PROJ could not transform the coordinates into the target CRS (" + description_ +
                              "): the data lies outside the area where the CRSs can be related");
}

Eigen::Vector3d Georef::transform(const Eigen::Vector3d& p) const {
  if (!pj_) return p;
  std::vector<Eigen::Vector3d> v{p};
  transform(v);
  return v[0];
}

Crs crs_from_definition(const std::string& def, const std::string& where) {
  Crs crs;
  if (def.empty()) return crs;
  PJ_CONTEXT* ctx = proj_context_create();
  proj_log_level(ctx, PJ_LOG_NONE);
  PJ* p = proj_create(ctx, def.c_str());
  if (!p) {
    proj_context_destroy(ctx);
    throw Error(where, "PROJ does not understand the CRS '" + def.substr(0, 80) + "'");
  }
  const char* wkt = proj_as_wkt(ctx, p, PJ_WKT1_GDAL, nullptr);
  if (wkt) crs.wkt = wkt;
  const char* name = proj_get_name(p);
  if (name) crs.name = name;
  const char* auth = proj_get_id_auth_name(p, 0);
  const char* code = proj_get_id_code(p, 0);
  if (auth && code && std::string(auth) == "EPSG") crs.epsg = std::atoi(code);
  proj_destroy(p);
  proj_context_destroy(ctx);
  return crs;
}

}  // namespace terraseg::fusion
