# tg_policy: DeformerNet (LibTorch), the batched ensemble, MC dropout and model files (the
# trainer is app/train's). Torch stays inside src/network.cpp and src/policy.cpp (each
# #include <torch/torch.h> costs ~15 s and ~1.2 GB to compile); the public headers in
# include/tissueguard/policy/ are torch-free (but torch_network.h, see tg_policy_torch) so that
# callers compile fast.
find_package(Torch REQUIRED)
find_package(yaml-cpp REQUIRED)
# at::parallel_for is inline (ATen/ParallelOpenMP.h): without -fopenmp here its
# `#pragma omp parallel` is dropped and every "parallel" loop of ours runs on one thread.
find_package(OpenMP REQUIRED)

add_library(tg_policy
  src/architecture.cpp
  src/cost.cpp
  src/geometry.cpp
  src/knn.cpp
  src/model_file.cpp
  src/runtime.cpp
  src/network.cpp
  src/fused.cpp
  src/fused_backward.cpp
  src/gemm.cpp
  src/fused_head.cpp
  src/policy.cpp
  src/state_dict.cpp
)
target_include_directories(tg_policy PUBLIC include PRIVATE src)
# Torch's headers warn under -Wpedantic/-Wshadow: include them as system headers.
target_include_directories(tg_policy SYSTEM PRIVATE ${TORCH_INCLUDE_DIRS})
target_link_libraries(tg_policy PUBLIC tg_core Eigen3::Eigen
                      PRIVATE ${TORCH_LIBRARIES} yaml-cpp tg_io Threads::Threads tg_warnings blas OpenMP::OpenMP_CXX)
# Geometry's loops (the N^2 density kernel with its own vector exp, kNN distances, FPS)
# are multi-versioned like the fused kernel (simd.h).
set_source_files_properties(src/geometry.cpp PROPERTIES COMPILE_OPTIONS
                            "-O3;-fno-math-errno;-fno-trapping-math;-Wno-psabi")
# kNN's selection: its scan is multi-versioned the same way (knn.cpp).
set_source_files_properties(src/knn.cpp PROPERTIES COMPILE_OPTIONS
                            "-O3;-fno-math-errno;-fno-trapping-math;-Wno-psabi")
# The fused encoder kernel: its hot loops are multi-versioned for AVX-512/AVX2 (fused.cpp).
# -Wno-psabi: its vector helpers are always inlined, so no vector crosses a call boundary.
set_source_files_properties(src/fused.cpp src/fused_head.cpp src/fused_backward.cpp src/gemm.cpp PROPERTIES COMPILE_OPTIONS
                            "-O3;-fno-math-errno;-fno-trapping-math;-Wno-psabi")

# The torch-level network (policy/torch_network.h) for code that trains it: torch's headers
# as system headers and its libraries.
add_library(tg_policy_torch INTERFACE)
target_include_directories(tg_policy_torch SYSTEM INTERFACE ${TORCH_INCLUDE_DIRS})
target_link_libraries(tg_policy_torch INTERFACE tg_policy ${TORCH_LIBRARIES})
