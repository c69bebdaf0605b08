#pragma once
// Process set-up that LibTorch inference needs on these machines (measured, docs/policy.md).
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
/// Name of the BLAS library libtorch resolved at run time (e.g. openblas-pthread).
const char* blas_library();

}  // namespace tissueguard::policy
