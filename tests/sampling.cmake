# The network's input path: sampling and the manipulation channel (tg_core), and that the
# dataset generator (tg_hw_sim) makes its samples as the loop (tg_loop) makes its input.
if(TARGET tg_hw_sim AND TARGET tg_loop)
  tg_test(sampling LIBS tg_core tg_hw_sim tg_loop LABELS sim TIMEOUT 60)
endif()
