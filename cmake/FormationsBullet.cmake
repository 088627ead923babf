# Defines the one imported target through which every Formations file sees Bullet:
# Formations::BulletDouble, Debian's double-precision build (pkg-config module bullet-float64,
# which carries -DBT_USE_DOUBLE_PRECISION). Linking anything else would mix precisions.
if(NOT TARGET Formations::BulletDouble)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(FORMATIONS_BULLET_DOUBLE REQUIRED IMPORTED_TARGET GLOBAL bullet-float64)
  add_library(Formations::BulletDouble INTERFACE IMPORTED GLOBAL)
  target_link_libraries(Formations::BulletDouble INTERFACE PkgConfig::FORMATIONS_BULLET_DOUBLE)
endif()
