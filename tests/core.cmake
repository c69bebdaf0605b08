# Foundation: the uncertainty core, meta-policy, calibration, supervisor, step planning,
# the strict config loader, the episode record and the command line.
tg_test(uncertainty LIBS tg_core)
tg_test(meta_policy LIBS tg_core)
tg_test(calibration LIBS tg_core)
tg_test(supervisor LIBS tg_core)
tg_test(pedal LIBS tg_core)
tg_test(servo_step LIBS tg_core)
tg_test(config LIBS tg_config)
tg_test(episode_record LIBS tg_io)
tg_test(cli LIBS tg_core)
add_dependencies(cli_test tissueguard)
