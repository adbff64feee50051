// terraseg::PointCloud — the one in-memory point type.
//
// Positions are float, local to a double-precision `origin`, so that UTM or
// Lambert coordinates in the millions lose nothing: world = origin + local.
// Readers pick an origin near the data (snapped to the file's scale grid), so
// LAS coordinates round-trip exactly while |local| stays below ~8 km at mm
// scale. Compute in the local frame; convert only at I/O.
//
// Every attribute is a column that is either empty (absent) or has size().
#pragma once
#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

namespace terraseg {

enum class LinearUnit { metre, foot_international, foot_us, unknown };
const char* to_string(LinearUnit u);
// Metres per unit (1, 0.3048, 1200/3937); unknown -> 1.
double metres_per_unit(LinearUnit u);

// A coordinate reference system as read from a file: horizontal and, when the
// file says so, vertical (compound CRS). Parsed by data/io/crs.hpp; PROJ
// definitions are built from it in fusion/georef.hpp.
struct Crs {
  std::string wkt;          // OGC WKT (from a LAS WKT VLR or built from GeoTIFF keys); may be empty
  std::string name;         // human name, e.g. "RGF93 v1 / Lambert-93"; empty if unknown
  int epsg = 0;             // horizontal EPSG code when known, else 0
  LinearUnit horizontal_units = LinearUnit::metre;  // units of x/y as stored
  LinearUnit vertical_units = LinearUnit::metre;    // units of z as stored
  bool geographic = false;  // horizontal coordinates are longitude/latitude degrees
  // Vertical part: an orthometric datum (EPSG vertical CRS, e.g. 5773 EGM96
  // height), heights above the ellipsoid of the horizontal datum, or unknown.
  std::string vertical_name;        // e.g. "EGM96 height"; empty if unknown
  int vertical_epsg = 0;            // EPSG code of the vertical CRS, else 0
  bool ellipsoidal_heights = false;  // z is height above the ellipsoid (geographic 3D CRS, GeoTIFF ellipsoid code)
  // GeoTIFF user-defined (32767) horizontal CRS: no EPSG code; its raw keys are
  // kept below (and written back by the LAS writer when there is no WKT).
  bool user_defined = false;
  std::vector<uint8_t> geotiff_keys, geotiff_doubles, geotiff_ascii;  // records 34735 / 34736 / 34737 as read
  bool empty() const { return wkt.empty() && epsg == 0 && geotiff_keys.empty(); }
  bool has_vertical() const { return vertical_epsg != 0 || ellipsoidal_heights || !vertical_name.empty(); }
};
// One line for logs and reports: "RGF93 v1 / Lambert-93 (EPSG:2154) + NGF-IGN69 height (EPSG:5720)",
// "... + ellipsoidal heights", "... + vertical datum unknown", "(none)".
std::string describe(const Crs& crs);
// The vertical part alone: "EGM96 height (EPSG:5773)", "ellipsoidal heights", "unknown".
std::string describe_vertical(const Crs& crs);

// A per-point field the core type has no column for (LAS extra bytes, PLY
// properties). Values are stored unscaled (already multiplied by scale, plus offset).
struct ExtraDim {
  std::string name;
  std::string description;
  uint8_t las_type = 10;  // LAS extra-bytes data_type: 1 u8 2 i8 3 u16 4 i16 5 u32 6 i32 7 u64 8 i64 9 f32 10 f64
  double scale = 1.0;     // LAS scale/offset for integer types (1/0 = none)
  double offset = 0.0;
  std::vector<double> values;
};

// A LAS variable-length record (VLR or EVLR), carried through unchanged.
struct LasVlr {
  std::string user_id;    // up to 16 chars
  uint16_t record_id = 0;
  std::string description;  // up to 32 chars
  std::vector<uint8_t> data;
  bool extended = false;  // EVLR
};

// What a LAS file said about itself; writers reuse it so that a LAS->LAS
// round trip keeps version, point format, scale, offset and records.
struct LasHeaderInfo {
  uint8_t version_major = 1, version_minor = 4;
  uint8_t point_format = 6;
  Eigen::Vector3d scale{0.001, 0.001, 0.001};
  Eigen::Vector3d offset{0, 0, 0};
  std::string system_identifier = "terraseg";
  std::string generating_software = "terraseg";
  uint16_t file_source_id = 0, global_encoding = 0;
  uint16_t creation_day = 0, creation_year = 0;
  std::array<uint8_t, 16> project_guid{};
  std::vector<LasVlr> vlrs;  // all records except extra-bytes (rebuilt from `extra`) and LASzip
  bool valid = false;        // true when filled by the LAS reader
};

struct PointCloud {
  Eigen::Vector3d origin{0, 0, 0};
  std::vector<Eigen::Vector3f> xyz;  // local coordinates (world - origin), in the file's units

