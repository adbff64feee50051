terraseg_library(NAME synth DEPS terraseg_io terraseg_mesh PNG::PNG ZLIB::ZLIB)
