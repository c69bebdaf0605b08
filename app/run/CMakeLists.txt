# tg_run: composition (backend + policy + session from the configuration: open_session) and
# the run modes above the loop (headless scripts, soak, evaluation suites, the snapshot
# writer). Nothing below includes them.
file(GLOB TG_RUN_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tg_run ${TG_RUN_SOURCES})
target_include_directories(tg_run PUBLIC include)
target_link_libraries(tg_run PUBLIC tg_loop tg_hw tg_config tg_io PRIVATE tg_warnings Threads::Threads)
foreach(lib tg_ui tg_render tg_cloud tg_policy tg_hw_sim tg_hw_replay tg_hw_ros1)
  if(TARGET ${lib})
    target_link_libraries(tg_run PRIVATE ${lib})
    string(TOUPPER ${lib} lib_upper)
    target_compile_definitions(tg_run PRIVATE HAVE_${lib_upper}=1)
  endif()
endforeach()
target_compile_definitions(tg_run PRIVATE TG_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")
