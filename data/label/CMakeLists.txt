terraseg_library(NAME label DEPS terraseg_geom OpenMP::OpenMP_CXX)
