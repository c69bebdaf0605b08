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

# The backends register themselves by name (src/backends/<name>.cpp, backend_registry.h),
# each built only when its hardware library is. Nothing refers to a registration by name,
# so a static library would drop them: they are object files that every consumer of tg_run
# links.
set(TG_RUN_BACKENDS)
set(TG_RUN_BACKEND_LIBS)
foreach(pair "sim:tg_hw_sim" "replay:tg_hw_replay" "dvrk:tg_hw_ros1")
  string(REPLACE ":" ";" pair "${pair}")
  list(GET pair 0 name)
  list(GET pair 1 lib)
  if(TARGET ${lib})
    list(APPEND TG_RUN_BACKENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/backends/${name}.cpp)
    list(APPEND TG_RUN_BACKEND_LIBS ${lib})
  endif()
endforeach()
if(TG_RUN_BACKENDS)
  add_library(tg_run_backends OBJECT ${TG_RUN_BACKENDS})
  target_include_directories(tg_run_backends PRIVATE include)
  target_link_libraries(tg_run_backends PRIVATE tg_loop tg_hw tg_config tg_io tg_warnings
                        ${TG_RUN_BACKEND_LIBS})
  target_sources(tg_run INTERFACE $<TARGET_OBJECTS:tg_run_backends>)
  target_link_libraries(tg_run PUBLIC ${TG_RUN_BACKEND_LIBS})
endif()
