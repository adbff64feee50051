# OpenMP is public here, as it was for the whole of data/ before the split: the
# voxelizer, features and inference loops use it.
terraseg_library(NAME core DEPS Eigen3::Eigen yaml-cpp Threads::Threads OpenMP::OpenMP_CXX)
