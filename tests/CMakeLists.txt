include(GoogleTest)
find_package(GTest REQUIRED)
add_library(terraseg_test_support STATIC test_support.cpp)
target_link_libraries(terraseg_test_support PUBLIC GTest::gtest)
target_include_directories(terraseg_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(terraseg_test_support PRIVATE
  TERRASEG_REAL_DATA_DIR="${TERRASEG_REAL_DATA_DIR}"
  TERRASEG_BIN_DIR="${CMAKE_BINARY_DIR}/bin"
  TERRASEG_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
foreach(_concern core io geom label tiles mesh synth cli)
  terraseg_tests(FOLDER data/${_concern} DEPS terraseg_data terraseg_cli)
endforeach()
terraseg_tests(FOLDER model DEPS terraseg_model terraseg_data)
terraseg_tests(FOLDER train DEPS terraseg_train terraseg_data terraseg_cli)
terraseg_tests(FOLDER infer DEPS terraseg_infer terraseg_data terraseg_cli)
terraseg_tests(FOLDER fusion DEPS terraseg_fusion terraseg_data terraseg_cli)
# Source checks (docs/ARCHITECTURE.md): no include crosses the layers, and no
# library function is longer than 120 lines.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME Source.LayersAllowTheirIncludesOnly
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/check_layers.py ${CMAKE_SOURCE_DIR})
add_test(NAME Source.NoLibraryFunctionOver120Lines
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/function_lengths.py --max 120 ${CMAKE_SOURCE_DIR})
add_test(NAME Source.NoLibraryTargetOver30PercentOfTheCode
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/scripts/library_sizes.py --max-share 30 ${CMAKE_SOURCE_DIR})
