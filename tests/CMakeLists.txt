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
