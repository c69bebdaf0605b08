# hw: the backends that implement core's hardware interfaces (core/arm.h, depth_camera.h,
# teleop.h), and their typed options (tg_hw: headers only).
add_library(tg_hw INTERFACE)
target_include_directories(tg_hw INTERFACE include)
target_link_libraries(tg_hw INTERFACE tg_core)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt AND NOT "sim" IN_LIST TG_DISABLE)
  add_subdirectory(sim)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/replay/CMakeLists.txt AND NOT "replay" IN_LIST TG_DISABLE)
  add_subdirectory(replay)
endif()
if(TG_WITH_ROS1 AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ros1/CMakeLists.txt AND NOT "ros1" IN_LIST TG_DISABLE)
  add_subdirectory(ros1)
endif()
if(TARGET tg_hw_sim AND TARGET tg_hw_ros1 AND NOT "sim_dvrk" IN_LIST TG_DISABLE)
  add_subdirectory(sim_dvrk)  # the simulated world on the dVRK's ROS topics
endif()
