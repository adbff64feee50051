# libFuzzer targets (configure with -DTERRASEG_BUILD_FUZZERS=ON and
# CMAKE_CXX_COMPILER=clang++-14; tests/fuzz/build.sh does the same without
# configuring the whole project and also runs them).
if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
  message(WARNING "TERRASEG_BUILD_FUZZERS needs clang (libFuzzer); use tests/fuzz/build.sh or CMAKE_CXX_COMPILER=clang++-14")
  return()
endif()
file(GLOB _fuzz_io ${CMAKE_SOURCE_DIR}/data/io/las_*.cpp ${CMAKE_SOURCE_DIR}/data/io/laz_*.cpp)
set(_fuzz_src ${_fuzz_io} ${CMAKE_SOURCE_DIR}/data/io/ply_io.cpp
  ${CMAKE_SOURCE_DIR}/data/core/point_cloud.cpp ${CMAKE_SOURCE_DIR}/data/core/atomic_file.cpp
  ${CMAKE_SOURCE_DIR}/data/core/log.cpp)
foreach(_t las ply laz)
  add_executable(fuzz_${_t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz_${_t}.cpp ${_fuzz_src})
  target_include_directories(fuzz_${_t} PRIVATE ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(fuzz_${_t} PRIVATE Eigen3::Eigen)
  target_compile_options(fuzz_${_t} PRIVATE -g -O1 -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_${_t} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
add_executable(fuzz_make_seeds ${CMAKE_CURRENT_SOURCE_DIR}/make_seeds.cpp ${_fuzz_src})
target_include_directories(fuzz_make_seeds PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(fuzz_make_seeds PRIVATE Eigen3::Eigen)
