# render: OSMesa off-screen point-cloud renderer, cairo plots, libpng export.
file(GLOB TG_RENDER_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(TG_RENDER_SOURCES)
  include(${CMAKE_CURRENT_SOURCE_DIR}/render.cmake OPTIONAL)
endif()
