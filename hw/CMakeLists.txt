# hw: the Arm / DepthCamera / Teleop interfaces and their backends.
add_library(tg_hw src/arm.cpp src/command_gate.cpp src/handover.cpp)
target_include_directories(tg_hw PUBLIC include)
target_link_libraries(tg_hw PUBLIC tg_core PRIVATE tg_warnings)

if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/sim/CMakeLists.txt AND NOT "sim" IN_LIST TG_DISABLE)
  add_subdirectory(sim)
endif()
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/replay/CMakeLists.txt AND NOT "replay" IN_LIST TG_DISABLE)
  add_subdirectory(replay)
endif()
if(TG_WITH_ROS1 AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/ros1/CMakeLists.txt AND NOT "ros1" IN_LIST TG_DISABLE)
  add_subdirectory(ros1)
endif()
