# DeformerNet (core/policy). Three executables only: each links LibTorch (slow to link),
# none includes torch headers (fast to compile). Label `torch` for selecting them.
if(TARGET tg_policy)
  tg_test(deformernet LIBS tg_policy tg_io LABELS torch TIMEOUT 300)
  tg_test(model_file LIBS tg_policy LABELS torch TIMEOUT 120)
  tg_test(torchscript_import LIBS tg_policy LABELS torch TIMEOUT 300)
endif()
