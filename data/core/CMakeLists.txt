terraseg_library(NAME core DEPS Eigen3::Eigen yaml-cpp Threads::Threads)
