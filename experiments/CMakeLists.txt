# Benchmarks: one binary per experiments/bench_*.cpp (built into build/bin/),
# each linking only the libraries it runs (a benchmark that runs no model
# links no LibTorch). A bench not listed here links everything (today the
# fusion, mesh, repro-pictures and train benchmarks).
set(_bench_deps_features terraseg_label)
set(_bench_deps_infer terraseg_infer terraseg_label terraseg_tiles)
set(_bench_deps_io terraseg_io)
set(_bench_deps_laz terraseg_io)
set(_bench_deps_prepare terraseg_tiles terraseg_synth terraseg_geom)
set(_bench_deps_synth_annotate terraseg_label terraseg_synth)
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(_b ${_benches})
  get_filename_component(_n ${_b} NAME_WE)
  string(REGEX REPLACE "^bench_" "" _key ${_n})
  string(REPLACE "_" "-" _n ${_n})
  add_executable(terraseg-${_n} ${_b})
  if(DEFINED _bench_deps_${_key})
    target_link_libraries(terraseg-${_n} PRIVATE ${_bench_deps_${_key}} terraseg_cli)
  else()
    target_link_libraries(terraseg-${_n} PRIVATE terraseg_fusion terraseg_train terraseg_infer terraseg_data terraseg_cli)
  endif()
  file(READ ${_b} _src)
  if(_src MATCHES "#include <pcl/")  # PCL baselines
    target_link_libraries(terraseg-${_n} PRIVATE ${TERRASEG_PCL_LIBS})
    target_include_directories(terraseg-${_n} PRIVATE ${PCL_INCLUDE_DIRS})
  endif()
endforeach()
