# End-to-end headless runs on the simulated backend (label: torch, sim).
tg_test(headless LIBS tg_policy tg_io tg_hw_sim LABELS torch sim TIMEOUT 900)
if(TARGET headless_test)
  add_dependencies(headless_test tissueguard)
endif()
tg_test(eval LIBS tg_policy LABELS torch sim TIMEOUT 900)
if(TARGET eval_test)
  add_dependencies(eval_test tissueguard)
endif()
