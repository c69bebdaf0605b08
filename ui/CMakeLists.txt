# ui: the ncurses console.
file(GLOB TG_UI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(TG_UI_SOURCES AND TARGET tg_loop AND TARGET tg_render)
  include(${CMAKE_CURRENT_SOURCE_DIR}/ui.cmake OPTIONAL)
endif()
