# The loop library (tg_loop): its pipeline on its own, and the session against a scripted
# policy and in-memory devices. Both link only the loop.
tg_test(session LIBS tg_loop)
tg_test(step_pipeline LIBS tg_loop)
