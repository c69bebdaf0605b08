# The dVRK configuration (config/dvrk.yaml) and the whole session on the dVRK backend against
# the fake dVRK (tests/fake_dvrk) on a real ROS graph: the defaults that must work on a PSM.
# fake_dvrk is defined in ros1.cmake (included after this file); targets resolve at generate time.
if(TARGET tg_hw_ros1 AND TARGET tg_ui)
  tg_test(dvrk_config LIBS tg_run tg_ui tg_hw_ros1 tg_cloud LABELS ros1)
  foreach(unit dvrk_session)
    if(NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${unit}_test.cpp)
      continue()
    endif()
    tg_test(${unit} LIBS tg_run tg_ui tg_hw_ros1 tg_crtk_msgs tg_cloud LABELS ros1 TIMEOUT 240)
    target_compile_definitions(${unit}_test PRIVATE
      TG_FAKE_DVRK="$<TARGET_FILE:fake_dvrk>" TG_CRTK_PYTHONPATH="${TG_CRTK_PYTHONPATH}")
    target_include_directories(${unit}_test PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/fake_dvrk)
    add_dependencies(${unit}_test fake_dvrk)
  endforeach()
endif()
