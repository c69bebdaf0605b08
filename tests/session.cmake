tg_test(session LIBS tg_ui)
