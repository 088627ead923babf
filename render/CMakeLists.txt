# Formations::render: off-screen OpenGL rendering of formation scenes to PNG sequences, plus the
# video (ffmpeg) and plot (gnuplot) helpers. Depends on neither Bullet nor the core: it draws a
# plain SceneSnapshot. OSMesa and EGL are opened with dlopen at run time, stb and tinyobjloader
# are compiled in, so the only link dependencies are zlib (PNG deflate) and libdl, both by plain
# name so that the installed package needs no find_dependency for them.
find_path(FORMATIONS_STB_INCLUDE_DIR stb/stb_truetype.h stb/stb_image_write.h
          HINTS /usr/include REQUIRED DOC "libstb-dev headers")
find_path(FORMATIONS_TINYOBJ_INCLUDE_DIR tiny_obj_loader.h REQUIRED DOC "libtinyobjloader-dev header")
find_path(FORMATIONS_GL_INCLUDE_DIR GL/glcorearb.h GL/osmesa.h REQUIRED DOC "libgl-dev / libosmesa6-dev headers")
find_path(FORMATIONS_EGL_INCLUDE_DIR EGL/egl.h EGL/eglext.h REQUIRED DOC "libegl-dev headers")
find_path(FORMATIONS_ZLIB_INCLUDE_DIR zlib.h REQUIRED DOC "zlib1g-dev header")
get_filename_component(FORMATIONS_MESH_SOURCE_DIR "${CMAKE_CURRENT_SOURCE_DIR}/../assets/meshes" ABSOLUTE)

add_library(formations_render
  src/camera.cpp src/font.cpp src/frame_settings.cpp src/geometry_builders.cpp src/gl_api.cpp
  src/gl_context.cpp src/gl_context_egl.cpp src/gl_context_osmesa.cpp src/gl_frame.cpp
  src/gl_program.cpp src/ground_pass.cpp src/hud_pass.cpp src/mesh.cpp src/mesh_layer.cpp
  src/overlay_pass.cpp src/plots.cpp src/png_encoder_stb.cpp src/png_encoder_zlib.cpp
  src/png_sequence_writer.cpp src/process.cpp src/progress.cpp src/renderer.cpp src/scene.cpp
  src/vehicle_geometry.cpp src/vehicle_pass.cpp src/video.cpp)
add_library(Formations::render ALIAS formations_render)
set_target_properties(formations_render PROPERTIES EXPORT_NAME render OUTPUT_NAME formations_render)
target_include_directories(formations_render PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
# Third-party headers as SYSTEM: their code is not held to our warning flags.
target_include_directories(formations_render SYSTEM PRIVATE
  ${FORMATIONS_STB_INCLUDE_DIR} ${FORMATIONS_TINYOBJ_INCLUDE_DIR} ${FORMATIONS_GL_INCLUDE_DIR}
  ${FORMATIONS_EGL_INCLUDE_DIR} ${FORMATIONS_ZLIB_INCLUDE_DIR})
target_compile_features(formations_render PUBLIC cxx_std_17)
target_compile_definitions(formations_render PRIVATE
  FORMATIONS_SOURCE_MESH_DIR="${FORMATIONS_MESH_SOURCE_DIR}"
  FORMATIONS_INSTALL_MESH_DIR="${CMAKE_INSTALL_FULL_DATADIR}/formations/meshes")
if(BUILD_SHARED_LIBS)
  # A shared library finds the meshes relative to its own installed file (relocatable).
  file(RELATIVE_PATH _formations_lib_to_meshes "${CMAKE_INSTALL_FULL_LIBDIR}" "${CMAKE_INSTALL_FULL_DATADIR}/formations/meshes")
  target_compile_definitions(formations_render PRIVATE FORMATIONS_MESH_DIR_FROM_LIBDIR="${_formations_lib_to_meshes}")
endif()
target_link_libraries(formations_render PRIVATE z ${CMAKE_DL_LIBS} $<BUILD_INTERFACE:formations_warnings>)
install(TARGETS formations_render EXPORT FormationsTargets)
install(DIRECTORY include/formations DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(DIRECTORY ${FORMATIONS_MESH_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_DATADIR}/formations/meshes
        FILES_MATCHING PATTERN "*.obj" PATTERN "*.mtl")
