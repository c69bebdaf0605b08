# Console tests: the key table, the text widgets (braille plots, banner, chafa cells) and
# the screen itself in tmux (over a scripted session, and over the real `tissueguard
# console` on the simulated backend).
if(TARGET tg_ui)
  tg_test(keymap LIBS tg_ui LABELS console TIMEOUT 60)
  tg_test(setup_screen LIBS tg_ui LABELS console TIMEOUT 60)
  tg_test(trial_prompt LIBS tg_ui LABELS console TIMEOUT 60)
  tg_test(console_actions LIBS tg_ui LABELS console TIMEOUT 60)
  tg_test(console_widgets LIBS tg_ui tg_render LABELS console TIMEOUT 60)
  tg_test(console_header LIBS tg_ui LABELS console TIMEOUT 60)
  tg_test(console_state_line LIBS tg_ui LABELS console TIMEOUT 60)
  add_executable(console_fake ${CMAKE_CURRENT_SOURCE_DIR}/console_fake_main.cpp)
  target_link_libraries(console_fake PRIVATE tg_ui tg_render tg_warnings)
  set_target_properties(console_fake PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  tg_test(console_tmux LABELS console integration TIMEOUT 240)
  target_compile_definitions(console_tmux_test PRIVATE
    TG_CONSOLE_FAKE="$<TARGET_FILE:console_fake>"
    TG_TISSUEGUARD_BIN="${CMAKE_BINARY_DIR}/bin/tissueguard")
  add_dependencies(console_tmux_test console_fake)
  if(TARGET tg_policy)
    # The real-console case writes a random-weight ensemble as its fixture.
    target_link_libraries(console_tmux_test PRIVATE tg_policy)
    target_compile_definitions(console_tmux_test PRIVATE TG_CONSOLE_HAVE_POLICY=1)
    if(TARGET tg_run)
      # The trial-list case reads the run directory it wrote.
      target_link_libraries(console_tmux_test PRIVATE tg_run)
      target_compile_definitions(console_tmux_test PRIVATE TG_CONSOLE_HAVE_RUN=1)
    endif()
  endif()
endif()
