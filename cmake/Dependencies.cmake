# All dependencies are Debian 12 packages installed by scripts/setup.sh.
find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(yaml-cpp REQUIRED)
set(HDF5_PREFER_PARALLEL OFF)
find_package(HDF5 REQUIRED COMPONENTS C CXX)
find_package(PNG REQUIRED)
find_package(ZLIB REQUIRED)
find_package(Threads REQUIRED)
find_package(nanoflann REQUIRED)
find_package(CLI11 REQUIRED)
# JSON reads and writes (reports, manifests): one library.
find_package(nlohmann_json 3 REQUIRED)
find_package(PROJ REQUIRED CONFIG)
find_package(assimp REQUIRED)
# Meshes: Debian ships tinygltf as a shared library (stb_image inside) and Draco.
find_package(TinyGLTF REQUIRED)
find_package(draco REQUIRED)
find_package(Torch REQUIRED)
# Only the PCL components that need no VTK are linked (see the note on
# LANGUAGES C in the top-level CMakeLists.txt for why C is enabled).
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search filters registration segmentation features)
set(TERRASEG_PCL_LIBS ${PCL_COMMON_LIBRARIES} ${PCL_KDTREE_LIBRARIES} ${PCL_SEARCH_LIBRARIES}
    ${PCL_FILTERS_LIBRARIES} ${PCL_REGISTRATION_LIBRARIES} ${PCL_SEGMENTATION_LIBRARIES}
    ${PCL_FEATURES_LIBRARIES})
# Torch's exported flags carry the ABI define only; keep them for torch users.
