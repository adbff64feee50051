terraseg_library(NAME synth DEPS terraseg_io PNG::PNG ZLIB::ZLIB)
