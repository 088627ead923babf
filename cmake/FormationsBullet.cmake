# Defines the imported targets through which every Formations file sees Bullet, one per Debian
# build of Bullet (each found by pkg-config; either may be missing):
#   Formations::BulletSingle  the default single-precision build (pkg-config module bullet,
#                             the libraries find_package(Bullet) gives as ${BULLET_LIBRARIES});
#   Formations::BulletDouble  the double-precision build (pkg-config module bullet-float64,
#                             which carries -DBT_USE_DOUBLE_PRECISION).
# Each carries INTERFACE_FORMATIONS_BULLET_PRECISION (single or double), a string CMake requires
# to agree over everything one target links (COMPATIBLE_INTERFACE_STRING): a target that links
# both builds, or one build and the other precision's adapter, fails at generate time.
#
# Used by the build and, installed beside FormationsConfig.cmake, by find_package(Formations).
# It never fails by itself: whoever includes it checks `TARGET Formations::Bullet{Single,Double}`.
find_package(PkgConfig QUIET)
foreach(_formations_precision IN ITEMS Single Double)
  if(_formations_precision STREQUAL "Single")
    set(_formations_module bullet)
  else()
    set(_formations_module bullet-float64)
  endif()
  string(TOUPPER "FORMATIONS_BULLET_${_formations_precision}" _formations_prefix)
  if(NOT TARGET Formations::Bullet${_formations_precision} AND PKG_CONFIG_FOUND)
    pkg_check_modules(${_formations_prefix} QUIET IMPORTED_TARGET GLOBAL ${_formations_module})
    if(TARGET PkgConfig::${_formations_prefix})
      add_library(Formations::Bullet${_formations_precision} INTERFACE IMPORTED GLOBAL)
      target_link_libraries(Formations::Bullet${_formations_precision} INTERFACE PkgConfig::${_formations_prefix})
      string(TOLOWER "${_formations_precision}" _formations_lower)
      set_target_properties(Formations::Bullet${_formations_precision} PROPERTIES
        INTERFACE_FORMATIONS_BULLET_PRECISION ${_formations_lower}
        COMPATIBLE_INTERFACE_STRING FORMATIONS_BULLET_PRECISION)
      if(NOT ${_formations_prefix}_REPORTED)
        message(STATUS "Found ${_formations_lower}-precision Bullet ${${_formations_prefix}_VERSION} (${_formations_module})")
        set(${_formations_prefix}_REPORTED TRUE CACHE INTERNAL "")
      endif()
    endif()
  endif()
endforeach()
unset(_formations_precision)
unset(_formations_module)
unset(_formations_prefix)
unset(_formations_lower)

# formations_bullet_mix_check(ADAPTER PRECISION): the compile definition that an adapter target
# (single or double) puts on whoever links it, set when that target also links, by name or path,
# the other precision's Bullet libraries (libBulletDynamics.so beside the double adapter, or
# libBulletDynamics-float64.so beside the single one). The adapter's headers then stop the
# build with #error naming both precisions. CMake sees only what the consumer lists in
# target_link_libraries; libraries reached through other targets are left to the headers'
# static_assert and inline namespace.
function(formations_bullet_mix_check adapter precision)
  set(libs "(LinearMath|BulletCollision|BulletDynamics|BulletSoftBody|BulletInverseDynamics|Bullet3Common)")
  if(precision STREQUAL "double")
    # Plain names and paths without -float64: Debian's single-precision libraries.
    set(other "(^|/|^-l)(lib)?${libs}(\\.so[.0-9]*|\\.a)?$")
    set(define FORMATIONS_BULLET_MIXED_SINGLE_LIBRARIES)
  else()
    set(other "(^|/|^-l)(lib)?${libs}-float64(\\.so[.0-9]*|\\.a)?$")
    set(define FORMATIONS_BULLET_MIXED_DOUBLE_LIBRARIES)
  endif()
  set_property(TARGET ${adapter} APPEND PROPERTY INTERFACE_COMPILE_DEFINITIONS
    "$<$<BOOL:$<FILTER:$<TARGET_PROPERTY:LINK_LIBRARIES>,INCLUDE,${other}>>:${define}>")
endfunction()
