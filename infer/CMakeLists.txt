# terraseg_infer: catalogs, shards and manifests, tile planner/streaming, predictor, back-projection, post-processing.
terraseg_library(NAME infer DEPS terraseg_model terraseg_io terraseg_geom terraseg_label terraseg_raster nlohmann_json::nlohmann_json OpenMP::OpenMP_CXX)
target_link_libraries(terraseg-infer PRIVATE terraseg_mesh)
