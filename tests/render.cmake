# Renderer, PNG and plot tests (tg_render).
if(TARGET tg_render)
  tg_test(renderer LIBS tg_render LABELS render TIMEOUT 60)
  tg_test(png LIBS tg_render tg_io LABELS render TIMEOUT 60)
  tg_test(plot LIBS tg_render LABELS render TIMEOUT 60)
endif()
if(TARGET tg_render AND TARGET tg_cloud)
  tg_test(snapshot_cli LIBS tg_render LABELS render cli TIMEOUT 60)
  if(TARGET snapshot_cli_test AND TARGET tissueguard)
    add_dependencies(snapshot_cli_test tissueguard)  # it runs the binary's snapshot command
  endif()
endif()
