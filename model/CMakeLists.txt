# terraseg_model: U-Net modules, G/S hierarchy, checkpoints.
terraseg_library(NAME model DEPS terraseg_voxel ${TORCH_LIBRARIES})
# The checkpoint's git revision is the source tree's at build time (not the
# folder the binary runs in): a header regenerated at every build.
set(_gen ${CMAKE_BINARY_DIR}/generated)
add_custom_target(terraseg_git_revision
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${_gen}/terraseg_git_revision.hpp
          -P ${CMAKE_SOURCE_DIR}/cmake/GitRevision.cmake
  BYPRODUCTS ${_gen}/terraseg_git_revision.hpp
  COMMENT "git revision of the source tree")
add_dependencies(terraseg_model terraseg_git_revision)
target_include_directories(terraseg_model PRIVATE ${_gen})
