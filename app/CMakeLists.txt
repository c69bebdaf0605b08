# app libraries: the strict YAML configuration (tg_config). The file formats (tg_io) are a
# tier lower, in core/io.
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

file(GLOB TG_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/config/src/*.cpp)
add_library(tg_config ${TG_CONFIG_SOURCES})
target_include_directories(tg_config PUBLIC config/include)
target_link_libraries(tg_config PUBLIC tg_core tg_hw tg_io tg_loop_settings yaml-cpp PRIVATE tg_warnings)
target_compile_definitions(tg_config PRIVATE TG_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")

if(TARGET tg_hw_sim_dvrk)
  add_subdirectory(sim_dvrk)  # tissueguard-sim-dvrk: the simulated world as a dVRK on ROS1
endif()
