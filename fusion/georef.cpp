#include "fusion/georef.hpp"

#include <proj.h>
#include <proj_experimental.h>

#include <cmath>

#include "data/core/error.hpp"

namespace terraseg::fusion {

std::string crs_definition(const Crs& crs) {
  if (crs.epsg > 0) return "EPSG:" + std::to_string(crs.epsg);
  return crs.wkt;
}

namespace {

// A PROJ context and object that clean up after themselves.
struct Ctx {
  PJ_CONTEXT* c = proj_context_create();
  Ctx() { proj_log_level(c, PJ_LOG_NONE); }
  ~Ctx() { proj_context_destroy(c); }
};
struct Obj {
  PJ* p = nullptr;
  ~Obj() {
    if (p) proj_destroy(p);
  }
};
std::string name_of(PJ* p) {
  const char* n = p ? proj_get_name(p) : nullptr;
  return n ? n : "?";
}
int epsg_of(PJ* p) {
  const char* auth = p ? proj_get_id_auth_name(p, 0) : nullptr;
  const char* code = p ? proj_get_id_code(p, 0) : nullptr;
  return auth && code && std::string(auth) == "EPSG" ? std::atoi(code) : 0;
}

// Axes of a CRS: 3 for compound and 3D CRSs, 2 for horizontal ones.
int axis_count(PJ_CONTEXT* ctx, PJ* crs) {
  const PJ_TYPE t = proj_get_type(crs);
  if (t == PJ_TYPE_COMPOUND_CRS) return 3;
  if (t == PJ_TYPE_BOUND_CRS) {
    Obj b{proj_get_source_crs(ctx, crs)};
    return b.p ? axis_count(ctx, b.p) : 2;
  }
  Obj cs{proj_crs_get_coordinate_system(ctx, crs)};
  return cs.p ? proj_cs_get_axis_count(ctx, cs.p) : 2;
}

// The grids an operation needs that PROJ cannot find ("'a', 'b'"); "" when none.
std::string missing_grids(PJ_CONTEXT* ctx, PJ* op) {
  std::string out;
  const int n = proj_coordoperation_get_grid_used_count(ctx, op);
  for (int k = 0; k < n; ++k) {
    const char *sn = nullptr, *fn = nullptr, *pn = nullptr, *url = nullptr;
    int direct = 0, open = 0, available = 0;
    proj_coordoperation_get_grid_used(ctx, op, k, &sn, &fn, &pn, &url, &direct, &open, &available);
    if (!available) out += (out.empty() ? "'" : ", '") + std::string(sn ? sn : "?") + "'";
  }
  return out;
}

// Heights between two 3D CRSs: PROJ falls back, silently, to a "ballpark"
// vertical transformation (no geoid correction) when the grid of the right one
// is missing. Refuse that: returns the error naming the grid, or saying that no
// transformation exists; "" when a complete one is available.
std::string check_height_transformation(PJ_CONTEXT* ctx, PJ* src, PJ* dst) {
  PJ_OPERATION_FACTORY_CONTEXT* f = proj_create_operation_factory_context(ctx, nullptr);
  proj_operation_factory_context_set_grid_availability_use(ctx, f, PROJ_GRID_AVAILABILITY_IGNORED);
  proj_operation_factory_context_set_spatial_criterion(ctx, f, PROJ_SPATIAL_CRITERION_PARTIAL_INTERSECTION);
  PJ_OBJ_LIST* ops = proj_create_operations(ctx, src, dst, f);
  proj_operation_factory_context_destroy(f);
  std::string missing, missing_op;
  bool usable = false;
  const int n = ops ? proj_list_get_count(ops) : 0;
  for (int i = 0; i < n && !usable; ++i) {
    Obj op{proj_list_get(ctx, ops, i)};
    if (!op.p || proj_coordoperation_has_ballpark_transformation(ctx, op.p)) continue;
    const std::string m = missing_grids(ctx, op.p);
    if (m.empty())
      usable = true;
    else if (missing.empty()) {
      missing = m;
      missing_op = name_of(op.p);
    }
  }
  if (ops) proj_list_destroy(ops);
  if (usable) return "";
  const char* paths = proj_info().searchpath;
  if (!missing.empty())
    return "the height grid " + missing + " needed for '" + missing_op + "' is not installed (PROJ searched " +
                           std::string(paths ? paths : "?") +
                           "); install Debian's proj-data or set PROJ_DATA to a folder that holds it";
  return "PROJ knows no transformation between the heights of '" + name_of(src) + "' and '" + name_of(dst) +
                         "' (vertical datums cannot be related)";
}

}  // namespace

std::string crs_definition_3d(const Crs& crs) {
  const std::string h = crs_definition(crs);
  if (h.empty() || !crs.has_vertical()) return "";
  Ctx ctx;
  if (crs.ellipsoidal_heights) {
    Obj o{proj_create(ctx.c, h.c_str())};
    if (!o.p) return "";
    if (axis_count(ctx.c, o.p) == 3) return h;
    Obj p3{proj_crs_promote_to_3D(ctx.c, nullptr, o.p)};
    const char* w = p3.p ? proj_as_wkt(ctx.c, p3.p, PJ_WKT2_2019, nullptr) : nullptr;
    return w ? w : "";
  }
  if (crs.epsg > 0 && crs.vertical_epsg > 0) return "EPSG:" + std::to_string(crs.epsg) + "+" + std::to_string(crs.vertical_epsg);
  if (crs.wkt.empty()) return "";
  Obj o{proj_create(ctx.c, crs.wkt.c_str())};
  return o.p && axis_count(ctx.c, o.p) == 3 ? crs.wkt : "";
}

GeorefPlan plan_georef(const Crs& from, const Crs& to) {
  GeorefPlan p;
  p.from = crs_definition(from);
  p.to = crs_definition(to);
  if (p.from.empty() || p.to.empty()) {
    p.from.clear();
    p.note = "heights unchanged: an input has no CRS";
    return p;
  }
  if (!from.has_vertical() || !to.has_vertical()) {
    p.note = "heights unchanged: the vertical datum of " + std::string(!from.has_vertical() ? "the source" : "the target") +
             " is unknown (" + describe(!from.has_vertical() ? from : to) + ")";
    return p;
  }
  const bool same = (from.vertical_epsg && from.vertical_epsg == to.vertical_epsg) ||
                    (from.ellipsoidal_heights && to.ellipsoidal_heights && p.from == p.to);
  if (same) {
    p.note = "heights unchanged: same vertical datum (" + describe_vertical(to) + ")";
    return p;
  }
  const std::string f3 = crs_definition_3d(from), t3 = crs_definition_3d(to);
  if (f3.empty() || t3.empty()) {
    p.note = "heights unchanged: PROJ cannot be given the vertical datum of " +
             describe(f3.empty() ? from : to) + " (no EPSG code, no compound WKT)";
    return p;
  }
  p.from = f3;
  p.to = t3;
  p.vertical = true;
  p.note = "heights transformed from " + describe_vertical(from) + " to " + describe_vertical(to);
  return p;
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
  vertical_ = axis_count(ctx, src) == 3 && axis_count(ctx, dst) == 3;
  if (vertical_) {
    const std::string why = check_height_transformation(ctx, src, dst);
    if (!why.empty()) fail(why);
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
  Ctx ctx;
  Obj p{proj_create(ctx.c, def.c_str())};
  if (!p.p) throw Error(where, "PROJ does not understand the CRS '" + def.substr(0, 80) + "'");
  const char* wkt = proj_as_wkt(ctx.c, p.p, PJ_WKT1_GDAL, nullptr);
  if (!wkt) wkt = proj_as_wkt(ctx.c, p.p, PJ_WKT2_2019, nullptr);
  if (wkt) crs.wkt = wkt;
  crs.name = name_of(p.p);
  crs.epsg = epsg_of(p.p);
  Obj horiz{proj_get_type(p.p) == PJ_TYPE_COMPOUND_CRS ? proj_crs_get_sub_crs(ctx.c, p.p, 0) : proj_clone(ctx.c, p.p)};
  if (proj_get_type(p.p) == PJ_TYPE_COMPOUND_CRS) {
    Obj vert{proj_crs_get_sub_crs(ctx.c, p.p, 1)};
    crs.vertical_name = name_of(vert.p);
    crs.vertical_epsg = epsg_of(vert.p);
    crs.epsg = epsg_of(horiz.p);
  } else if (horiz.p && axis_count(ctx.c, horiz.p) == 3 && proj_get_type(horiz.p) != PJ_TYPE_GEOCENTRIC_CRS) {
    crs.ellipsoidal_heights = true;
    crs.vertical_name = "ellipsoidal height";
  }
  const PJ_TYPE t = horiz.p ? proj_get_type(horiz.p) : PJ_TYPE_UNKNOWN;
  crs.geographic = t == PJ_TYPE_GEOGRAPHIC_2D_CRS || t == PJ_TYPE_GEOGRAPHIC_3D_CRS;
  return crs;
}

}  // namespace terraseg::fusion
