// Meshes -> points: area-weighted uniform or Poisson-disk sampling.
//
// uniform  Each face gets floor or ceil of area * density points by
//          systematic sampling over the cumulative face areas (one random
//          offset), so the total is round(total area * density) to within one
//          point; points are uniform in their triangle (sqrt barycentric
//          trick). Each face draws from its own generator seeded by (seed,
//          face), so results do not depend on threads.
// poisson  Uniform candidates at `poisson_oversample` x the target count,
//          reduced to exactly round(area * density) points by weighted sample
//          elimination (Yuksel 2015, 3D distances, alpha 8), which spreads
//          them as a Poisson-disk set.
//
// Columns: rgb (16-bit, 8-bit values * 257) from the texture (bilinear, glTF
// UV convention, times the material base colour), else vertex colours
// (barycentric), else face colours (PLY face red/green/blue), else the
// material base colour; classification from the face labels of a labelled
// mesh (the `labels` section, data/mesh/mesh_face_labels.hpp); extra dims
// normal_x/y/z (f32, the face's geometric normal) and face_index (u32) when
// enabled.
#pragma once
#include <cstdint>
#include <memory>
#include <string>

#include "data/core/config.hpp"
#include "data/io/io.hpp"
#include "data/mesh/mesh.hpp"
#include "data/mesh/mesh_face_labels.hpp"
#include "data/core/point_cloud.hpp"

namespace terraseg {

struct MeshSampleConfig {
  double density = 20.0;  // points per square metre (mesh units squared)
  std::string method = "uniform";
  double poisson_oversample = 5.0;
  uint64_t seed = 1;
  std::string color = "auto";
  bool normals = true;
  bool face_index = true;
  uint64_t max_points = 100000000;
  // reading
  bool gltf_y_up_to_z_up = true;
  double tileset_max_geometric_error = 0.0;
  std::string tileset_frame = "enu";
  bool require_textures = true;
  MeshLabelSourceConfig labels;

  MeshReadOptions read_options() const;

  template <class V>
  void visit(V& v) {
    v("density", density, "target sampling density in points per square metre of mesh surface",
      config::positive<double>());
    v("method", method, "uniform (area-weighted random) or poisson (Poisson-disk by sample elimination)",
      config::one_of({"uniform", "poisson"}));
    v("poisson_oversample", poisson_oversample, "poisson: candidates drawn per kept point",
      config::in_range<double>(1.5, 50.0));
    v("seed", seed, "random seed (same seed, same points)");
    v("color", color,
      "point colour: auto (texture > vertex colour > face colour > material colour), texture, vertex, face, "
      "material, none",
      config::one_of({"auto", "texture", "vertex", "face", "material", "none"}));
    v("normals", normals, "store the face normal as extra dims normal_x, normal_y, normal_z");
    v("face_index", face_index, "store the index of each point's face as extra dim face_index (labels back to the mesh)");
    v("max_points", max_points, "refuse to sample more points than this (guards against a wrong density or units)",
      config::positive<uint64_t>());
    v("gltf_y_up_to_z_up", gltf_y_up_to_z_up, "glTF/GLB: rotate glTF's y-up frame to z-up (3D Tiles convention)");
    v("tileset_max_geometric_error", tileset_max_geometric_error,
      "tileset.json: refine tiles until their geometricError is <= this (metres); 0 = finest level",
      config::non_negative<double>());
    v("tileset_frame", tileset_frame,
      "b3dm/tileset.json in ECEF: ecef keeps ECEF, enu re-expresses in the local east-north-up frame (z up)",
      config::one_of({"ecef", "enu"}));
    v("require_textures", require_textures,
      "a material's texture file must exist (false: warn and use the vertex, face or material colour)");
    v.section("labels", labels, "labelled meshes: per-face labels -> point classification (ASPRS codes)");
  }
};

// Samples a mesh. The cloud shares the mesh's origin and CRS.
PointCloud sample_mesh(const Mesh& mesh, const MeshSampleConfig& cfg, const std::string& name = "mesh");

// Reads any mesh file read_mesh() reads and samples it.
PointCloud sample_mesh_file(const std::string& path, const MeshSampleConfig& cfg = {});

// Process-wide sampling options used when read_cloud()/open_reader() meet a
// mesh (every command that takes a point cloud accepts a mesh this way). The
// binaries set them from --mesh-config FILE (data/cli/cli_util.cpp); defaults otherwise.
const MeshSampleConfig& mesh_sample_defaults();
void set_mesh_sample_defaults(const MeshSampleConfig& cfg);

// Lets read_cloud()/open_reader() (data/io/io.hpp) accept meshes, sampled with
// mesh_sample_defaults(); and the binaries' --mesh-config option set those. Every
// binary that takes meshes calls it first thing in main.
void enable_mesh_inputs();

// A PointReader over a sampled mesh (sampled once on open, then served in chunks).
std::unique_ptr<PointReader> open_mesh_reader(const std::string& path, const MeshSampleConfig& cfg);

// Colour of a surface point of face f at barycentric (b0, b1, b2) as 0..1 RGBA,
// following cfg.color; false when the chosen source does not exist.
bool mesh_color_at(const Mesh& mesh, size_t f, float b0, float b1, float b2, const std::string& source,
                   Eigen::Vector4f& rgba);

}  // namespace terraseg
