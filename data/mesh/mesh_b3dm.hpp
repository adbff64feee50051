// 3D Tiles: Batched 3D Model tiles (b3dm) and tileset.json traversal.
//
// b3dm = 28-byte header ("b3dm", version 1, byteLength, feature table JSON/
// binary lengths, batch table JSON/binary lengths; the two legacy 20/24-byte
// headers are recognised as Cesium does), feature table (BATCH_LENGTH,
// RTC_CENTER as a JSON array or a binary FLOAT VEC3), batch table, GLB payload.
// Position chain (3D Tiles 1.0): world = tile transform * (RTC_CENTER +
// yUp->zUp * glTF node transforms * p), composed in double.
//
// tileset.json: tiles are visited from the root with their transforms
// (column-major 4x4, composed parent * child), refine ADD/REPLACE (inherited),
// external tilesets (content pointing at another .json), and content
// `uri` (1.0) or `url` (pre-1.0). Level of detail: a tile's children are used
// while its geometricError > MeshReadOptions::tileset_max_geometric_error;
// REPLACE tiles that are refined drop their own content, ADD tiles keep it.
#pragma once
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "data/mesh/mesh.hpp"

namespace terraseg {

struct B3dmInfo {
  uint32_t version = 0;
  uint32_t byte_length = 0;
  uint32_t batch_length = 0;
  bool legacy_header = false;
  bool has_rtc_center = false;
  Eigen::Vector3d rtc_center{0, 0, 0};
  std::string feature_table_json, batch_table_json;
  size_t glb_offset = 0, glb_length = 0;
};

// Parses the header and tables of a b3dm held in memory; throws terraseg::Error
// (named `name`) on a wrong magic, wrong version, truncation or bad tables.
B3dmInfo parse_b3dm(const uint8_t* data, size_t size, const std::string& name);

// Reads one b3dm (GLB payload + RTC_CENTER), in ECEF (or ENU, see
// MeshReadOptions::tileset_frame) world coordinates.
Mesh read_b3dm_file(const std::string& path, const MeshReadOptions& opt = {}, B3dmInfo* info = nullptr);

struct SelectedTile {
  std::string content_path;   // resolved file path
  Eigen::Matrix4d transform;  // accumulated tile transform
  double geometric_error = 0;
  int depth = 0;
};
// The tiles whose content is used at opt.tileset_max_geometric_error.
std::vector<SelectedTile> select_tiles(const std::string& tileset_path, const MeshReadOptions& opt = {});

// All selected tiles merged into one mesh (b3dm, glb, gltf contents).
Mesh read_tileset(const std::string& tileset_path, const MeshReadOptions& opt = {});

// When the mesh's centre looks like ECEF (|c| within 6.2e6..6.5e6 m) and
// opt.tileset_frame == "enu": re-expresses it in the east-north-up frame at
// that centre (WGS84) and names the frame in mesh.crs.name. Returns true if applied.
bool ecef_to_local_enu(Mesh& mesh);

}  // namespace terraseg
