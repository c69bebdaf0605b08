#pragma once
// Tasks on torch's threads, handed out one at a time.
#include <ATen/Parallel.h>

#include <algorithm>
#include <atomic>

namespace tissueguard::policy::detail {

/// fn(i) for every task i in [0, n) on torch's threads, the tasks handed out one at a time
/// from a shared counter rather than in one fixed range per thread: on a shared host a
/// thread can lose its core for milliseconds, and the other threads then take its tasks
/// instead of waiting for it at the region's end. For tasks that each write only their own
/// outputs, so that which thread runs a task changes no result. Serial inside a parallel
/// region or with one thread. Thread-safe.
/// @throw what fn throws, after the region (as at::parallel_for); the other threads go on
///        with the tasks left, the throwing thread takes no more.
template <class Fn>
void parallel_tasks(long n, const Fn& fn) {
  const long threads = std::min<long>(n, at::get_num_threads());
  if (threads <= 1 || at::in_parallel_region()) {
    for (long i = 0; i < n; ++i) fn(i);
    return;
  }
  std::atomic<long> next{0};
  at::parallel_for(0, threads, 1, [&](long, long) {
    for (long i = next.fetch_add(1, std::memory_order_relaxed); i < n;
         i = next.fetch_add(1, std::memory_order_relaxed))
      fn(i);
  });
}

}  // namespace tissueguard::policy::detail
