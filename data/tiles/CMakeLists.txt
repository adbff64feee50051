# The voxelizer is its own target: the model and inference use it without HDF5.
terraseg_library(NAME voxel SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/voxel.cpp DEPS terraseg_core terraseg_raster OpenMP::OpenMP_CXX)
terraseg_library(NAME tiles SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/tiles_h5.cpp ${CMAKE_CURRENT_SOURCE_DIR}/prepare.cpp
  DEPS terraseg_voxel terraseg_io ${HDF5_LIBRARIES} OpenMP::OpenMP_CXX)
target_include_directories(terraseg_tiles PUBLIC ${HDF5_INCLUDE_DIRS})
