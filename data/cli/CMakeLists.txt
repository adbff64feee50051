# terraseg_cli: error mapping, --config/--set/--quiet/--help-config of every binary.
terraseg_library(NAME cli SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/cli_util.cpp DEPS terraseg_io CLI11::CLI11)
# The data binaries: each links only what it runs.
terraseg_binary(NAME info MAIN info_main.cpp DEPS terraseg_io)
terraseg_binary(NAME crop MAIN crop_main.cpp DEPS terraseg_geom terraseg_mesh)
terraseg_binary(NAME annotate MAIN annotate_main.cpp DEPS terraseg_label terraseg_mesh)
terraseg_binary(NAME eval MAIN eval_main.cpp DEPS terraseg_label terraseg_mesh)
terraseg_binary(NAME prepare MAIN prepare_main.cpp DEPS terraseg_tiles terraseg_mesh)
terraseg_binary(NAME synth MAIN synth_main.cpp DEPS terraseg_synth)
terraseg_binary(NAME render MAIN render_main.cpp DEPS terraseg_synth terraseg_mesh)
terraseg_binary(NAME mesh-sample MAIN mesh_sample_main.cpp DEPS terraseg_mesh)
terraseg_binary(NAME mesh-label MAIN mesh_label_main.cpp DEPS terraseg_mesh)
