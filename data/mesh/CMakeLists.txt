# glTF/GLB with Draco-compressed primitives, assimp for OBJ/PLY and the rest.
terraseg_library(NAME mesh DEPS terraseg_geom assimp::assimp TinyGLTF::TinyGLTF draco::draco PNG::PNG yaml-cpp)
