# terraseg_raster: square-window min/max and opening of 2D rasters (no dependency),
# used by the voxelizer's DTM, the PMF ground filter and the floating-ground step (infer).
terraseg_library(NAME raster SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/raster.cpp DEPS)
terraseg_library(NAME geom SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/neighbors.cpp ${CMAKE_CURRENT_SOURCE_DIR}/features.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/covariance.cpp
  ${CMAKE_CURRENT_SOURCE_DIR}/outliers.cpp ${CMAKE_CURRENT_SOURCE_DIR}/crop.cpp
  DEPS terraseg_io terraseg_raster nanoflann::nanoflann OpenMP::OpenMP_CXX)
