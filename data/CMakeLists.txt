# data/: the ground floor, one library per concern (docs/ARCHITECTURE.md).
#   core   point cloud, classes, config, errors, log, atomic files
#   io     LAS/PLY readers and writers, CRS records        (no mesh stack, no HDF5)
#   geom   neighbours, features, outliers, crop
#   label  ground filters, rule-based annotation, metrics
#   tiles  voxelizer (terraseg_voxel); HDF5 tile stores and prepare (terraseg_tiles)
#   mesh   OBJ/PLY/glTF/GLB/Draco/b3dm/tileset, sampling, labels back to faces
#   synth  synthetic city and the PNG renderer
#   cli    the helpers of the thin terraseg-* mains, and the data binaries
add_subdirectory(core)
add_subdirectory(io)
add_subdirectory(geom)
add_subdirectory(label)
add_subdirectory(tiles)
add_subdirectory(mesh)
add_subdirectory(synth)
add_subdirectory(cli)
# Everything in data/, for tests and benchmarks that exercise several concerns.
add_library(terraseg_data INTERFACE)
target_link_libraries(terraseg_data INTERFACE terraseg_core terraseg_io terraseg_geom terraseg_label
  terraseg_voxel terraseg_tiles terraseg_mesh terraseg_synth)
