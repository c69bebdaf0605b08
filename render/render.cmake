# tg_render: OSMesa off-screen renderer of point clouds, libpng export, cairo plots.
# Depends on Eigen only from the project side: it renders data, it knows nothing of ui or hw;
# PNG files go through tg_io's checked, atomic output files.
pkg_check_modules(OSMESA REQUIRED IMPORTED_TARGET osmesa)
pkg_check_modules(CAIRO REQUIRED IMPORTED_TARGET cairo)
find_package(PNG REQUIRED)

add_library(tg_render ${TG_RENDER_SOURCES})
target_include_directories(tg_render PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(tg_render PUBLIC tg_core Eigen3::Eigen Threads::Threads
                      PRIVATE tg_warnings tg_io PkgConfig::OSMESA PkgConfig::CAIRO PNG::PNG)
