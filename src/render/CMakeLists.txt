# The render layer: one OpenGL 4.5 core renderer, two context back ends (OSMesa headless, GLFW window),
# glTF content (tinygltf) and export. GL functions are loaded at run time through each back end's
# GetProcAddress (src/render/gl_api.h), so nothing links libGL directly.
find_package(PkgConfig REQUIRED)
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
find_package(glfw3 3.3 REQUIRED)
find_package(TinyGLTF REQUIRED)

ptzmr_add_library(render DEPS ptzmr_geometry ptzmr_io ptzmr_util ${OpenCV_LIBS} Eigen3::Eigen
  PRIVATE_DEPS PkgConfig::OSMESA glfw TinyGLTF::TinyGLTF nlohmann_json::nlohmann_json)

# Shaders are embedded at build time: the program works from any folder.
set(PTZMR_SHADER_DIR ${PROJECT_SOURCE_DIR}/shaders)
file(GLOB PTZMR_SHADER_FILES CONFIGURE_DEPENDS ${PTZMR_SHADER_DIR}/*.glsl)
set(PTZMR_EMBEDDED_SHADERS ${CMAKE_CURRENT_BINARY_DIR}/embedded_shaders.cc)
add_custom_command(OUTPUT ${PTZMR_EMBEDDED_SHADERS}
  COMMAND ${CMAKE_COMMAND} -DSHADER_DIR=${PTZMR_SHADER_DIR} -DOUTPUT=${PTZMR_EMBEDDED_SHADERS}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  DEPENDS ${PTZMR_SHADER_FILES} ${CMAKE_CURRENT_SOURCE_DIR}/embed_shaders.cmake
  COMMENT "Embedding shaders/*.glsl")
target_sources(ptzmr_render PRIVATE ${PTZMR_EMBEDDED_SHADERS})
target_include_directories(ptzmr_render PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
