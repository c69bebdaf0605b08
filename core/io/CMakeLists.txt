# tg_io: the file formats (datasets, frame logs, episode records and their schema, checked
# output files) and the strict YAML loader. A tier below the policy and the backends, which
# read and write them; it knows nothing of the configuration or the screen.
find_package(yaml-cpp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
file(GLOB TG_IO_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(tg_io ${TG_IO_SOURCES})
target_include_directories(tg_io PUBLIC include)
target_link_libraries(tg_io PUBLIC tg_core nlohmann_json::nlohmann_json yaml-cpp PRIVATE tg_warnings)
