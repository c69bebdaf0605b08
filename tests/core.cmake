# tg_core: the uncertainty core, meta-policy, calibration, supervisor, step planning, the
# gates and the hand-over machine; and the command line (the binary's own flags).
tg_test(uncertainty LIBS tg_core)
tg_test(meta_policy LIBS tg_core)
tg_test(calibration LIBS tg_core)
tg_test(supervisor LIBS tg_core)
tg_test(pedal LIBS tg_core)
tg_test(servo_step LIBS tg_core)
tg_test(command_gate LIBS tg_core)
tg_test(frame_gate LIBS tg_core)
tg_test(handover LIBS tg_core)
tg_test(utc_time LIBS tg_core)
tg_test(cli LIBS tg_core)
add_dependencies(cli_test tissueguard)
