# Benchmarks: one binary per experiments/bench_*.cpp (built into build/bin/),
# each linking only the libraries it runs (a benchmark that runs no model
# links no LibTorch: experiments/link_check.sh checks it). Every benchmark
# is listed here.
set(_bench_deps_features terraseg_label)
set(_bench_deps_fusion terraseg_fusion terraseg_infer)  # sweep --ground-model runs G
set(_bench_deps_infer terraseg_infer terraseg_label terraseg_tiles)
set(_bench_deps_io terraseg_io)
set(_bench_deps_laz terraseg_io)
set(_bench_deps_mesh terraseg_mesh terraseg_synth terraseg_fusion)
set(_bench_deps_prepare terraseg_tiles terraseg_synth terraseg_geom)
set(_bench_deps_repro_pictures terraseg_synth terraseg_fusion)
set(_bench_deps_synth_annotate terraseg_label terraseg_synth)
set(_bench_deps_train terraseg_train)
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(_b ${_benches})
  get_filename_component(_n ${_b} NAME_WE)
  string(REGEX REPLACE "^bench_" "" _key ${_n})
  string(REPLACE "_" "-" _n ${_n})
  add_executable(terraseg-${_n} ${_b})
  if(NOT DEFINED _bench_deps_${_key})
    message(FATAL_ERROR "${_b}: list the libraries it links in experiments/CMakeLists.txt (set _bench_deps_${_key})")
  endif()
  target_link_libraries(terraseg-${_n} PRIVATE ${_bench_deps_${_key}} terraseg_cli)
  file(READ ${_b} _src)
  if(_src MATCHES "#include <pcl/")  # PCL baselines
    target_link_libraries(terraseg-${_n} PRIVATE ${TERRASEG_PCL_LIBS})
    target_include_directories(terraseg-${_n} PRIVATE ${PCL_INCLUDE_DIRS})
  endif()
endforeach()
