# The backend registry of tg_run (the registrations are linked in with it).
tg_test(backend_registry LIBS tg_run)
