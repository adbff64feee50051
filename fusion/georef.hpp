// Coarse alignment by georeference: PROJ transforms coordinates from one CRS
// into another (the city's projected CRS by default). An input without a CRS
// is taken to be in the target frame already, shifted by an explicit offset.
#pragma once
#include <Eigen/Core>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "data/core/config.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg::fusion {

struct GeorefConfig {
  std::string target_crs;  // "" = the city's CRS; else anything PROJ understands ("EPSG:2154", WKT)
  std::vector<double> uav_offset{0, 0, 0};   // added to UAV coordinates (after reprojection, or instead of it)
  std::vector<double> city_offset{0, 0, 0};  // added to city coordinates
  template <class V>
  void visit(V& v) {
    auto three = [](const std::vector<double>& o) {
      return o.size() == 3 ? std::string() : std::string("must have 3 entries [dx, dy, dz]");
    };
    v("target_crs", target_crs, "CRS both inputs are transformed into (\"\" = the city's CRS)");
    v("uav_offset", uav_offset, "[dx, dy, dz] metres added to UAV coordinates (the way to place a UAV cloud without CRS)",
      config::Check<std::vector<double>>(three));
    v("city_offset", city_offset, "[dx, dy, dz] metres added to city coordinates", config::Check<std::vector<double>>(three));
  }
};

// PROJ's text for a CRS: "EPSG:<code>" when known, else its WKT; "" when none.
std::string crs_definition(const Crs& crs);
// PROJ's text for a CRS with its heights: "EPSG:<h>+<v>" for a compound CRS
// with codes, the WKT of a compound CRS without, the horizontal CRS promoted
// to 3D for ellipsoidal heights; "" when the CRS names no usable vertical part.
std::string crs_definition_3d(const Crs& crs);

// How one input is brought into the target CRS: 3D (heights transformed
// between vertical datums, e.g. WGS 84 ellipsoidal -> EGM96) when both CRSs
// name a vertical datum and the two differ; else 2D, heights unchanged, and
// `note` says why. from/to are "" when either input has no CRS (identity).
struct GeorefPlan {
  std::string from, to;
  bool vertical = false;
  std::string note;
};
GeorefPlan plan_georef(const Crs& from, const Crs& to);

// A PROJ transformation between two CRSs (identity when they are the same or
// when either is missing). Safe to call from several threads (calls are serialised).
class Georef {
 public:
  // Throws terraseg::Error(where, ...) when PROJ cannot build a transformation.
  Georef(const std::string& from_def, const std::string& to_def, const std::string& where);
  ~Georef();
  Georef(const Georef&) = delete;
  Georef& operator=(const Georef&) = delete;

  bool identity() const { return pj_ == nullptr; }
  // True when the transformation relates heights (both CRSs 3D or compound).
  bool vertical() const { return vertical_; }
  // Transforms world coordinates in place; throws when a result is not finite.
  void transform(std::vector<Eigen::Vector3d>& pts) const;
  Eigen::Vector3d transform(const Eigen::Vector3d& p) const;
  const std::string& description() const { return description_; }

 private:
  void* ctx_ = nullptr;  // PJ_CONTEXT*
  void* pj_ = nullptr;   // PJ*
  std::string where_, description_;
  bool vertical_ = false;
  mutable std::mutex mutex_;
};

// Builds a Crs for a definition ("EPSG:2154", "EPSG:2154+5720" or WKT), filling
// wkt/epsg/name, the vertical part and the geographic flag via PROJ.
Crs crs_from_definition(const std::string& def, const std::string& where);

}  // namespace terraseg::fusion
