#include "tissueguard/policy/runtime.h"

#include <ATen/Parallel.h>
#include <c10/core/Device.h>
#include <c10/util/Exception.h>
#include <torch/cuda.h>
#include <torch/torch.h>
#include <dlfcn.h>
#include <link.h>
#include <malloc.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <vector>
#include <string>
#include <thread>

namespace tissueguard::policy {

namespace {

// OpenBLAS's own pool size, where the BLAS is OpenBLAS (a no-op for others).
void set_blas_threads(int n) {
  using SetThreads = void (*)(int);
  if (auto* set = reinterpret_cast<SetThreads>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"))) set(n);
}

}  // namespace

void configure_runtime(const RuntimeOptions& o) {
  if (o.keep_heap) {
    // glibc returns freed blocks to the OS; every forward then page-faults its buffers back.
    mallopt(M_MMAP_MAX, 0);
    mallopt(M_TRIM_THRESHOLD, -1);
  } else {
    mallopt(M_MMAP_MAX, 65536);
    mallopt(M_TRIM_THRESHOLD, 128 * 1024);
  }
  int t = o.threads;
  if (t <= 0) t = static_cast<int>(std::thread::hardware_concurrency());
  if (t <= 0) t = 1;
  at::set_num_threads(t);
  // One thread pool owns the cores. OpenBLAS starts its own pool of one thread per core
  // beside torch's OpenMP pool; on 2 cores the two pools spin and yield against each other
  // (measured: 60 % of a reference forward in sched_yield and libgomp, and 2.7x slower).
  // Torch parallelises around the products; the products run on the calling thread.
  // OPENBLAS_NUM_THREADS, when set, is the user's choice and is left alone.
  if (!std::getenv("OPENBLAS_NUM_THREADS")) set_blas_threads(1);
}

int runtime_threads() { return at::get_num_threads(); }

std::string device_problem(const std::string& device) {
  try {
    const c10::Device d(device);
    if (d.is_cpu()) return "";
    if (!d.is_cuda()) return "device '" + device + "' is not supported (cpu, cuda or cuda:N)";
    if (!torch::cuda::is_available())
      return "device '" + device + "' requested but CUDA is not available in this build or on this machine";
    if (d.has_index() && d.index() >= static_cast<int>(torch::cuda::device_count()))
      return "device '" + device + "': this machine has " + std::to_string(torch::cuda::device_count()) +
             " CUDA device(s)";
    return "";
  } catch (const c10::Error&) {
    return "'" + device + "' is not a torch device (cpu, cuda or cuda:N)";
  }
}

const char* blas_library() {
  static std::string name = [] {
    std::string found = "unknown";
    dl_iterate_phdr(
        [](dl_phdr_info* info, size_t, void* data) {
          const char* n = info->dlpi_name;
          if (n && (std::strstr(n, "libblas") || std::strstr(n, "openblas"))) {
            *static_cast<std::string*>(data) = n;
            return 1;
          }
          return 0;
        },
        &found);
    return found;
  }();
  return name.c_str();
}

double measure_gemm_gflops(int n, int repeat) {
  torch::InferenceMode guard;
  // The machine's peak: the BLAS on all of torch's threads for this one product.
  if (!std::getenv("OPENBLAS_NUM_THREADS")) set_blas_threads(at::get_num_threads());
  const torch::Tensor a = torch::rand({n, n}), b = torch::rand({n, n});
  torch::Tensor c = torch::empty({n, n});
  torch::mm_out(c, a, b);  // warm-up: BLAS buffers and threads
  std::vector<double> s;
  for (int i = 0; i < std::max(1, repeat); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    torch::mm_out(c, a, b);
    s.push_back(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  }
  if (!std::getenv("OPENBLAS_NUM_THREADS")) set_blas_threads(1);
  std::sort(s.begin(), s.end());
  return 2.0 * n * n * static_cast<double>(n) / s[s.size() / 2] / 1e9;
}

}  // namespace tissueguard::policy
