# DeformerNet (core/policy). Each executable links LibTorch (slow to link); only
# fused_encoders and fused_backward include torch headers (they check internal kernels
# against the LibTorch path at float64). Label `torch` for selecting them.
if(TARGET tg_policy)
  tg_test(deformernet LIBS tg_policy tg_train tg_io LABELS torch TIMEOUT 300)
  tg_test(model_file LIBS tg_policy LABELS torch TIMEOUT 120)
  tg_test(geometry LIBS tg_policy LABELS torch TIMEOUT 120)
  tg_test(torchscript_import LIBS tg_policy LABELS torch TIMEOUT 300)
  # `tissueguard bench` through the binary: what a run reports about its host.
  tg_test(bench LIBS tg_core LABELS torch TIMEOUT 120)
  if(TARGET bench_test)
    add_dependencies(bench_test tissueguard)
  endif()
  find_package(Torch REQUIRED)
  tg_test(fused_encoders LIBS tg_policy ${TORCH_LIBRARIES} LABELS torch TIMEOUT 300)
  if(TARGET fused_encoders_test)
    target_include_directories(fused_encoders_test PRIVATE ${PROJECT_SOURCE_DIR}/core/policy/src)
    target_include_directories(fused_encoders_test SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  endif()
  # The kNN selection is internal to core/policy (src/knn.h); its test needs no torch headers.
  tg_test(knn LIBS tg_policy LABELS torch TIMEOUT 120)
  if(TARGET knn_test)
    target_include_directories(knn_test PRIVATE ${PROJECT_SOURCE_DIR}/core/policy/src)
  endif()
  # The training levels' task hand-out is internal too (src/parallel_tasks.h); it includes
  # only ATen's parallel header, whose loops need OpenMP as tg_policy's do.
  tg_test(parallel_tasks LIBS tg_policy ${TORCH_LIBRARIES} LABELS torch TIMEOUT 120)
  if(TARGET parallel_tasks_test)
    target_include_directories(parallel_tasks_test PRIVATE ${PROJECT_SOURCE_DIR}/core/policy/src)
    target_include_directories(parallel_tasks_test SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
    find_package(OpenMP REQUIRED)
    target_link_libraries(parallel_tasks_test PRIVATE OpenMP::OpenMP_CXX)
  endif()
  # The kernels' products are internal too (src/gemm.h).
  tg_test(gemm LIBS tg_policy LABELS torch TIMEOUT 120)
  if(TARGET gemm_test)
    target_include_directories(gemm_test PRIVATE ${PROJECT_SOURCE_DIR}/core/policy/src)
  endif()
endif()
# The fused set-abstraction levels of the training path (src/fused_backward.h) against
# LibTorch autograd at float64, and the trainer's losses either way.
if(TARGET tg_policy AND TARGET tg_train)
  tg_test(fused_backward LIBS tg_policy tg_train tg_io ${TORCH_LIBRARIES} LABELS torch TIMEOUT 600)
  if(TARGET fused_backward_test)
    target_include_directories(fused_backward_test SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
  endif()
endif()
