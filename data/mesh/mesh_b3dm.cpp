#include "data/mesh/mesh_b3dm.hpp"

#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>

#include "data/core/error.hpp"
#include "data/core/log.hpp"
#include "data/mesh/mesh_gltf.hpp"

namespace fs = std::filesystem;

namespace terraseg {

namespace {

std::vector<uint8_t> slurp(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw Error(path, "file not found or unreadable");
  return std::vector<uint8_t>((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

uint32_t u32(const uint8_t* p) {
  uint32_t v;
  std::memcpy(&v, p, 4);
  return v;
}

// JSON through yaml-cpp (JSON is a YAML 1.2 flow document). Raw tabs are
// invalid inside JSON strings, so turning them into spaces is lossless and
// keeps yaml-cpp happy with tab-indented files.
YAML::Node parse_json(std::string text, const std::string& name, const std::string& what) {
  std::replace(text.begin(), text.end(), '\t', ' ');
  while (!text.empty() && (text.back() == '\0' || text.back() == ' ')) text.pop_back();  // b3dm padding
  if (text.empty()) return YAML::Node();
  try {
    return YAML::Load(text);
  } catch (const YAML::Exception& e) {
    throw Error(name, what + " is not valid JSON: " + e.msg);
  }
}

std::string printable_magic(const uint8_t* p) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    char c = char(p[i]);
    if (c >= 32 && c < 127) {
      s += c;
    } else {
      char b[8];
      std::snprintf(b, sizeof b, "\\x%02x", p[i]);
      s += b;
    }
  }
  return s;
}

}  // namespace

B3dmInfo parse_b3dm(const uint8_t* d, size_t size, const std::string& name) {
  if (size < 4) throw Error(name, "not a b3dm tile: file is " + std::to_string(size) + " bytes");
  if (std::memcmp(d, "b3dm", 4) != 0)
    throw Error(name, "not a b3dm tile: magic is '" + printable_magic(d) + "', expected 'b3dm'");
  if (size < 20) throw Error(name, "truncated b3dm header (" + std::to_string(size) + " bytes)");
  B3dmInfo info;
  info.version = u32(d + 4);
  if (info.version != 1) throw Error(name, "unsupported b3dm version " + std::to_string(info.version));
  info.byte_length = u32(d + 8);
  if (info.byte_length > size)
    throw Error(name, "truncated b3dm: header says " + std::to_string(info.byte_length) + " bytes, file has " +
                          std::to_string(size));
  if (size < 28) throw Error(name, "truncated b3dm header (" + std::to_string(size) + " bytes)");
  uint32_t ftj = u32(d + 12), ftb = u32(d + 16), btj = u32(d + 20), btb = u32(d + 24);
  size_t offset = 28;
  // Legacy headers, detected as Cesium does: a length >= 0x22000000 is really
  // the start of the GLB ('glTF' read as a little-endian uint32 is 0x46546c67).
  if (btj >= 570425344u) {  // [magic version byteLength batchLength batchTableByteLength]
    offset = 20;
    info.batch_length = ftj;
    btj = ftb;
    btb = 0;
    ftj = ftb = 0;
    info.legacy_header = true;
  } else if (btb >= 570425344u) {  // [magic version byteLength btJSON btBinary batchLength]
    offset = 24;
    info.batch_length = btj;
    btj = ftj;
    btb = ftb;
    ftj = ftb = 0;
    info.legacy_header = true;
  }
  const uint64_t tables = uint64_t(ftj) + ftb + btj + btb;
  if (offset + tables > info.byte_length) throw Error(name, "truncated b3dm: tables run past the end of the tile");
  const uint8_t* ft = d + offset;
  info.feature_table_json.assign(reinterpret_cast<const char*>(ft), ftj);
  const uint8_t* ft_bin = ft + ftj;
  info.batch_table_json.assign(reinterpret_cast<const char*>(ft_bin + ftb), btj);
  info.glb_offset = offset + size_t(tables);
  info.glb_length = info.byte_length - info.glb_offset;
  if (info.glb_length < 12) throw Error(name, "b3dm holds no GLB payload");
  if (!info.feature_table_json.empty()) {
    YAML::Node j = parse_json(info.feature_table_json, name, "b3dm feature table");
    if (j && j.IsMap()) {
      if (j["BATCH_LENGTH"]) {
        try {
          info.batch_length = j["BATCH_LENGTH"].as<uint32_t>();
        } catch (const YAML::Exception&) {
          throw Error(name, "b3dm feature table: BATCH_LENGTH is not an integer");
        }
      }
      if (YAML::Node r = j["RTC_CENTER"]) {
        try {
          if (r.IsSequence() && r.size() == 3) {
            for (int k = 0; k < 3; ++k) info.rtc_center[k] = r[k].as<double>();
          } else if (r.IsMap() && r["byteOffset"]) {
            uint32_t bo = r["byteOffset"].as<uint32_t>();
            if (uint64_t(bo) + 12 > ftb) throw Error(name, "b3dm feature table: RTC_CENTER byteOffset out of range");
            for (int k = 0; k < 3; ++k) {
              float v;
              std::memcpy(&v, ft_bin + bo + 4 * k, 4);
              info.rtc_center[k] = v;
            }
          } else {
            throw Error(name, "b3dm feature table: RTC_CENTER must be [x, y, z] or {byteOffset}");
          }
        } catch (const YAML::Exception&) {
          throw Error(name, "b3dm feature table: RTC_CENTER is not numeric");
        }
        info.has_rtc_center = true;
      }
    }
  }
  if (std::memcmp(d + info.glb_offset, "glTF", 4) != 0)
    throw Error(name, "b3dm payload is not a GLB (magic '" + printable_magic(d + info.glb_offset) + "')");
  return info;
}

namespace {
Mesh read_b3dm_raw(const std::string& path, const MeshReadOptions& opt, B3dmInfo* out_info) {
  auto bytes = slurp(path);
  B3dmInfo info = parse_b3dm(bytes.data(), bytes.size(), path);
  std::string dir = fs::path(path).parent_path().string();
  if (dir.empty()) dir = ".";
  MeshReadOptions o = opt;
  o.gltf_y_up_to_z_up = true;  // 3D Tiles 1.0: glTF is y-up inside a z-up tileset
  Mesh m = read_glb_memory(bytes.data() + info.glb_offset, info.glb_length, path, dir, o);
  if (info.has_rtc_center) m.origin += info.rtc_center;
  if (out_info) *out_info = info;
  return m;
}

void geodetic(const Eigen::Vector3d& p, double& lat, double& lon, double& h) {
  const double a = 6378137.0, f = 1.0 / 298.257223563, e2 = f * (2 - f);
  lon = std::atan2(p.y(), p.x());
  const double r = std::hypot(p.x(), p.y());
  lat = std::atan2(p.z(), r * (1 - e2));
  for (int i = 0; i < 10; ++i) {
    double s = std::sin(lat), N = a / std::sqrt(1 - e2 * s * s);
    h = r / std::cos(lat) - N;
    lat = std::atan2(p.z(), r * (1 - e2 * N / (N + h)));
  }
  double s = std::sin(lat), N = a / std::sqrt(1 - e2 * s * s);
  h = r / std::cos(lat) - N;
}
}  // namespace

bool ecef_to_local_enu(Mesh& mesh) {
  if (mesh.vertices.empty()) return false;
  Eigen::Vector3d lo, hi;
  mesh.bounds(lo, hi);
  const Eigen::Vector3d c = (lo + hi) * 0.5;
  const double r = c.norm();
  if (r < 6.2e6 || r > 6.5e6) return false;
  double lat, lon, h;
  geodetic(c, lat, lon, h);
  Eigen::Matrix3d R;
  R << -std::sin(lon), std::cos(lon), 0,                                      //
      -std::sin(lat) * std::cos(lon), -std::sin(lat) * std::sin(lon), std::cos(lat),  //
      std::cos(lat) * std::cos(lon), std::cos(lat) * std::sin(lon), std::sin(lat);
  Eigen::Affine3d T = Eigen::Affine3d::Identity();
  T.linear() = R;
  T.translation() = -R * c;
  mesh.transform(T);
  char buf[160];
  std::snprintf(buf, sizeof buf, "local ENU (metres) at lat %.8f lon %.8f h %.3f (WGS84, from ECEF)", lat * 180 / M_PI,
                lon * 180 / M_PI, h);
  mesh.crs = Crs();
  mesh.crs.name = buf;
  return true;
}

Mesh read_b3dm_file(const std::string& path, const MeshReadOptions& opt, B3dmInfo* info) {
  Mesh m = read_b3dm_raw(path, opt, info);
  if (opt.tileset_frame == "enu") ecef_to_local_enu(m);
  return m;
}

// ---------------------------------------------------------------- tileset.json
namespace {
Eigen::Matrix4d tile_matrix(const YAML::Node& t, const std::string& name) {
  Eigen::Matrix4d M = Eigen::Matrix4d::Identity();
  if (!t || !t["transform"]) return M;
  const YAML::Node& a = t["transform"];
  if (!a.IsSequence() || a.size() != 16) throw Error(name, "tile transform must have 16 numbers");
  try {
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r) M(r, c) = a[c * 4 + r].as<double>();
  } catch (const YAML::Exception&) {
    throw Error(name, "tile transform is not numeric");
  }
  return M;
}

std::string content_uri(const YAML::Node& tile) {
  YAML::Node c = tile["content"];
  if (!c || !c.IsMap()) return "";
  if (c["uri"]) return c["uri"].as<std::string>();
  if (c["url"]) return c["url"].as<std::string>();
  return "";
}

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char ch) { return char(std::tolower(ch)); });
  return s;
}

