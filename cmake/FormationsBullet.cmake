# Defines the one imported target through which every Formations file sees Bullet:
# Formations::BulletDouble, Debian's double-precision build (pkg-config module bullet-float64,
# which carries -DBT_USE_DOUBLE_PRECISION). Linking anything else would mix precisions.
#
# Used by the build and, installed beside FormationsConfig.cmake, by find_package(Formations).
# It never fails by itself: whoever includes it checks `TARGET Formations::BulletDouble`.
if(NOT TARGET Formations::BulletDouble)
  find_package(PkgConfig QUIET)
  if(PKG_CONFIG_FOUND)
    pkg_check_modules(FORMATIONS_BULLET_DOUBLE QUIET IMPORTED_TARGET GLOBAL bullet-float64)
  endif()
  if(TARGET PkgConfig::FORMATIONS_BULLET_DOUBLE)
    add_library(Formations::BulletDouble INTERFACE IMPORTED GLOBAL)
    target_link_libraries(Formations::BulletDouble INTERFACE PkgConfig::FORMATIONS_BULLET_DOUBLE)
    if(NOT FORMATIONS_BULLET_DOUBLE_REPORTED)
      message(STATUS "Found double-precision Bullet ${FORMATIONS_BULLET_DOUBLE_VERSION} (bullet-float64)")
      set(FORMATIONS_BULLET_DOUBLE_REPORTED TRUE CACHE INTERNAL "")
    endif()
  endif()
endif()
