# tg_ui: the ncurses console only (terminal set-up, key actions, drawing, the setup screen).
# It shows and steers the loop's session (tg_loop) with its own settings (console_settings.h):
# the application converts the configuration into them; the run modes and the composition of
# backend, policy and session are app/run's.
pkg_check_modules(NCURSESW REQUIRED IMPORTED_TARGET ncursesw)
pkg_check_modules(CHAFA REQUIRED IMPORTED_TARGET chafa)
add_library(tg_ui ${TG_UI_SOURCES})
target_include_directories(tg_ui PUBLIC include)
target_link_libraries(tg_ui PUBLIC tg_loop tg_render
                      PRIVATE tg_warnings PkgConfig::NCURSESW PkgConfig::CHAFA Threads::Threads)
