#include "data/core/point_cloud.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "data/core/error.hpp"

namespace terraseg {

const char* to_string(LinearUnit u) {
  switch (u) {
    case LinearUnit::metre: return "metre";
    case LinearUnit::foot_international: return "foot";
    case LinearUnit::foot_us: return "US survey foot";
    default: return "unknown";
  }
}

double metres_per_unit(LinearUnit u) {
  switch (u) {
    case LinearUnit::foot_international: return 0.3048;
    case LinearUnit::foot_us: return 1200.0 / 3937.0;
    default: return 1.0;
  }
}

std::string describe_vertical(const Crs& c) {
  if (c.ellipsoidal_heights) return "ellipsoidal heights";
  if (c.vertical_name.empty() && c.vertical_epsg == 0) return "unknown";
  std::string s = c.vertical_name.empty() ? "EPSG:" + std::to_string(c.vertical_epsg) : c.vertical_name;
  if (c.vertical_epsg && !c.vertical_name.empty()) s += " (EPSG:" + std::to_string(c.vertical_epsg) + ")";
  return s;
}

std::string describe(const Crs& c) {
  if (c.empty() && !c.has_vertical()) return "(none)";
  std::string s = c.name.empty() ? (c.epsg ? "EPSG:" + std::to_string(c.epsg) : std::string("unnamed CRS")) : c.name;
  const bool named_compound = !c.vertical_name.empty() && !c.name.empty() && c.name.find(c.vertical_name) != std::string::npos;
  std::string codes;
  if (c.epsg && s != "EPSG:" + std::to_string(c.epsg)) codes = "EPSG:" + std::to_string(c.epsg);
  if (named_compound && c.vertical_epsg) codes += (codes.empty() ? "EPSG:" : "+") + std::to_string(c.vertical_epsg);
  if (!codes.empty()) s += " (" + codes + ")";
  if (c.user_defined) s += " [user-defined GeoTIFF CRS, keys kept]";
  if (c.geographic) s += " [geographic, degrees]";
  const std::string v = describe_vertical(c);
  if (v == "unknown")
    s += " + vertical datum unknown";
  else if (!named_compound)
    s += " + " + v;
  return s;
}

bool PointCloud::rgb_nonzero() const {
  for (const auto& c : rgb)
    if (c[0] || c[1] || c[2]) return true;
  return false;
}

namespace {
template <class V>
void resize_if(V& v, size_t n) {
  if (!v.empty()) v.resize(n);
}
template <class V>
void reserve_if(V& v, size_t n) {
  if (!v.empty()) v.reserve(n);
}
template <class V>
void subset_col(const V& src, V& dst, const std::vector<size_t>& idx, size_t capacity) {
  if (src.empty()) return;
  dst.reserve(std::max(capacity, idx.size()));
  dst.resize(idx.size());
  for (size_t i = 0; i < idx.size(); ++i) dst[i] = src[idx[i]];
}
// Appends b to a where a has na entries (either may be absent).
template <class V>
void append_col(V& a, size_t na, const V& b, size_t nb) {
  if (a.empty() && b.empty()) return;
  if (a.empty()) a.resize(na);
  if (b.empty())
    a.resize(na + nb);
  else
    a.insert(a.end(), b.begin(), b.end());
}
template <class V>
void check_col(const V& v, size_t n, const char* name, const std::string& where) {
  if (!v.empty() && v.size() != n)
    throw Error(where, std::string("column '") + name + "' has " + std::to_string(v.size()) + " entries for " +
                           std::to_string(n) + " points");
}
}  // namespace

#define TERRASEG_FOR_EACH_COLUMN(X) \
  X(intensity)                      \
  X(classification)                 \
  X(return_number)                  \
  X(number_of_returns)              \
  X(flags)                          \
  X(user_data)                      \
  X(scan_angle)                     \
  X(point_source_id)                \
  X(gps_time)                       \
  X(rgb)                            \
  X(nir)                            \
  X(las_grid)

void PointCloud::resize(size_t n) {
  xyz.resize(n, Eigen::Vector3f::Zero());
#define X(c) resize_if(c, n);
  TERRASEG_FOR_EACH_COLUMN(X)
#undef X
  for (auto& e : extra) e.values.resize(n);
}

void PointCloud::reserve(size_t n) {
  xyz.reserve(n);
#define X(c) reserve_if(c, n);
  TERRASEG_FOR_EACH_COLUMN(X)
#undef X
  for (auto& e : extra) e.values.reserve(n);
}

bool PointCloud::las_grid_of(size_t i, std::array<int32_t, 3>& g) const {
  if (las_grid.empty() || !las.valid) return false;
  g = las_grid[i];
  for (int a = 0; a < 3; ++a) {
    const int64_t o = std::llround((origin[a] - las.offset[a]) / las.scale[a]);
    if (static_cast<float>((int64_t(g[a]) - o) * las.scale[a]) != xyz[i][a]) return false;
  }
  return true;
}

PointCloud PointCloud::empty_like() const {
  PointCloud out;
  out.origin = origin;
  out.crs = crs;
  out.las = las;
  // Extra dims keep their names and types; optional columns are empty
  // (with zero points, present and absent look alike).
  for (const auto& e : extra) {
    ExtraDim d = e;
    d.values.clear();
    out.extra.push_back(std::move(d));
  }
  return out;
}

PointCloud PointCloud::subset(const std::vector<size_t>& idx, size_t capacity) const {
  PointCloud out = empty_like();
  out.xyz.reserve(std::max(capacity, idx.size()));
  out.xyz.resize(idx.size());
  for (size_t i = 0; i < idx.size(); ++i) out.xyz[i] = xyz[idx[i]];
#define X(c) subset_col(c, out.c, idx, capacity);
  TERRASEG_FOR_EACH_COLUMN(X)
#undef X
  for (size_t k = 0; k < extra.size(); ++k) subset_col(extra[k].values, out.extra[k].values, idx, capacity);
  return out;
}

void PointCloud::append(const PointCloud& o) {
  const size_t na = size(), nb = o.size();
  Eigen::Vector3d shift = o.origin - origin;
  xyz.reserve(na + nb);
  for (const auto& p : o.xyz) xyz.push_back((p.cast<double>() + shift).cast<float>());
#define X(c) append_col(c, na, o.c, nb);
  TERRASEG_FOR_EACH_COLUMN(X)
#undef X
  for (auto& e : extra) {
    const ExtraDim* oe = o.find_extra(e.name);
    if (oe)
      e.values.insert(e.values.end(), oe->values.begin(), oe->values.end());
    else
      e.values.resize(na + nb, 0.0);
  }
  for (const auto& oe : o.extra) {
    if (find_extra(oe.name)) continue;
    ExtraDim d = oe;
    d.values.assign(na, 0.0);
    d.values.insert(d.values.end(), oe.values.begin(), oe.values.end());
    extra.push_back(std::move(d));
  }
  if (crs.empty()) crs = o.crs;
}

void PointCloud::set_origin(const Eigen::Vector3d& o) {
  Eigen::Vector3d shift = origin - o;
  for (auto& p : xyz) p = (p.cast<double>() + shift).cast<float>();
  origin = o;
}

void PointCloud::bounds(Eigen::Vector3d& mn, Eigen::Vector3d& mx) const {
  if (xyz.empty()) throw Error("point cloud", "no points");
  Eigen::Vector3f a = xyz[0], b = xyz[0];
  for (const auto& p : xyz) {
    a = a.cwiseMin(p);
    b = b.cwiseMax(p);
  }
  mn = origin + a.cast<double>();
  mx = origin + b.cast<double>();
}

ExtraDim* PointCloud::find_extra(const std::string& name) {
  for (auto& e : extra)
    if (e.name == name) return &e;
  return nullptr;
}
const ExtraDim* PointCloud::find_extra(const std::string& name) const {
  for (const auto& e : extra)
    if (e.name == name) return &e;
  return nullptr;
}

ExtraDim& PointCloud::add_extra(const std::string& name, uint8_t las_type, const std::string& description) {
  if (ExtraDim* e = find_extra(name)) return *e;
  ExtraDim d;
  d.name = name;
  d.las_type = las_type;
  d.description = description;
  d.values.assign(size(), 0.0);
  extra.push_back(std::move(d));
  return extra.back();
}

void PointCloud::validate(const std::string& where) const {
  const size_t n = size();
#define X(c) check_col(c, n, #c, where);
  TERRASEG_FOR_EACH_COLUMN(X)
#undef X
  for (const auto& e : extra) check_col(e.values, n, e.name.c_str(), where);
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(xyz[i].x()) || !std::isfinite(xyz[i].y()) || !std::isfinite(xyz[i].z()))
      throw Error(where, "point " + std::to_string(i) + " has a non-finite coordinate");
  if (!origin.allFinite()) throw Error(where, "non-finite origin");
}

}  // namespace terraseg
