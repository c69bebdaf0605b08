# The loop library (tg_loop): its pipeline on its own, the control cycle's typed results, and
# the session against a scripted policy and in-memory devices. All link only the loop.
tg_test(session LIBS tg_loop)
tg_test(control_cycle LIBS tg_loop)
tg_test(step_pipeline LIBS tg_loop)
