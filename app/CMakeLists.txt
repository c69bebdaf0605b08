# app libraries: strict YAML configuration (tg_config) and file formats (tg_io).
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)

file(GLOB TG_CONFIG_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/config/src/*.cpp)
add_library(tg_config ${TG_CONFIG_SOURCES})
target_include_directories(tg_config PUBLIC config/include)
target_link_libraries(tg_config PUBLIC tg_core tg_hw yaml-cpp PRIVATE tg_warnings)
target_compile_definitions(tg_config PRIVATE TG_SOURCE_DIR_DEFAULT="${PROJECT_SOURCE_DIR}")

file(GLOB TG_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/io/src/*.cpp)
add_library(tg_io ${TG_IO_SOURCES})
target_include_directories(tg_io PUBLIC io/include)
target_link_libraries(tg_io PUBLIC tg_core nlohmann_json::nlohmann_json PRIVATE tg_warnings)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/io/io.cmake)
  include(${CMAKE_CURRENT_SOURCE_DIR}/io/io.cmake)
endif()
