# tg_ui: the session runner (console and headless share it) and the ncurses console.
pkg_check_modules(NCURSESW REQUIRED IMPORTED_TARGET ncursesw)
pkg_check_modules(CHAFA REQUIRED IMPORTED_TARGET chafa)
add_library(tg_ui ${TG_UI_SOURCES})
target_include_directories(tg_ui PUBLIC include)
target_link_libraries(tg_ui PUBLIC tg_core tg_hw tg_config tg_io
                      PRIVATE tg_warnings PkgConfig::NCURSESW PkgConfig::CHAFA Threads::Threads)
# The backends, the network, the renderer and PCL are the implementation's: a user of
# tg_ui (the executable, a test) links what it uses itself.
foreach(lib tg_render tg_cloud tg_policy tg_hw_sim tg_hw_replay tg_hw_ros1)
  if(TARGET ${lib})
    target_link_libraries(tg_ui PRIVATE ${lib})
    string(TOUPPER ${lib} lib_upper)
    target_compile_definitions(tg_ui PRIVATE HAVE_${lib_upper}=1)
  endif()
endforeach()
target_compile_definitions(tg_ui PRIVATE TG_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")
