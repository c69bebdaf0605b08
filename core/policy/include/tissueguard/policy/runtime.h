#pragma once
// Process set-up that LibTorch inference needs on these machines (measured, docs/policy.md).
#include <string>

namespace tissueguard::policy {

struct RuntimeOptions {
  int threads{0};            ///< intra-op threads; 0 = all cores
  bool keep_heap{true};      ///< mallopt(M_MMAP_MAX, 0) + mallopt(M_TRIM_THRESHOLD, -1)
};

/// Applies the options to the process (idempotent). keep_heap=false restores glibc's
/// defaults, for measuring what the tuning buys.
void configure_runtime(const RuntimeOptions& o);
/// Threads torch uses now.
int runtime_threads();
/// Why torch cannot run on `device` in this build ("cpu", "cuda", "cuda:N"), or empty when
/// it can: checked where a device is chosen, before any tensor is made on it.
std::string device_problem(const std::string& device);
/// Name of the BLAS library libtorch resolved at run time (e.g. openblas-pthread).
const char* blas_library();
/// The GEMM peak the network's products can reach here: median GFLOP/s of an n x n float
/// matrix product through LibTorch (the same BLAS and threads), over `repeat` runs after a
/// warm-up. The roofline's reference in `tissueguard bench`.
double measure_gemm_gflops(int n = 1024, int repeat = 10);

}  // namespace tissueguard::policy
