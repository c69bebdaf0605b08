# tg_config: the strict configuration and the scenario files it reads.
tg_test(config LIBS tg_config)
if(TARGET tg_hw_sim)
  tg_test(scenario LIBS tg_hw_sim tg_config LABELS sim config TIMEOUT 60)
endif()
