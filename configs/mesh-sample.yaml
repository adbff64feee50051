# target sampling density in points per square metre of mesh surface
density: 20
# uniform (area-weighted random) or poisson (Poisson-disk by sample elimination)
method: "uniform"
# poisson: candidates drawn per kept point
poisson_oversample: 5
# random seed (same seed, same points)
seed: 1
# point colour: auto (texture > vertex colour > face colour > material colour), texture, vertex, face, material, none
color: "auto"
# store the face normal as extra dims normal_x, normal_y, normal_z
normals: true
# store the index of each point's face as extra dim face_index (labels back to the mesh)
face_index: true
# refuse to sample more points than this (guards against a wrong density or units)
max_points: 100000000
# glTF/GLB: rotate glTF's y-up frame to z-up (3D Tiles convention)
gltf_y_up_to_z_up: true
# tileset.json: refine tiles until their geometricError is <= this (metres); 0 = finest level
tileset_max_geometric_error: 0
# b3dm/tileset.json in ECEF: ecef keeps ECEF, enu re-expresses in the local east-north-up frame (z up)
tileset_frame: "enu"
# a material's texture file must exist (false: warn and use the vertex, face or material colour)
require_textures: true
# labelled meshes: per-face labels -> point classification (ASPRS codes)
labels:
  # where face labels come from: none, auto, property (PLY face property), group (OBJ group, glTF mesh name), material (material name)
  source: "none"
  # property source: the face property holding the label (empty: label, then class)
  property: ""
  # raw label -> ASPRS code, entries "VALUE=CODE" (e.g. "3=6" or "building=6"); empty: property values are the codes
  map: []
  # ASPRS code of faces whose raw label the map does not name (1 = unclassified)
  unmapped: 1
