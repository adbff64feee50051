# terraseg_infer: tile planner/streaming, predictor, back-projection, post-processing.
terraseg_library(NAME infer DEPS terraseg_model terraseg_io)
target_link_libraries(terraseg-infer PRIVATE terraseg_mesh)
