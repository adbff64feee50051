# terraseg_manifest: the JSON manifests of catalog jobs (no LibTorch: terraseg-manifest runs no model).
terraseg_library(NAME manifest SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/manifest.cpp NO_MAINS
  DEPS terraseg_core nlohmann_json::nlohmann_json)
# terraseg_infer: catalogs and shards, tile planner/streaming, predictor, back-projection, post-processing.
file(GLOB _infer_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM _infer_sources ${CMAKE_CURRENT_SOURCE_DIR}/manifest.cpp)
terraseg_library(NAME infer SOURCES ${_infer_sources} NO_MAINS
  DEPS terraseg_manifest terraseg_model terraseg_io terraseg_geom terraseg_label terraseg_raster nlohmann_json::nlohmann_json
  OpenMP::OpenMP_CXX)
terraseg_binary(NAME infer MAIN ${CMAKE_CURRENT_SOURCE_DIR}/cli/infer_main.cpp DEPS terraseg_infer terraseg_mesh)
terraseg_binary(NAME manifest MAIN ${CMAKE_CURRENT_SOURCE_DIR}/cli/manifest_main.cpp DEPS terraseg_manifest)
