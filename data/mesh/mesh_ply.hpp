// PLY meshes (ASCII, binary little and big endian) read natively, so that the
// face element's own properties survive (assimp drops them).
//
// vertex  x/y/z (any numeric type), red/green/blue[/alpha] (uchar /255,
//         ushort /65535, float as is) -> Mesh::colors, u/v, s/t or
//         texture_u/texture_v -> Mesh::uvs (v flipped to the glTF convention).
// face    vertex_indices / vertex_index (list; polygons fan-triangulated),
//         red/green/blue[/alpha] -> Mesh::face_colors, texcoord (list of
//         2 x corners floats, MeshLab/SUM style; corners then get their own
//         vertices) and texnumber (which "comment TextureFile" image) ->
//         materials and textures, every other scalar -> a FaceProperty (int),
//         e.g. "label" or "class".
// Other elements are skipped. Origin: "comment terraseg_origin X Y Z" when
// present, else the first vertex rounded to whole units when coordinates are
// large (>= 1e4), else 0. Textures ("comment TextureFile NAME", relative to
// the PLY) follow MeshReadOptions::require_textures.
#pragma once
#include <string>

#include "data/mesh/mesh.hpp"

namespace terraseg {

Mesh read_ply_mesh(const std::string& path, const MeshReadOptions& opt = {});

}  // namespace terraseg