void collect(const std::string& tileset_path, const MeshReadOptions& opt, const Eigen::Matrix4d& parent_T,
             int depth_base, std::vector<SelectedTile>& out, int nesting) {
  if (nesting > 16) throw Error(tileset_path, "external tilesets nested too deeply (cycle?)");
  std::ifstream f(tileset_path, std::ios::binary);
  if (!f) throw Error(tileset_path, "tileset not found or unreadable");
  std::string text((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  YAML::Node js = parse_json(text, tileset_path, "tileset");
  if (!js || !js.IsMap() || !js["root"] || !js["root"].IsMap())
    throw Error(tileset_path, "not a 3D Tiles tileset (no 'root' tile)");
  const fs::path dir = fs::path(tileset_path).parent_path();
  std::function<void(const YAML::Node&, const Eigen::Matrix4d&, const std::string&, int)> visit =
      [&](const YAML::Node& tile, const Eigen::Matrix4d& P, const std::string& parent_refine, int depth) {
        if (depth > 64) throw Error(tileset_path, "tile tree deeper than 64 levels");
        const Eigen::Matrix4d T = P * tile_matrix(tile, tileset_path);
        std::string refine = tile["refine"] ? lower(tile["refine"].as<std::string>()) : parent_refine;
        double ge = 0;
        try {
          if (tile["geometricError"]) ge = tile["geometricError"].as<double>();
        } catch (const YAML::Exception&) {
          throw Error(tileset_path, "geometricError is not a number");
        }
        const YAML::Node children = tile["children"];
        const bool has_children = children && children.IsSequence() && children.size() > 0;
        const bool refine_here = has_children && ge > opt.tileset_max_geometric_error;
        std::string uri = content_uri(tile);
        if (!uri.empty() && uri.rfind("data:", 0) != 0) {
          size_t q = uri.find('?');
          if (q != std::string::npos) uri = uri.substr(0, q);
          const std::string path = (dir / uri).lexically_normal().string();
          const std::string ext = lower(fs::path(uri).extension().string());
          if (ext == ".json") {
            collect(path, opt, T, depth + 1, out, nesting + 1);
          } else if (!refine_here || refine == "add") {
            out.push_back({path, T, ge, depth});
          }
        }
        if (refine_here)
          for (const auto& c : children) visit(c, T, refine, depth + 1);
      };
  visit(js["root"], parent_T, "replace", depth_base);
}
}  // namespace

std::vector<SelectedTile> select_tiles(const std::string& tileset_path, const MeshReadOptions& opt) {
  std::vector<SelectedTile> out;
  collect(tileset_path, opt, Eigen::Matrix4d::Identity(), 0, out, 0);
  return out;
}

Mesh read_tileset(const std::string& tileset_path, const MeshReadOptions& opt) {
  auto tiles = select_tiles(tileset_path, opt);
  Mesh all;
  size_t skipped = 0;
  for (const auto& t : tiles) {
    const std::string ext = lower(fs::path(t.content_path).extension().string());
    Mesh m;
    if (ext == ".b3dm") {
      m = read_b3dm_raw(t.content_path, opt, nullptr);
    } else if (ext == ".glb" || ext == ".gltf") {
      MeshReadOptions o = opt;
      o.gltf_y_up_to_z_up = true;
      m = read_gltf_file(t.content_path, o);
    } else {
      ++skipped;  // pnts, i3dm, cmpt: no triangles we read
      continue;
    }
    m.transform(Eigen::Affine3d(t.transform));
    all.append(m);
  }
  if (skipped) log::warn(tileset_path + ": skipped " + std::to_string(skipped) + " tile(s) with non-mesh content");
  if (all.faces.empty())
    throw Error(tileset_path, "no mesh content selected at geometric error " +
                                  std::to_string(opt.tileset_max_geometric_error));
  log::info(tileset_path + ": " + std::to_string(tiles.size() - skipped) + " tile(s), " +
            std::to_string(all.faces.size()) + " faces");
  if (opt.tileset_frame == "enu") ecef_to_local_enu(all);
  return all;
}

}  // namespace terraseg
