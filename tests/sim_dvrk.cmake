# The simulated world on the dVRK's ROS topics (tissueguard-sim-dvrk, hw/sim_dvrk) against a
# real ROS graph on loopback (tests/fake_dvrk/ros_graph.h starts rosmaster); the test talks to
# the node with roscpp directly, as the dvrk backend would.
if(TARGET tg_hw_sim_dvrk AND TARGET tissueguard-sim-dvrk AND TARGET fake_dvrk)
  tg_test(sim_dvrk LIBS tg_hw_sim tg_hw_sim_dvrk tg_config tg_crtk_msgs LABELS ros1 TIMEOUT 180)
  if(TARGET sim_dvrk_test)
    # ros_graph.h names the fake dVRK; this test starts the sim node itself.
    target_compile_definitions(sim_dvrk_test PRIVATE
      TG_SIM_DVRK="$<TARGET_FILE:tissueguard-sim-dvrk>" TG_FAKE_DVRK="$<TARGET_FILE:fake_dvrk>"
      TG_CRTK_PYTHONPATH="${TG_CRTK_PYTHONPATH}")
    target_include_directories(sim_dvrk_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fake_dvrk)
    add_dependencies(sim_dvrk_test tissueguard-sim-dvrk)
  endif()
endif()
