# A project that uses the installed package the way a user does (as OMPL's tests/cmake_export):
# find_package(Formations), link the namespaced targets, run a tiny simulation.
# Built and run by the ctest test formations_cmake_export (see run.cmake); by hand:
#   cmake --install build --prefix /tmp/formations
#   cmake -S tests/cmake_export -B /tmp/consumer -DCMAKE_PREFIX_PATH=/tmp/formations \
#         [-DFORMATIONS_CONSUMER_ADAPTER=bullet|bullet_double]
#   cmake --build /tmp/consumer && /tmp/consumer/formations_consumer
cmake_minimum_required(VERSION 3.25)
project(FormationsConsumer LANGUAGES CXX)

# The adapter, and the Bullet beside it, as a user of each precision writes it.
set(FORMATIONS_CONSUMER_ADAPTER bullet_double CACHE STRING
    "bullet (Debian's default Bullet, find_package(Bullet)) or bullet_double (bullet-float64)")
if(FORMATIONS_CONSUMER_ADAPTER STREQUAL "bullet")
  find_package(Bullet REQUIRED)  # the default, single precision
  find_package(Formations 0.1 REQUIRED COMPONENTS core bullet scenario OPTIONAL_COMPONENTS render)
elseif(FORMATIONS_CONSUMER_ADAPTER STREQUAL "bullet_double")
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(BULLET_DOUBLE REQUIRED IMPORTED_TARGET bullet-float64)
  find_package(Formations 0.1 REQUIRED COMPONENTS core bullet_double scenario OPTIONAL_COMPONENTS render)
else()
  message(FATAL_ERROR "FORMATIONS_CONSUMER_ADAPTER=${FORMATIONS_CONSUMER_ADAPTER}: expected bullet or bullet_double")
endif()
message(STATUS "Formations ${Formations_VERSION} from ${Formations_DIR} (shared libraries: ${Formations_SHARED_LIBS}, "
               "render: ${Formations_render_FOUND})")

add_executable(formations_consumer main.cpp)
# C++17 comes with the targets.
if(FORMATIONS_CONSUMER_ADAPTER STREQUAL "bullet")
  target_include_directories(formations_consumer PRIVATE ${BULLET_INCLUDE_DIRS})
  target_link_libraries(formations_consumer PRIVATE ${BULLET_LIBRARIES} Formations::bullet Formations::scenario)
  target_compile_definitions(formations_consumer PRIVATE FORMATIONS_CONSUMER_DOUBLE=0)
else()
  target_link_libraries(formations_consumer PRIVATE PkgConfig::BULLET_DOUBLE Formations::bullet_double Formations::scenario)
  target_compile_definitions(formations_consumer PRIVATE FORMATIONS_CONSUMER_DOUBLE=1)
endif()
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
