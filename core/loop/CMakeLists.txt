# tg_loop: the supervised servo loop (Session: sense -> pre-process -> ensemble -> u(t) ->
# meta-policy -> command | hold | hand over, one ControlCycle per tick, its observers keeping
# the record and the episode's numbers), the backend interfaces it runs on, goal capture and
# the simulated surgeon's driver. It programs against core's hardware interfaces and takes
# typed settings (servo_settings.h); it never sees the configuration file, a backend, the
# network's implementation or the screen.
file(GLOB TG_LOOP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(NOT TARGET tg_cloud)
  message(STATUS "tg_loop left out: it needs tg_cloud (PCL)")
  return()
endif()
# The settings alone (plain structs over tg_core), for the configuration's parser.
add_library(tg_loop_settings INTERFACE)
target_include_directories(tg_loop_settings INTERFACE include)
target_link_libraries(tg_loop_settings INTERFACE tg_core)

find_package(nlohmann_json 3 REQUIRED)
add_library(tg_loop ${TG_LOOP_SOURCES})
target_include_directories(tg_loop PUBLIC include)
target_link_libraries(tg_loop PUBLIC tg_core tg_io tg_cloud tg_loop_settings
                      PRIVATE tg_warnings nlohmann_json::nlohmann_json Threads::Threads)
