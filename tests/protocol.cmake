# The paper's protocol over ROS, end to end, against the simulated world on the dVRK's topics
# (tissueguard-sim-dvrk): capture by teleoperation, calibration phase, calibrate, supervised
# phase with the simulated surgeon answering by pedal, eval --report, and the cross-check with
# the sim backend on the same seeds.
if(TARGET tg_hw_ros1 AND TARGET tissueguard-sim-dvrk AND TARGET tg_run)
  tg_test(protocol LIBS tg_run tg_hw_ros1 tg_crtk_msgs tg_cloud LABELS ros1 TIMEOUT 900)
  if(TARGET protocol_test)
    target_compile_definitions(protocol_test PRIVATE
      TG_SIM_DVRK="$<TARGET_FILE:tissueguard-sim-dvrk>" TG_FAKE_DVRK="$<TARGET_FILE:fake_dvrk>"
      TG_CRTK_PYTHONPATH="${TG_CRTK_PYTHONPATH}")
    target_include_directories(protocol_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fake_dvrk)
    add_dependencies(protocol_test tissueguard-sim-dvrk fake_dvrk tissueguard)
  endif()
endif()
