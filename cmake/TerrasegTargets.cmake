# Helpers so that every folder is a library with thin CLI mains.
#
# terraseg_library(NAME <name> [SOURCES <files...>] [NO_MAINS] DEPS <libs...>)
#   builds lib terraseg_<name> from SOURCES (default: <folder>/*.cpp, not cli/), and one
#   binary terraseg-<x> per <folder>/cli/<x>_main.cpp (underscores become dashes) unless
#   NO_MAINS (the folder then declares its binaries with terraseg_binary).
function(terraseg_library)
  cmake_parse_arguments(TL "NO_MAINS" "NAME" "DEPS;SOURCES" ${ARGN})
  if(TL_SOURCES)
    set(_srcs ${TL_SOURCES})
  else()
    file(GLOB _srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  endif()
  add_library(terraseg_${TL_NAME} ${_srcs})
  target_include_directories(terraseg_${TL_NAME} PUBLIC ${CMAKE_SOURCE_DIR})
  target_compile_options(terraseg_${TL_NAME} PRIVATE -Wall -Wextra -Wno-unused-parameter)
  target_link_libraries(terraseg_${TL_NAME} PUBLIC ${TL_DEPS})
  if(TL_NO_MAINS)
    return()
  endif()
  file(GLOB _mains CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/cli/*_main.cpp)
  foreach(_m ${_mains})
    get_filename_component(_n ${_m} NAME_WE)
    string(REGEX REPLACE "_main$" "" _n ${_n})
    string(REPLACE "_" "-" _n ${_n})
    add_executable(terraseg-${_n} ${_m})
    target_link_libraries(terraseg-${_n} PRIVATE terraseg_${TL_NAME} terraseg_cli)
  endforeach()
endfunction()

# terraseg_binary(NAME <x> MAIN <file> DEPS <libs...>): one thin terraseg-<x> main.
function(terraseg_binary)
  cmake_parse_arguments(TB "" "NAME;MAIN" "DEPS" ${ARGN})
  add_executable(terraseg-${TB_NAME} ${TB_MAIN})
  target_link_libraries(terraseg-${TB_NAME} PRIVATE terraseg_cli ${TB_DEPS})
endfunction()

# terraseg_tests(FOLDER <dir> DEPS <libs...>): one test binary per
# tests/<dir>/test_*.cpp, registered with CTest through gtest_discover_tests.
function(terraseg_tests)
  cmake_parse_arguments(TT "" "FOLDER" "DEPS" ${ARGN})
  file(GLOB _tests CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${TT_FOLDER}/test_*.cpp)
  string(REPLACE "/" "_" _prefix ${TT_FOLDER})
  foreach(_t ${_tests})
    get_filename_component(_n ${_t} NAME_WE)
    set(_exe ${_prefix}_${_n})
    add_executable(${_exe} ${_t})
    set_target_properties(${_exe} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
    target_link_libraries(${_exe} PRIVATE ${TT_DEPS} terraseg_test_support GTest::gtest GTest::gtest_main)
    target_include_directories(${_exe} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    gtest_discover_tests(${_exe} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
  endforeach()
endfunction()
