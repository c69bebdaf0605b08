# Tests of the dataset format, scenario files, the simulated world and the dataset generator.
tg_test(dataset LIBS tg_io LABELS sim io TIMEOUT 60)
if(TARGET tg_hw_sim)
  tg_test(tissue LIBS tg_hw_sim tg_config LABELS sim TIMEOUT 300)
  tg_test(sim_camera LIBS tg_hw_sim tg_config LABELS sim TIMEOUT 300)
  tg_test(sim_arm LIBS tg_hw_sim LABELS sim TIMEOUT 60)
  tg_test(scenario LIBS tg_hw_sim tg_config LABELS sim config TIMEOUT 60)
  tg_test(datagen LIBS tg_hw_sim tg_config LABELS sim TIMEOUT 300)
endif()
