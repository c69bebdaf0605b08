# core: no UI. tg_core is Eigen only and does no I/O; it holds the hardware interfaces the loop
# programs against (Arm, DepthCamera, Teleop, ConsoleInputs, SupervisionSink; namespace hw)
# with the pure command gate and hand-over machine, which the backends in hw/ implement; io/ (tg_io: the file formats),
# policy/ (LibTorch) and cloud/ (PCL) are separate targets so that only their users pay for
# those headers.
add_library(tg_core
  src/uncertainty.cpp
  src/meta_policy.cpp
  src/calibration.cpp
  src/supervisor.cpp
  src/servo_step.cpp
  src/pedal.cpp
  src/frame_gate.cpp
  src/arm.cpp
  src/command_gate.cpp
  src/rest_tracker.cpp
  src/handover.cpp
  src/sampling.cpp
  src/utc_time.cpp
)
target_include_directories(tg_core PUBLIC include)
target_link_libraries(tg_core PUBLIC Eigen3::Eigen PRIVATE tg_warnings)

foreach(part io policy cloud loop)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${part}/CMakeLists.txt AND NOT part IN_LIST TG_DISABLE)
    add_subdirectory(${part})
  endif()
endforeach()
