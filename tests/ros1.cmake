# The dVRK backend over ROS1 against a real ROS graph on loopback: each test starts its own
# rosmaster on a free port and the fake dVRK (tests/fake_dvrk), and stops both.
if(TARGET tg_hw_ros1)
  add_executable(fake_dvrk ${CMAKE_CURRENT_SOURCE_DIR}/fake_dvrk/fake_dvrk.cpp)
  target_link_libraries(fake_dvrk PRIVATE tg_crtk_msgs Eigen3::Eigen Threads::Threads tg_warnings)
  set_target_properties(fake_dvrk PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  foreach(unit ros1_arm ros1_camera ros1_handover)
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${unit}_test.cpp)
      continue()
    endif()
    tg_test(${unit} LIBS tg_hw_ros1 tg_crtk_msgs tg_config LABELS ros1 TIMEOUT 180)
    target_compile_definitions(${unit}_test PRIVATE
      TG_FAKE_DVRK="$<TARGET_FILE:fake_dvrk>" TG_CRTK_PYTHONPATH="${TG_CRTK_PYTHONPATH}")
    target_include_directories(${unit}_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fake_dvrk
                                                     ${PROJECT_SOURCE_DIR}/hw/ros1/src)
    add_dependencies(${unit}_test fake_dvrk)
  endforeach()
endif()
