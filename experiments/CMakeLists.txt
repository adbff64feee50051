# Benchmarks: one binary per experiments/bench_*.cpp (built into build/bin/).
file(GLOB _benches CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/bench_*.cpp)
foreach(_b ${_benches})
  get_filename_component(_n ${_b} NAME_WE)
  string(REPLACE "_" "-" _n ${_n})
  add_executable(terraseg-${_n} ${_b})
  if(_n STREQUAL "bench-laz")  # the LAZ codec alone: no LibTorch, PCL or HDF5
    target_link_libraries(terraseg-${_n} PRIVATE terraseg_io)
    continue()
  endif()
  target_link_libraries(terraseg-${_n} PRIVATE terraseg_fusion terraseg_train terraseg_infer terraseg_data terraseg_cli ${TERRASEG_PCL_LIBS})
  target_include_directories(terraseg-${_n} PRIVATE ${PCL_INCLUDE_DIRS})
endforeach()
