// Synthetic photogrammetric meshes of a SynthScene (terraseg-synth --mesh):
// what an aircraft-based (Bing-style) or small-UAV photogrammetric city mesh
// looks like, with labelled faces, so the whole mesh path
// (sample -> prepare -> train -> infer -> labels back to faces) runs on them.
//
// A 2.5D grid (mesh_cell) over the style's top surface (aircraft: low-passed,
// so edges melt and tree crowns merge with the facades they touch), with the
// defects of real meshes:
//   cars     boxes on the roads (mesh_car_fraction of 6 m x 3 m slots),
//            blurred like the rest in the aircraft style, labelled vehicle;
//   noise    every vertex moved by the style's photogrammetric noise (noisy ground);
//   shadows  vertex colours darkened (and blued) where the surface towards the
//            sun (azimuth 225 deg, elevation 35 deg) is higher (mesh_shadows);
//   holes    steep faces (facade drapes, under eaves and crowns; > 2 m of
//            height in one face) left out at mesh_hole_fraction.
// Faces: groups ground / building / tree / vehicle (a steep face, wall or crown skirt, takes the
// class under its highest corner, the others that at their cell's centre), the integer face property
// "label" (mesh_labels: asprs 2/6/5/64 or sum 1/3/2/5), face colours (the mean
// of their corners); vertex colours. Local coordinates around the scene's
// world corner (origin_x, origin_y, origin_z).
#pragma once
#include <string>

#include "data/mesh/mesh.hpp"
#include "data/synth/synth.hpp"

namespace terraseg {

Mesh synth_surface_mesh(const SynthScene& scene);

// Writes synth_surface_mesh() by extension: .obj (groups, vertex colours),
// .ply (label face property, face and vertex colours), .glb / .gltf (one
// glTF mesh per group). Other extensions are terraseg::Error.
void write_synth_mesh(const SynthScene& scene, const std::string& path);

}  // namespace terraseg
