# Reliability and safety: bad input through the real binary, injected faults on the
# simulated backend, crash safety (SIGKILL mid-episode, terminal restore). They run the
# tissueguard binary (TG_BIN) and write a small random ensemble, hence tg_policy.
if(TARGET tg_ui AND TARGET tg_policy AND TARGET tg_cloud)
  foreach(unit bad_input fault_injection crash_safety soak)
    tg_test(${unit} LIBS tg_policy tg_cloud tg_io LABELS reliability integration torch TIMEOUT 300)
    if(TARGET ${unit}_test)
      add_dependencies(${unit}_test tissueguard)
    endif()
  endforeach()
  if(TARGET crash_safety_test AND TARGET console_fake)
    target_compile_definitions(crash_safety_test PRIVATE TG_CONSOLE_FAKE="$<TARGET_FILE:console_fake>")
    add_dependencies(crash_safety_test console_fake)
  elseif(TARGET crash_safety_test)
    target_compile_definitions(crash_safety_test PRIVATE TG_CONSOLE_FAKE="")
  endif()
endif()

# libFuzzer targets (clang, -DTG_FUZZ=ON only; `make fuzz`).
include(${CMAKE_CURRENT_SOURCE_DIR}/fuzz/fuzz.cmake)
