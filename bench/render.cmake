# render_bench: render time for 2 x 1024 points and the console frame (render + chafa +
# ncurses draw), printed as one JSON object.
if(TARGET tg_render AND TARGET tg_ui)
  add_executable(render_bench ${CMAKE_CURRENT_SOURCE_DIR}/render_bench.cpp)
  pkg_check_modules(NCURSESW_BENCH REQUIRED IMPORTED_TARGET ncursesw)
  target_link_libraries(render_bench PRIVATE tg_render tg_ui tg_warnings PkgConfig::NCURSESW_BENCH)
endif()
