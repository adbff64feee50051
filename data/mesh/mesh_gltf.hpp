// glTF 2.0 / GLB meshes through Debian's tinygltf (shared library, images via
// stb_image), with Draco-compressed primitives (KHR_draco_mesh_compression,
// libdraco), quantized attributes (KHR_mesh_quantization: normalized or plain
// integer accessors, dequantized by the node transforms), KHR_texture_transform
// on base-colour textures and the legacy CESIUM_RTC centre.
//
// Positions are composed in double: node transforms (matrix or TRS), then the
// y-up -> z-up rotation when MeshReadOptions::gltf_y_up_to_z_up, then the
// RTC centre. Colours: COLOR_0 (vertex), baseColorFactor and baseColorTexture
// (per material). Triangles, strips and fans are read; points/lines skipped.
#pragma once
#include <cstdint>
#include <string>

#include "data/mesh/mesh.hpp"

namespace terraseg {

Mesh read_gltf_file(const std::string& path, const MeshReadOptions& opt = {});

// A GLB held in memory (a b3dm payload). `name` is used in errors, `base_dir`
// resolves external URIs.
Mesh read_glb_memory(const uint8_t* data, size_t size, const std::string& name, const std::string& base_dir,
                     const MeshReadOptions& opt = {});

// Rotation glTF y-up -> z-up: (x, y, z) -> (x, -z, y).
Eigen::Matrix3d gltf_y_up_to_z_up();

}  // namespace terraseg
