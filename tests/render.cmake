# Renderer, PNG and plot tests (tg_render).
if(TARGET tg_render)
  tg_test(renderer LIBS tg_render LABELS render TIMEOUT 60)
  tg_test(png LIBS tg_render LABELS render TIMEOUT 60)
  tg_test(plot LIBS tg_render LABELS render TIMEOUT 60)
endif()