  // Optional columns: empty or size() entries.
  std::vector<uint16_t> intensity;
  std::vector<uint8_t> classification;   // ASPRS code (full 8 bits for LAS 1.4 formats 6-10)
  std::vector<uint8_t> return_number;
  std::vector<uint8_t> number_of_returns;
  std::vector<uint8_t> flags;            // bits 0-3 class flags (synthetic, keypoint, withheld, overlap),
                                         // bits 4-5 scanner channel, bit 6 scan direction, bit 7 edge of flight line
  std::vector<uint8_t> user_data;
  std::vector<int16_t> scan_angle;       // LAS 1.4 units (0.006 deg); formats 0-5 store degrees (rank) here as-is
  std::vector<uint16_t> point_source_id;
  std::vector<double> gps_time;
  std::vector<std::array<uint16_t, 3>> rgb;  // 16-bit colour as stored
  std::vector<uint16_t> nir;
  // The LAS reader's stored integers X/Y/Z. A LAS write with the same scale and offset
  // uses them for the points whose xyz they still give exactly (las_grid_of), so that
  // grids finer than float local coordinates (1e-5 over 1 km) survive byte for byte.
  std::vector<std::array<int32_t, 3>> las_grid;
  std::vector<ExtraDim> extra;

  Crs crs;
  LasHeaderInfo las;  // meaningful when read from LAS (las.valid)

  size_t size() const { return xyz.size(); }
  bool empty() const { return xyz.empty(); }
  bool has_rgb() const { return !rgb.empty(); }
  bool has_classification() const { return !classification.empty(); }
  // True when an RGB column exists and at least one value is non-zero
  // (some producers write the fields filled with zeros).
  bool rgb_nonzero() const;

  Eigen::Vector3d world(size_t i) const { return origin + xyz[i].cast<double>(); }
  // The stored LAS integers of point i when they still give xyz[i] exactly through
  // las.scale/offset and this origin (the reader's own conversion); false otherwise
  // (no grid column, moved points, another origin).
  bool las_grid_of(size_t i, std::array<int32_t, 3>& g) const;
  // Metres per stored unit horizontally / vertically (from crs).
  double xy_metres_per_unit() const { return metres_per_unit(crs.horizontal_units); }
  double z_metres_per_unit() const { return metres_per_unit(crs.vertical_units); }

  // Resize every present column to n (new entries zero); xyz always.
  void resize(size_t n);
  void reserve(size_t n);
  // Copy of the points at `indices`, all columns, same origin/CRS/header.
  // `capacity`: room reserved in every column (say, for an append to follow).
  PointCloud subset(const std::vector<size_t>& indices, size_t capacity = 0) const;
  // Appends `other` (re-expressed in this cloud's origin). Columns present in
  // either become present in both (missing entries zero). Extra dims by name.
  void append(const PointCloud& other);
  // Same points, same header and columns layout, zero points (for chunking).
  PointCloud empty_like() const;
  // Moves the origin (local coords are re-expressed) — no precision change of world coords
  // beyond float rounding of the new local values.
  void set_origin(const Eigen::Vector3d& new_origin);
  // Axis-aligned bounds in world coordinates; throws on empty cloud.
  void bounds(Eigen::Vector3d& min, Eigen::Vector3d& max) const;

  // Finds an extra dim by name, nullptr if absent.
  ExtraDim* find_extra(const std::string& name);
  const ExtraDim* find_extra(const std::string& name) const;
  // Adds (or returns existing) extra dim of `size()` zeros.
  ExtraDim& add_extra(const std::string& name, uint8_t las_type, const std::string& description = "");

  // Throws terraseg::Error(where, ...) if any column has a wrong length or a
  // coordinate is not finite.
  void validate(const std::string& where) const;
};

}  // namespace terraseg
