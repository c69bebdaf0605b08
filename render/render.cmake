# tg_render: OSMesa off-screen renderer of point clouds, libpng export, cairo plots, and the
# pictures of a session's snapshot (session_view.h, over tg_loop's snapshot). It renders data
# and knows nothing of ui, hw or the configuration; PNG files go through tg_io's checked,
# atomic output files.
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
find_package(PNG REQUIRED)

if(NOT TARGET tg_loop)
  list(FILTER TG_RENDER_SOURCES EXCLUDE REGEX "session_view\\.cpp$")
endif()
add_library(tg_render ${TG_RENDER_SOURCES})
target_include_directories(tg_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tg_render PUBLIC tg_core Eigen3::Eigen Threads::Threads
                      PRIVATE tg_warnings tg_io PkgConfig::OSMESA PkgConfig::CAIRO PNG::PNG)
if(TARGET tg_loop)
  target_link_libraries(tg_render PUBLIC tg_loop)
endif()
