#include "data/io/io.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "data/core/error.hpp"
#include "data/io/las_io.hpp"
#include "data/io/ply_io.hpp"

namespace terraseg {

const char* to_string(FileFormat f) {
  switch (f) {
    case FileFormat::las: return "las";
    case FileFormat::laz: return "laz";
    case FileFormat::ply: return "ply";
    case FileFormat::obj: return "obj";
    case FileFormat::gltf: return "gltf";
    case FileFormat::glb: return "glb";
    case FileFormat::b3dm: return "b3dm";
    case FileFormat::tileset: return "tileset";
    default: return "unknown";
  }
}

bool is_mesh_format(FileFormat f) {
  return f == FileFormat::obj || f == FileFormat::gltf || f == FileFormat::glb || f == FileFormat::b3dm ||
         f == FileFormat::tileset;
}

namespace {
std::string ext_of(const std::string& path) {
  std::string e = std::filesystem::path(path).extension().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
std::string fname_of(const std::string& path) {
  std::string e = std::filesystem::path(path).filename().string();
  for (auto& c : e) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return e;
}
FileFormat by_extension(const std::string& path) {
  const std::string e = ext_of(path);
  if (e == ".las") return FileFormat::las;
  if (e == ".laz") return FileFormat::laz;
  if (e == ".ply") return FileFormat::ply;
  if (e == ".obj") return FileFormat::obj;
  if (e == ".gltf") return FileFormat::gltf;
  if (e == ".glb") return FileFormat::glb;
  if (e == ".b3dm") return FileFormat::b3dm;
  if (e == ".json") return FileFormat::tileset;
  return FileFormat::unknown;
}
}  // namespace

FileFormat detect_format(const std::string& path) {
  uint8_t b[128] = {0};
  size_t n = 0;
  struct stat sb;
  if (stat(path.c_str(), &sb) == 0 && S_ISREG(sb.st_mode)) {
    if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
      n = std::fread(b, 1, sizeof b, f);
      std::fclose(f);
    }
  }
  const FileFormat ext = by_extension(path);
  if (n >= 4 && std::memcmp(b, "LASF", 4) == 0) {
    if (ext == FileFormat::laz || (n > 104 && (b[104] & 0xC0))) return FileFormat::laz;
    return FileFormat::las;
  }
  if (n >= 3 && std::memcmp(b, "ply", 3) == 0 && (n == 3 || b[3] == '\n' || b[3] == '\r')) return FileFormat::ply;
  if (n >= 4 && std::memcmp(b, "glTF", 4) == 0) return FileFormat::glb;
  if (n >= 4 && std::memcmp(b, "b3dm", 4) == 0) return FileFormat::b3dm;
  if (ext == FileFormat::tileset && fname_of(path).find("tileset") == std::string::npos) {
    // A .json that is not named tileset*: look for the 3D Tiles root key.
    std::string s(reinterpret_cast<const char*>(b), n);
    if (s.find("\"asset\"") != std::string::npos || s.find("\"root\"") != std::string::npos) return FileFormat::tileset;
    return FileFormat::unknown;
  }
  return ext;
}

MeshInputHandlers& mesh_handlers() {
  static MeshInputHandlers h;
  return h;
}

void set_mesh_input_handlers(const MeshInputHandlers& h) { mesh_handlers() = h; }
const MeshInputHandlers& mesh_input_handlers() { return mesh_handlers(); }

namespace {
// A mesh: OBJ, glTF/GLB, b3dm, tileset.json, or a PLY whose header declares faces.
bool is_mesh_input(FileFormat f, const std::string& path) {
  return is_mesh_format(f) || (f == FileFormat::ply && ply::has_faces(path));
}
const MeshInputHandlers& mesh_handlers_for(const std::string& path) {
  const MeshInputHandlers& h = mesh_handlers();
  if (!h.open || !h.read)
    throw Error(path, "is a mesh, and this binary reads point clouds only (sample it to points with terraseg-mesh-sample)");
  return h;
}
void check_exists(const std::string& path) {
  struct stat sb;
  if (stat(path.c_str(), &sb) != 0) throw Error(path, "file not found");
}
[[noreturn]] void unknown_format(const std::string& path) {
  throw Error(path, "unknown file format (expected LAS or PLY; checked the magic bytes and the extension)");
}
}  // namespace

std::unique_ptr<PointReader> open_reader(const std::string& path) {
  check_exists(path);
  const FileFormat f = detect_format(path);
  if (f == FileFormat::las || f == FileFormat::laz) return las::open_las_reader(path);
  if (is_mesh_input(f, path)) return mesh_handlers_for(path).open(path);
  if (f == FileFormat::ply) return ply::open_ply_reader(path, true);
  unknown_format(path);
}

PointCloud read_cloud(const std::string& path, const ReadOptions& opt) {
  check_exists(path);
  const FileFormat f = detect_format(path);
  PointCloud c;
  if (f == FileFormat::las || f == FileFormat::laz)
    c = las::read_las(path);
  else if (is_mesh_input(f, path))  // sampled with the process-wide options (--mesh-config)
    c = mesh_handlers_for(path).read(path);
  else if (f == FileFormat::ply)
    c = ply::read_ply(path);
  else
    unknown_format(path);
  if (opt.to_metres) convert_to_metres(c);
  return c;
}

std::unique_ptr<PointWriter> open_writer(const std::string& path, const PointCloud& prototype,
                                         const WriteOptions& opt) {
  const std::string e = ext_of(path);
  if (e == ".las" || e == ".laz") return las::open_las_writer(path, prototype, opt);
  if (e == ".ply") return ply::open_ply_writer(path, prototype, opt, -1);
  throw Error(path, "cannot write '" + e + "' point files (use .las, .laz or .ply)");
}

void write_cloud(const PointCloud& cloud, const std::string& path, const WriteOptions& opt) {
  cloud.validate(path);
  const std::string e = ext_of(path);
  std::unique_ptr<PointWriter> w;
  if (e == ".ply")
    w = ply::open_ply_writer(path, cloud, opt, static_cast<int64_t>(cloud.size()));
  else
    w = open_writer(path, cloud, opt);
  w->write(cloud);
  w->close();
}

void convert_to_metres(PointCloud& c) {
  const double fh = metres_per_unit(c.crs.horizontal_units);
  const double fv = metres_per_unit(c.crs.vertical_units);
  if (fh == 1.0 && fv == 1.0) return;
  const double f[3] = {fh, fh, fv};
  for (int a = 0; a < 3; ++a) c.origin[a] *= f[a];
  for (auto& p : c.xyz) {
    p.x() = static_cast<float>(p.x() * fh);
    p.y() = static_cast<float>(p.y() * fh);
    p.z() = static_cast<float>(p.z() * fv);
  }
  if (c.las.valid) {
    // Same integer grid, expressed in metres: X_int stays, scale/offset scale.
    for (int a = 0; a < 3; ++a) {
      c.las.scale[a] *= f[a];
      c.las.offset[a] *= f[a];
    }
    // The CRS records describe the feet-based system: drop them.
    c.las.vlrs.erase(std::remove_if(c.las.vlrs.begin(), c.las.vlrs.end(),
                                    [](const LasVlr& v) { return v.user_id == "LASF_Projection" || v.record_id == 2112; }),
                     c.las.vlrs.end());
  }
  if (!c.crs.name.empty()) c.crs.name += " (converted to metres)";
  c.crs.wkt.clear();
  c.crs.epsg = 0;
  c.crs.horizontal_units = LinearUnit::metre;
  c.crs.vertical_units = LinearUnit::metre;
}

}  // namespace terraseg
