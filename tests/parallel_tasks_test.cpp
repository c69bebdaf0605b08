// detail::parallel_tasks (core/policy/src/parallel_tasks.h): the training levels' tasks
// handed out one at a time on torch's threads.
#include "parallel_tasks.h"

#include <doctest/doctest.h>

#include <atomic>
#include <stdexcept>
#include <vector>

using tissueguard::policy::detail::parallel_tasks;

namespace {

// How often each of n tasks ran.
std::vector<int> runs_of(long n) {
  std::vector<std::atomic<int>> runs(static_cast<std::size_t>(n));
  parallel_tasks(n, [&](long i) { runs[static_cast<std::size_t>(i)]++; });
  std::vector<int> out;
  for (const auto& r : runs) out.push_back(r.load());
  return out;
}

}  // namespace

TEST_CASE("parallel tasks run every task exactly once, whatever the count against the threads") {
  at::set_num_threads(2);
  for (long n : {0L, 1L, 2L, 3L, 17L, 1000L}) {
    CAPTURE(n);
    const std::vector<int> runs = runs_of(n);
    CHECK(runs.size() == static_cast<std::size_t>(n));
    for (int r : runs) CHECK(r == 1);
  }
}

TEST_CASE("parallel tasks inside a parallel region run every task on the calling thread") {
  at::set_num_threads(2);
  std::vector<std::vector<int>> runs(2);
  std::vector<int> foreign(2, 0);
  at::parallel_for(0, 2, 1, [&](long begin, long end) {
    for (long r = begin; r < end; ++r) {
      const int caller = at::get_thread_num();
      runs[static_cast<std::size_t>(r)].assign(9, 0);
      parallel_tasks(9, [&](long i) {
        runs[static_cast<std::size_t>(r)][static_cast<std::size_t>(i)]++;
        if (at::get_thread_num() != caller) foreign[static_cast<std::size_t>(r)]++;
      });
    }
  });
  for (std::size_t r = 0; r < 2; ++r) {
    CHECK(foreign[r] == 0);
    for (int v : runs[r]) CHECK(v == 1);
  }
}

TEST_CASE("a task's exception reaches the caller after the region, as at::parallel_for's") {
  at::set_num_threads(2);
  std::atomic<int> ran{0};
  CHECK_THROWS_AS(parallel_tasks(50,
                                 [&](long i) {
                                   ran++;
                                   if (i == 7) throw std::runtime_error("task 7");
                                 }),
                  std::runtime_error);
  CHECK(ran.load() >= 8);
}
