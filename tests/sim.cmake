# tg_hw_sim: the simulated world (tissue, camera, arm) and the dataset generator.
if(TARGET tg_hw_sim)
  tg_test(tissue LIBS tg_hw_sim tg_config LABELS sim TIMEOUT 300)
  tg_test(sim_camera LIBS tg_hw_sim tg_config LABELS sim TIMEOUT 300)
  tg_test(sim_arm LIBS tg_hw_sim LABELS sim TIMEOUT 60)
  tg_test(datagen LIBS tg_hw_sim tg_config LABELS sim TIMEOUT 300)
endif()
