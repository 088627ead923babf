# Render tests: OSMesa frames read back with stb_image; EGL compared where it initialises.
formations_add_test(formations_render_test
  SOURCES test_render.cpp test_camera.cpp test_png_writer.cpp test_tools.cpp test_geometry.cpp
    test_vehicle_geometry.cpp
  LIBS Formations::render)
# test_geometry.cpp and test_vehicle_geometry.cpp check the renderer's internal CPU geometry.
target_include_directories(formations_render_test PRIVATE ${PROJECT_SOURCE_DIR}/render/src)
find_path(FORMATIONS_STB_IMAGE_DIR stb_image.h PATH_SUFFIXES stb REQUIRED DOC "libstb-dev (stb_image.h)")
target_include_directories(formations_render_test SYSTEM PRIVATE ${FORMATIONS_STB_IMAGE_DIR})

# Frames per second at 1280×720 with 50 vehicles: render only, encode only, whole pipeline.
# Not run by ctest: build and run build/tests/render/formations_render_bench.
find_package(benchmark QUIET)
if(benchmark_FOUND)
  add_executable(formations_render_bench bench_render.cpp)
  target_link_libraries(formations_render_bench PRIVATE Formations::render benchmark::benchmark formations_warnings)
endif()

# Visual check: formations_render_check OUT.png [width height camera kind followers t gl]
add_executable(formations_render_check render_check.cpp)
target_link_libraries(formations_render_check PRIVATE Formations::render formations_warnings)
