// Point-cloud I/O: LAS 1.0-1.4 and LAZ (formats 0-3, 6-8; LAZ decoded and
// encoded by data/io/laz_*, COPC read as ordinary LAZ) and PLY (ASCII,
// binary little/big endian), whole-file and streamed in chunks. Writers pick
// the format from the output name: .las, .laz or .ply. Meshes (OBJ, glTF,
// GLB, b3dm, tileset.json, PLY with faces) are sampled to points through
// data/mesh/mesh_sample.hpp when a binary enables mesh inputs (below).
//
// Errors are terraseg::Error with the file name: truncated files, wrong
// signatures, counts the file size contradicts, unsupported point formats,
// corrupt LAZ (truncated, chunk table past the end, chunks that do not
// decode, unknown compressor or version, point count mismatch), NaN
// coordinates, zero points.
// Writers write to a temporary name and rename on close (AtomicFile).
#pragma once
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "data/core/point_cloud.hpp"

namespace terraseg {

enum class FileFormat { las, laz, ply, obj, gltf, glb, b3dm, tileset, unknown };
const char* to_string(FileFormat f);
// By magic bytes first (LASF, ply, glTF, b3dm), then by extension.
FileFormat detect_format(const std::string& path);
bool is_mesh_format(FileFormat f);

// What a reader knows before reading points (like `lasinfo` header).
struct CloudHeader {
  FileFormat format = FileFormat::unknown;
  uint64_t point_count = 0;
  std::string version;      // "1.4" for LAS, "binary_little_endian 1.0" for PLY
  int point_format = -1;    // LAS point data format, -1 otherwise
  Eigen::Vector3d min{0, 0, 0}, max{0, 0, 0};  // world bounds from the header (LAS) or a scan (PLY)
  bool bounds_valid = false;
  Crs crs;
  bool has_rgb = false, has_nir = false, has_classification = false, has_intensity = false, has_gps_time = false;
  std::vector<std::string> extra_names;
  // The empty cloud every chunk starts from (origin, CRS, LAS header, extra dims).
  PointCloud prototype;
};

// Streaming reader: chunks share the prototype's origin, so they can be
// appended or processed independently.
class PointReader {
 public:
  virtual ~PointReader() = default;
  virtual const CloudHeader& header() const = 0;
  // Fills `chunk` with up to max_points next points (replacing its contents).
  // Returns the number read; 0 at the end.
  virtual size_t read(PointCloud& chunk, size_t max_points) = 0;
  // Restarts from the first point.
  virtual void rewind() = 0;
};

std::unique_ptr<PointReader> open_reader(const std::string& path);

// Meshes reach open_reader/read_cloud through handlers that the mesh library
// installs (enable_mesh_inputs() in data/mesh/mesh_sample.hpp), so that the
// point-cloud-only binaries (terraseg-info) do not link the mesh stack. Without
// them a mesh input is refused with a message naming the file.
struct MeshInputHandlers {
  std::unique_ptr<PointReader> (*open)(const std::string& path) = nullptr;
  PointCloud (*read)(const std::string& path) = nullptr;
  void (*load_config)(const std::string& yaml_path) = nullptr;  // --mesh-config FILE
};
void set_mesh_input_handlers(const MeshInputHandlers& h);
const MeshInputHandlers& mesh_input_handlers();

struct ReadOptions {
  // Convert x/y/z of feet-based files to metres on read (crs units updated).
  bool to_metres = false;
};

// Reads a whole file (point cloud or mesh, sampled with default options).
PointCloud read_cloud(const std::string& path, const ReadOptions& opt = {});

struct WriteOptions {
  // LAS: version/format/scale/offset from cloud.las when valid, else these.
  // las_point_format >= 0 overrides cloud.las too (formats 6-8 force LAS 1.4);
  // formats 0-3 refuse classes above 31 (terraseg::Error naming the file).
  // Without a valid cloud.las the offset is the cloud origin rounded to whole units.
  uint8_t las_version_minor = 4;
  int las_point_format = -1;  // -1: choose from the columns present (6, 7 with RGB, 8 with NIR)
  double las_scale = 0.001;   // used when cloud.las is not valid
  uint32_t laz_chunk_size = 50000;  // points per LAZ chunk (.laz outputs)
  // PLY
  bool ply_binary = true;
  bool ply_double = true;     // x/y/z as double (world coordinates)
};

// Streaming writer; the file appears under its final name only on close().
// Destroying an unclosed writer removes the temporary file.
class PointWriter {
 public:
  virtual ~PointWriter() = default;
  virtual void write(const PointCloud& chunk) = 0;
  virtual void close() = 0;
};

// `prototype` fixes the columns, extra dims, CRS and LAS header of the file;
// every chunk written must have the same columns.
// A zero-point prototype carries no columns: one from a LAS reader's header
// stands for its point format's columns; any other takes the columns of the
// first chunk written (PLY colour then as ushort).
std::unique_ptr<PointWriter> open_writer(const std::string& path, const PointCloud& prototype,
                                         const WriteOptions& opt = {});

// Whole-cloud write (format from the extension: .las, .laz or .ply).
void write_cloud(const PointCloud& cloud, const std::string& path, const WriteOptions& opt = {});

// Converts a cloud's x/y/z from feet to metres in place (and its CRS units).
// LAS scale/offset are scaled with the coordinates (same integer grid), the
// feet-based CRS records are dropped (crs.wkt/epsg cleared, name suffixed).
void convert_to_metres(PointCloud& cloud);

}  // namespace terraseg
