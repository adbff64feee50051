// terraseg-info FILE [--json]: what a point file holds, like `lasinfo` or
// `pdal info`: point count, version and point format, bounding box, CRS name,
// EPSG and units, class histogram, RGB/NIR presence, extra dimensions.
// The file is streamed in chunks (constant memory). A file with zero points
// is reported and the exit code is 1.
#include <cinttypes>
#include <cstdio>
#include <iostream>
#include <limits>
#include <sstream>

#include "data/cli/cli_util.hpp"
#include "data/io/io.hpp"
#include "data/io/ply_io.hpp"

using namespace terraseg;

namespace {

std::string json_str(const std::string& s) {
  std::string o = "\"";
  for (unsigned char c : s) {
    switch (c) {
      case '"': o += "\\\""; break;
      case '\\': o += "\\\\"; break;
      case '\n': o += "\\n"; break;
      case '\r': o += "\\r"; break;
      case '\t': o += "\\t"; break;
      default:
        if (c < 0x20) {
          char b[8];
          std::snprintf(b, sizeof b, "\\u%04x", c);
          o += b;
        } else {
          o += static_cast<char>(c);
        }
    }
  }
  return o + "\"";
}
std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
std::string vec(const Eigen::Vector3d& v) { return "[" + num(v[0]) + ", " + num(v[1]) + ", " + num(v[2]) + "]"; }
std::string fixed3(const Eigen::Vector3d& v, int prec) {
  char b[160];
  std::snprintf(b, sizeof b, "%.*f %.*f %.*f", prec, v[0], prec, v[1], prec, v[2]);
  return b;
}

struct Stats {
  uint64_t points = 0;
  uint64_t classes[256] = {0};
  Eigen::Vector3d min = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d max = Eigen::Vector3d::Constant(-std::numeric_limits<double>::infinity());
  bool rgb_nonzero = false, nir_nonzero = false;
  uint16_t rgb_max = 0;
};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"terraseg-info: point count, format, bounds, CRS, classes and colour of a LAS/LAZ/PLY file"};
  app.name("terraseg-info");
  std::string file;
  bool json = false, quiet = false;
  app.add_option("file", file, "LAS, LAZ or PLY file")->required();
  app.add_flag("--json", json, "machine-readable JSON on stdout");
  app.add_flag("--quiet,-q", quiet, "no progress on stderr");
  int rc = cli::parse(app, argc, argv);
  if (rc >= 0) return rc;
  return cli::run("terraseg-info", [&]() -> int {
    log::set_quiet(quiet);
    auto reader = open_reader(file);
    const CloudHeader& h = reader->header();
    uint64_t faces = 0;
    if (h.format == FileFormat::ply) faces = ply::ply_face_count(file);
    Stats s;
    PointCloud chunk;
    log::Progress prog("reading " + file, h.point_count);
    while (size_t n = reader->read(chunk, 1 << 20)) {
      for (size_t i = 0; i < n; ++i) {
        Eigen::Vector3d w = chunk.world(i);
        s.min = s.min.cwiseMin(w);
        s.max = s.max.cwiseMax(w);
      }
      for (uint8_t c : chunk.classification) ++s.classes[c];
      for (const auto& c : chunk.rgb) {
        uint16_t m = std::max(c[0], std::max(c[1], c[2]));
        if (m) s.rgb_nonzero = true;
        s.rgb_max = std::max(s.rgb_max, m);
      }
      for (uint16_t v : chunk.nir)
        if (v) s.nir_nonzero = true;
      s.points += n;
      prog.add(n);
    }
    prog.finish();
    const PointCloud& proto = h.prototype;
    const Crs& crs = h.crs;
    const bool las = h.format == FileFormat::las;

    std::ostringstream o;
    if (json) {
      o << "{\n";
      o << "  \"file\": " << json_str(file) << ",\n";
      o << "  \"format\": " << json_str(to_string(h.format)) << ",\n";
      o << "  \"version\": " << json_str(h.version) << ",\n";
      o << "  \"point_format\": " << h.point_format << ",\n";
      o << "  \"point_count\": " << s.points << ",\n";
      o << "  \"header_point_count\": " << h.point_count << ",\n";
      if (s.points)
        o << "  \"bounds\": {\"min\": " << vec(s.min) << ", \"max\": " << vec(s.max) << "},\n";
      else
        o << "  \"bounds\": null,\n";
      if (las) {
        o << "  \"header_bounds\": {\"min\": " << vec(h.min) << ", \"max\": " << vec(h.max) << "},\n";
        o << "  \"scale\": " << vec(proto.las.scale) << ",\n";
        o << "  \"offset\": " << vec(proto.las.offset) << ",\n";
        o << "  \"global_encoding\": " << proto.las.global_encoding << ",\n";
        o << "  \"system_identifier\": " << json_str(proto.las.system_identifier) << ",\n";
        o << "  \"generating_software\": " << json_str(proto.las.generating_software) << ",\n";
      }
      o << "  \"crs\": {\"name\": " << json_str(crs.name) << ", \"epsg\": " << crs.epsg
        << ", \"has_wkt\": " << (crs.wkt.empty() ? "false" : "true")
        << ", \"horizontal_units\": " << json_str(to_string(crs.horizontal_units))
        << ", \"vertical_units\": " << json_str(to_string(crs.vertical_units)) << "},\n";
      o << "  \"classes\": {";
      bool first = true;
      for (int c = 0; c < 256; ++c)
        if (s.classes[c]) {
          o << (first ? "" : ", ") << "\"" << c << "\": " << s.classes[c];
          first = false;
        }
      o << "},\n";
      o << "  \"has_classification\": " << (h.has_classification ? "true" : "false") << ",\n";
      o << "  \"rgb\": {\"present\": " << (h.has_rgb ? "true" : "false")
        << ", \"nonzero\": " << (s.rgb_nonzero ? "true" : "false") << ", \"max\": " << s.rgb_max << "},\n";
      o << "  \"nir\": {\"present\": " << (h.has_nir ? "true" : "false")
        << ", \"nonzero\": " << (s.nir_nonzero ? "true" : "false") << "},\n";
      o << "  \"intensity\": " << (h.has_intensity ? "true" : "false") << ",\n";
      o << "  \"gps_time\": " << (h.has_gps_time ? "true" : "false") << ",\n";
      o << "  \"extra_dims\": [";
      for (size_t k = 0; k < proto.extra.size(); ++k)
        o << (k ? ", " : "") << "{\"name\": " << json_str(proto.extra[k].name)
          << ", \"las_type\": " << int(proto.extra[k].las_type) << "}";
      o << "],\n";
      o << "  \"vlrs\": [";
      for (size_t k = 0; k < proto.las.vlrs.size(); ++k) {
        const LasVlr& v = proto.las.vlrs[k];
        o << (k ? ", " : "") << "{\"user_id\": " << json_str(v.user_id) << ", \"record_id\": " << v.record_id
          << ", \"length\": " << v.data.size() << ", \"extended\": " << (v.extended ? "true" : "false") << "}";
      }
      o << "],\n";
      o << "  \"faces\": " << faces << "\n";
      o << "}\n";
    } else {
      o << "file:          " << file << "\n";
      o << "format:        " << to_string(h.format) << " " << h.version;
      if (h.point_format >= 0) o << ", point format " << h.point_format;
      o << "\n";
      o << "points:        " << s.points << "\n";
      if (faces) o << "faces:         " << faces << " (mesh; read here as its vertices)\n";
      if (s.points) {
        o << "bounds min:    " << fixed3(s.min, 3) << "\n";
        o << "bounds max:    " << fixed3(s.max, 3) << "\n";
        o << "extent:        " << fixed3(s.max - s.min, 3) << "\n";
      }
      if (las) {
        o << "scale:         " << num(proto.las.scale[0]) << " " << num(proto.las.scale[1]) << " "
          << num(proto.las.scale[2]) << "\n";
        o << "offset:        " << fixed3(proto.las.offset, 3) << "\n";
      }
      o << "crs:           " << (crs.name.empty() ? std::string("(none)") : crs.name);
      if (crs.epsg) o << " (EPSG:" << crs.epsg << ")";
      o << "\n";
      o << "units:         horizontal " << to_string(crs.horizontal_units) << ", vertical "
        << to_string(crs.vertical_units) << "\n";
      o << "rgb:           "
        << (!h.has_rgb ? "absent" : s.rgb_nonzero ? "present" : "present, all zero") << "\n";
      if (h.has_nir) o << "nir:           " << (s.nir_nonzero ? "present" : "present, all zero") << "\n";
      o << "classes:       ";
      if (!h.has_classification) o << "(no classification)";
      bool first = true;
      for (int c = 0; c < 256; ++c)
        if (s.classes[c] && h.has_classification) {
          o << (first ? "" : ", ") << c << ": " << s.classes[c];
          first = false;
        }
      o << "\n";
      if (!proto.extra.empty()) {
        o << "extra dims:    ";
        for (size_t k = 0; k < proto.extra.size(); ++k) o << (k ? ", " : "") << proto.extra[k].name;
        o << "\n";
      }
      if (!proto.las.vlrs.empty()) {
        o << "records:       ";
        for (size_t k = 0; k < proto.las.vlrs.size(); ++k)
          o << (k ? ", " : "") << proto.las.vlrs[k].user_id << "/" << proto.las.vlrs[k].record_id;
        o << "\n";
      }
    }
    std::cout << o.str() << std::flush;
    if (s.points == 0) throw Error(file, "file has no points");
    return 0;
  });
}
