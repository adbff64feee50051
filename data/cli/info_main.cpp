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
#include "data/core/json.hpp"
#include "data/io/io.hpp"
#include "data/io/ply_io.hpp"

using namespace terraseg;

namespace {

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}
Json vec(const Eigen::Vector3d& v) { return Json{v[0], v[1], v[2]}; }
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


// The --json document: the same keys, in the same order, as the text report.
Json info_json(const std::string& file, const CloudHeader& h, const Stats& s, uint64_t faces) {
  const PointCloud& proto = h.prototype;
  const Crs& crs = h.crs;
  Json j;
  j["file"] = file;
  j["format"] = to_string(h.format);
  j["version"] = h.version;
  j["point_format"] = h.point_format;
  j["point_count"] = s.points;
  j["header_point_count"] = h.point_count;
  j["bounds"] = s.points ? Json{{"min", vec(s.min)}, {"max", vec(s.max)}} : Json();
  if (h.format == FileFormat::las) {
    j["header_bounds"] = Json{{"min", vec(h.min)}, {"max", vec(h.max)}};
    j["scale"] = vec(proto.las.scale);
    j["offset"] = vec(proto.las.offset);
    j["global_encoding"] = proto.las.global_encoding;
    j["system_identifier"] = proto.las.system_identifier;
    j["generating_software"] = proto.las.generating_software;
  }
  j["crs"] = crs_json(crs);
  Json& classes = j["classes"] = Json::object();
  for (int c = 0; c < 256; ++c)
    if (s.classes[c]) classes[std::to_string(c)] = s.classes[c];
  j["has_classification"] = h.has_classification;
  j["rgb"] = Json{{"present", h.has_rgb}, {"nonzero", s.rgb_nonzero}, {"max", s.rgb_max}};
  j["nir"] = Json{{"present", h.has_nir}, {"nonzero", s.nir_nonzero}};
  j["intensity"] = h.has_intensity;
  j["gps_time"] = h.has_gps_time;
  Json& extra = j["extra_dims"] = Json::array();
  for (const auto& e : proto.extra) extra.push_back(Json{{"name", e.name}, {"las_type", int(e.las_type)}});
  Json& vlrs = j["vlrs"] = Json::array();
  for (const LasVlr& v : proto.las.vlrs)
    vlrs.push_back(Json{{"user_id", v.user_id}, {"record_id", v.record_id}, {"length", v.data.size()},
                        {"extended", v.extended}});
  j["faces"] = faces;
  return j;
}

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
      o << json_text(info_json(file, h, s, faces));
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
      o << "crs:           " << describe(crs) << "\n";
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
