terraseg_library(NAME io DEPS terraseg_core OpenMP::OpenMP_CXX)
