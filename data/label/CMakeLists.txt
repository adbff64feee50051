terraseg_library(NAME label DEPS terraseg_geom terraseg_raster OpenMP::OpenMP_CXX)
