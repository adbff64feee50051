# terraseg_fusion: georeferencing (PROJ), ICP variants, ground border, non-rigid field, merge, report.
# No LibTorch here: only the binaries that run a model link it (terraseg-fuse, below).
terraseg_library(NAME fusion DEPS terraseg_io terraseg_label terraseg_mesh PNG::PNG PROJ::proj nlohmann_json::nlohmann_json ${TERRASEG_PCL_LIBS})
target_include_directories(terraseg_fusion PUBLIC ${PCL_INCLUDE_DIRS})
# terraseg-fuse runs the segmentation model for inputs without ground classes (ground.source auto / model).
target_link_libraries(terraseg-fuse PRIVATE terraseg_infer)
