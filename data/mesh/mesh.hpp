// terraseg::Mesh — triangle meshes (photogrammetric city tiles, UAV meshes).
//
// Like PointCloud, vertices are float, local to a double-precision `origin`
// (world = origin + local), so georeferenced or ECEF coordinates lose nothing.
// Per-vertex attributes (colour, UV) are either empty or vertices.size();
// per-face attributes (material, colour, group, named properties such as a
// PLY "label") are either empty or faces.size().
//
// UV convention: glTF's (u right, v down, (0,0) = top-left texel corner).
// Readers of bottom-left formats (OBJ, PLY) flip v on read, writers flip back.
//
// Readers (read_mesh dispatches by magic bytes, then extension):
//   PLY with faces                                             -> data/mesh/mesh_ply.hpp;
//   OBJ (+MTL, textures), other assimp formats                 -> assimp;
//   glTF / GLB (Draco, KHR_mesh_quantization)                 -> data/mesh_gltf.hpp;
//   b3dm, tileset.json                                           -> data/mesh_b3dm.hpp.
#pragma once
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "data/core/point_cloud.hpp"

namespace terraseg {

// An RGBA8 image, rows top to bottom.
struct Texture {
  std::string name;  // file path or "<glb>#image N"
  int width = 0, height = 0;
  std::vector<uint8_t> rgba;  // width*height*4

  bool empty() const { return width <= 0 || height <= 0; }
  Eigen::Vector4f texel(int x, int y) const;  // 0..1, x/y wrapped (repeat)
  // Bilinear lookup at (u, v) in the glTF convention with repeat wrapping:
  // texel centres sit at ((x + 0.5) / width, (y + 0.5) / height). Returns 0..1 RGBA.
  Eigen::Vector4f sample_bilinear(float u, float v) const;
};

// Loads a PNG (libpng) or any image stb_image reads (JPEG, BMP, TGA, ...) into
// RGBA8. A missing or unreadable file is terraseg::Error naming it.
Texture load_texture_file(const std::string& path);
// Decodes an image held in memory (embedded glTF images); `name` is for errors.
Texture decode_texture(const uint8_t* data, size_t size, const std::string& name);

struct Material {
  std::string name;
  Eigen::Vector4f base_color{1, 1, 1, 1};  // multiplies the texture when there is one
  int texture = -1;                        // index into Mesh::textures, -1 = none
};

// A named integer column over the faces (PLY face property, e.g. "label").
struct FaceProperty {
  std::string name;
  std::vector<int32_t> values;
};

struct Mesh {
  Eigen::Vector3d origin{0, 0, 0};
  std::vector<Eigen::Vector3f> vertices;  // local (world - origin)
  std::vector<std::array<uint32_t, 3>> faces;

  std::vector<Eigen::Vector4f> colors;  // per vertex, 0..1 RGBA (optional)
  std::vector<Eigen::Vector2f> uvs;     // per vertex, glTF convention (optional)
  std::vector<int32_t> face_material;   // per face index into materials (optional)
  std::vector<Eigen::Vector4f> face_colors;  // per face, 0..1 RGBA (optional; PLY face red/green/blue)
  // Per face index into `groups` (optional): OBJ group/object names, glTF
  // "mesh/primitive" names; -1 = none.
  std::vector<int32_t> face_group;
  std::vector<std::string> groups;
  std::vector<FaceProperty> face_properties;  // named per-face integers (PLY face properties)
  std::vector<Material> materials;
  std::vector<Texture> textures;
  Crs crs;

  size_t vertex_count() const { return vertices.size(); }
  size_t face_count() const { return faces.size(); }
  bool empty() const { return faces.empty(); }
  Eigen::Vector3d world(size_t v) const { return origin + vertices[v].cast<double>(); }

  double face_area(size_t f) const;
  // Unit geometric normal (right-handed winding); zero for degenerate faces.
  Eigen::Vector3f face_normal(size_t f) const;
  Eigen::Vector3f face_centroid(size_t f) const;  // local
  double total_area() const;
  void bounds(Eigen::Vector3d& min, Eigen::Vector3d& max) const;  // world; throws on empty
  const FaceProperty* find_face_property(const std::string& name) const;  // nullptr when absent

  // Appends `other` re-expressed in this origin; materials/textures/groups are
  // appended and re-indexed. Optional columns present in either become present
  // (defaults: white colour, zero UV, material/group -1, property 0).
  void append(const Mesh& other);
  // world' = T * world (double precision, local floats recomputed around the same origin
  // moved by T).
  void transform(const Eigen::Isometry3d& T);
  void transform(const Eigen::Affine3d& T);
  void set_origin(const Eigen::Vector3d& new_origin);
  // Mesh of the faces at `face_indices` (unused vertices dropped; materials and groups kept).
  Mesh subset_faces(const std::vector<size_t>& face_indices) const;
  // Throws terraseg::Error(where, ...) on bad lengths, out-of-range indices, NaN.
  void validate(const std::string& where) const;
};

enum class MeshFormat { obj, ply, gltf, glb, b3dm, tileset, other, unknown };
const char* to_string(MeshFormat f);
// By magic bytes (glTF, b3dm, ply, '{' for JSON), then extension.
MeshFormat detect_mesh_format(const std::string& path);
// True for files that hold triangles: OBJ/glTF/GLB/b3dm/tileset.json, and PLY
// whose header declares a non-empty face element.
bool is_mesh_file(const std::string& path);

struct MeshReadOptions {
  // glTF is y-up; convert to z-up ((x, y, z) -> (x, -z, y)) as 3D Tiles does.
  bool gltf_y_up_to_z_up = true;
  // tileset.json: descend until a tile's geometricError <= this (metres);
  // 0 = the finest level (leaves).
  double tileset_max_geometric_error = 0.0;
  // tileset.json / b3dm with ECEF coordinates: "ecef" keeps them, "enu"
  // re-expresses everything in the east-north-up frame at the data centre (z up).
  std::string tileset_frame = "enu";
  // Require textures referenced by materials to exist (else Error); when false
  // a missing texture is logged and the material falls back to its base colour.
  bool require_textures = true;
};

Mesh read_mesh(const std::string& path, const MeshReadOptions& opt = {});

// Writers (AtomicFile). OBJ: world coordinates ("%.6f"), optional vertex
// colours ("v x y z r g b"), UVs, one group + material per face label or
// material; an .mtl beside it when there are materials, textures copied by
// name reference (PNG written for in-memory textures).
struct ObjWriteOptions {
  bool write_colors = true;
  bool write_uvs = true;
  bool write_materials = true;
  // Optional per-face group id ("g <name>" lines; names from group_names,
  // else "group_<id>"), e.g. the face labels. Must have faces.size() entries.
  const std::vector<int32_t>* face_group = nullptr;
  std::vector<std::string> group_names;
};
void write_mesh_obj(const Mesh& mesh, const std::string& path, const ObjWriteOptions& opt = {});
// PLY binary little endian: float x/y/z local to the origin comment, uchar
// RGB when vertex-coloured, uchar face red/green/blue when face-coloured, and
// the face properties given (name -> one int per face), e.g. "label".
void write_mesh_ply(const Mesh& mesh, const std::string& path, const std::vector<FaceProperty>& face_props = {});

// Writes `tex` as an RGBA PNG (AtomicFile).
void write_png(const Texture& tex, const std::string& path);

}  // namespace terraseg
