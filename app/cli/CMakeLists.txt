# The one executable. Every file in commands/ registers one subcommand (see command.h), so
# adding a subcommand is adding a file. Each optional library is linked when it exists.
file(GLOB TG_COMMAND_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/commands/*.cpp)
add_executable(tissueguard main.cpp command.cpp ${TG_COMMAND_SOURCES})
target_include_directories(tissueguard PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(tissueguard PRIVATE TG_VERSION_STRING="${PROJECT_VERSION}")
target_link_libraries(tissueguard PRIVATE tg_core tg_config tg_io tg_warnings)
foreach(lib tg_policy tg_train tg_cloud tg_loop tg_hw_sim tg_hw_replay tg_hw_ros1 tg_render tg_ui tg_run)
  if(TARGET ${lib})
    target_link_libraries(tissueguard PRIVATE ${lib})
    string(TOUPPER ${lib} lib_upper)
    target_compile_definitions(tissueguard PRIVATE HAVE_${lib_upper}=1)
  endif()
endforeach()
