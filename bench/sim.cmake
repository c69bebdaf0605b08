# rotation_visibility: how far the tissue's surface moves when the gripper turns, beside
# when it translates (the floor of what a policy can learn about the rotation), as JSON.
if(TARGET tg_hw_sim AND TARGET tg_config)
  add_executable(rotation_visibility ${CMAKE_CURRENT_SOURCE_DIR}/rotation_visibility.cpp)
  target_link_libraries(rotation_visibility PRIVATE tg_hw_sim tg_config tg_warnings)
endif()
