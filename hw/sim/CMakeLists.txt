# tg_hw_sim: the simulated world (Bullet FEM tissue, simulated PSM and depth camera), the
# default hardware backend and the source of training data.
#
# Debian's libbullet-dev ships both a single- and a double-precision build (the latter with
# BulletConfig-float64.cmake and *-float64 libraries). The FEM solve is better conditioned in
# double precision, so prefer it; BULLET_DEFINITIONS carries -DBT_USE_DOUBLE_PRECISION then,
# which every translation unit that includes Bullet headers must see.
find_package(Bullet CONFIG REQUIRED CONFIGS BulletConfig-float64.cmake BulletConfig.cmake)
pkg_check_modules(OSMESA IMPORTED_TARGET osmesa)

set(TG_BULLET_LIBS)
foreach(lib LinearMath BulletCollision BulletDynamics BulletSoftBody)
  set(name ${lib})
  if(BULLET_DEFINITIONS MATCHES "BT_USE_DOUBLE_PRECISION")
    set(name ${lib}-float64)
  endif()
  find_library(TG_BULLET_${lib} NAMES ${name} HINTS ${BULLET_ROOT_DIR}/${BULLET_LIBRARY_DIRS} REQUIRED)
  list(APPEND TG_BULLET_LIBS ${TG_BULLET_${lib}})
endforeach()
message(STATUS "tg_hw_sim: Bullet ${BULLET_VERSION_STRING} ${BULLET_DEFINITIONS}")

file(GLOB TG_HW_SIM_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tg_hw_sim ${TG_HW_SIM_SOURCES})
target_include_directories(tg_hw_sim PUBLIC include)
target_include_directories(tg_hw_sim SYSTEM PRIVATE ${BULLET_ROOT_DIR}/${BULLET_INCLUDE_DIR})
separate_arguments(TG_BULLET_DEFS UNIX_COMMAND "${BULLET_DEFINITIONS}")
string(REPLACE "-D" "" TG_BULLET_DEFS "${TG_BULLET_DEFS}")
target_compile_definitions(tg_hw_sim PRIVATE ${TG_BULLET_DEFS})
target_link_libraries(tg_hw_sim PUBLIC tg_core tg_hw tg_io tg_cloud Threads::Threads
                      PRIVATE tg_warnings yaml-cpp ${TG_BULLET_LIBS})
if(OSMESA_FOUND)
  target_link_libraries(tg_hw_sim PRIVATE PkgConfig::OSMESA)
  target_compile_definitions(tg_hw_sim PRIVATE TG_HAVE_OSMESA=1)
endif()
