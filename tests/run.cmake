# app/run's units without a simulation: the trial row, the typed reader of a run's files and
# the results page (label: app).
tg_test(json_reader LIBS tg_run LABELS app)
tg_test(trial LIBS tg_run LABELS app)
tg_test(report LIBS tg_run LABELS app)
