# ui: the session runner (shared by the console and the run modes of app/run) and the ncurses console.
file(GLOB TG_UI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
if(TG_UI_SOURCES)
  include(${CMAKE_CURRENT_SOURCE_DIR}/ui.cmake OPTIONAL)
endif()
