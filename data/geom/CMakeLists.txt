terraseg_library(NAME geom DEPS terraseg_io nanoflann::nanoflann OpenMP::OpenMP_CXX)
