# tg_run: the run modes end to end on the simulated backend (headless scripts, eval suites,
# the documented examples), and its units without a simulation (the trial row, the typed
# reader of a run's files, the results page, the console's settings).
# The backend registry of tg_run (the registrations are linked in with it).
tg_test(backend_registry LIBS tg_run)
tg_test(json_reader LIBS tg_run)
tg_test(trial LIBS tg_run)
tg_test(report LIBS tg_run)
tg_test(compare LIBS tg_run)
if(TARGET tg_ui)
  tg_test(console_settings LIBS tg_run tg_ui tg_render)
endif()
tg_test(headless LIBS tg_policy tg_io tg_hw_sim tg_config LABELS torch sim TIMEOUT 900)
if(TARGET headless_test)
  add_dependencies(headless_test tissueguard)
endif()
tg_test(eval LIBS tg_policy tg_run LABELS torch sim TIMEOUT 900)
if(TARGET eval_test)
  add_dependencies(eval_test tissueguard)
endif()
# The documented examples, run as shipped (the default config, the shipped ensemble).
if(TARGET tg_hw_sim AND TARGET tg_policy)
  tg_test(examples LABELS torch sim TIMEOUT 600)
  if(TARGET examples_test)
    add_dependencies(examples_test tissueguard)
  endif()
endif()
