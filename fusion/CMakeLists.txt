# terraseg_fusion: georeferencing (PROJ), ICP variants, ground border, non-rigid field, merge, report.
# No LibTorch here: only the binaries that run a model link it. The model's ground of an
# unclassified input comes from terraseg-infer, run as a process (fusion/ground_model.hpp).
terraseg_library(NAME fusion DEPS terraseg_io terraseg_label terraseg_mesh PNG::PNG PROJ::proj nlohmann_json::nlohmann_json ${TERRASEG_PCL_LIBS})
target_include_directories(terraseg_fusion PUBLIC ${PCL_INCLUDE_DIRS})
