// glTF / GLB writer (the synthetic photogrammetric meshes, labelled meshes).
#pragma once
#include <string>

#include "data/mesh/mesh.hpp"

namespace terraseg {

// Writes a glTF 2.0 binary (.glb) or JSON with the buffer embedded as a data
// URI (.gltf), AtomicFile. One glTF mesh per face group (named after it, so
// group labels survive a round trip; all faces in one mesh "mesh" when there
// are no groups), float positions local to the mesh origin in glTF's y-up
// frame under a node matrix that restores the z-up world (double precision),
// COLOR_0 from the vertex colours (else the face colours, corners unshared),
// one material per Mesh material (base colour; textures are not written).
// Face properties (Mesh::face_properties, e.g. fused meshes' source and class)
// split the primitives so that each holds one value per property, written as
// a float vertex attribute "_NAME" (name upper-cased, e.g. _SOURCE, _CLASS)
// and as the primitive's extras {"name": value}.
void write_mesh_gltf(const Mesh& mesh, const std::string& path);

}  // namespace terraseg
