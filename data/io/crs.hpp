// CRS records of LAS/PLY files: OGC WKT (LAS 1.4 LASF_Projection 2112, WKT1
// and WKT2, COMPD_CS / COMPOUNDCRS with a vertical part) and GeoTIFF keys
// (records 34735/34736/34737: ProjectedCSTypeGeoKey 3072, GeographicTypeGeoKey
// 2048, GTModelTypeGeoKey 1024, VerticalCSTypeGeoKey 4096, VerticalCitation
// 4097, linear units 3076 / 4099; user-defined 32767 codes keep their keys).
// No PROJ here (data/io links none): EPSG codes are recorded as read; fusion
// turns them into PROJ definitions (fusion/georef.hpp).
#pragma once
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/point_cloud.hpp"

namespace terraseg::las {

// CRS from a WKT text (garbage gives a CRS with only `wkt` set).
Crs crs_from_wkt(const std::string& wkt);
// From a file's VLRs: WKT (preferred when global_encoding bit 4 is set or
// no GeoTIFF keys exist), else the GeoTIFF keys; the vertical part from
// whichever names one.
Crs crs_from_vlrs(const std::vector<LasVlr>& vlrs, uint16_t global_encoding);
// The GeoTIFF records (34735/34736/34737) of a CRS read from GeoTIFF keys, for
// writers that have no WKT to write; empty when the CRS kept no keys.
std::vector<LasVlr> geotiff_vlrs(const Crs& crs);
// Throws Error(path, ...) when `crs` is geographic (longitude/latitude
// degrees): `tool` works in metres and says so in one line.
void require_metric_crs(const Crs& crs, const std::string& path, const std::string& tool);
// Linear unit of well-known feet-based EPSG codes (state plane ft etc.);
// LinearUnit::unknown when the code is not in the table.
LinearUnit unit_of_epsg(int epsg);
// Unit from a WKT/GeoTIFF unit name and/or metres-per-unit factor.
LinearUnit unit_from_name(const std::string& name, double factor);
// True for EPSG codes of geographic 3D CRSs (heights above the ellipsoid), e.g.
// 4979 WGS 84, 4937 ETRS89, and for the GeoTIFF 1.0 ellipsoid vertical codes 5001-5035.
bool is_ellipsoidal_height_code(int epsg);

}  // namespace terraseg::las
