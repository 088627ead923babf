# A project that uses the installed package the way a user does (as OMPL's tests/cmake_export):
# find_package(Formations), link the namespaced targets, run a tiny simulation.
# Built and run by the ctest test formations_cmake_export (see run.cmake); by hand:
#   cmake --install build --prefix /tmp/formations
#   cmake -S tests/cmake_export -B /tmp/consumer -DCMAKE_PREFIX_PATH=/tmp/formations
#   cmake --build /tmp/consumer && /tmp/consumer/formations_consumer
cmake_minimum_required(VERSION 3.25)
project(FormationsConsumer LANGUAGES CXX)

find_package(Formations 0.1 REQUIRED COMPONENTS core bullet scenario OPTIONAL_COMPONENTS render)
message(STATUS "Formations ${Formations_VERSION} from ${Formations_DIR} (shared libraries: ${Formations_SHARED_LIBS}, "
               "render: ${Formations_render_FOUND})")

add_executable(formations_consumer main.cpp)
# C++17 and double-precision Bullet come with the targets.
target_link_libraries(formations_consumer PRIVATE Formations::bullet Formations::scenario)
if(Formations_render_FOUND)
  # Links only (no GL context is opened): the render library's link interface works for users.
  target_link_libraries(formations_consumer PRIVATE Formations::render)
  target_compile_definitions(formations_consumer PRIVATE FORMATIONS_CONSUMER_RENDER=1)
  # Set by run.cmake for a moved install: render::defaultMeshDir() must find the meshes there.
  set(FORMATIONS_EXPECT_MESHES_UNDER "" CACHE PATH "the install prefix the render library's meshes must be found in")
  if(FORMATIONS_EXPECT_MESHES_UNDER)
    target_compile_definitions(formations_consumer PRIVATE
      FORMATIONS_EXPECT_MESHES_UNDER="${FORMATIONS_EXPECT_MESHES_UNDER}")
  endif()
endif()
