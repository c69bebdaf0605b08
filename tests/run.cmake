# app/run's units without a simulation: the trial row, the typed reader of a run's files and
# the results page (label: app).
tg_test(json_reader LIBS tg_run LABELS app)
tg_test(trial LIBS tg_run LABELS app)
tg_test(report LIBS tg_run LABELS app)
if(TARGET tg_ui)
  tg_test(console_settings LIBS tg_run tg_ui tg_render LABELS app)
endif()
