// The kernels' products (core/policy/src/gemm.h) against a float64 product, which is the
// judge: every shape class the kernels meet (row and column tails, k past the 256 block,
// k = 0), both layouts of A, with and without accumulation, on the CPU's own kernel and on
// the BLAS; nothing written outside C.
#include "gemm.h"

#include <doctest/doctest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

using tissueguard::policy::detail::gemm;
using tissueguard::policy::detail::gemm_nt;
using tissueguard::policy::detail::gemm_own_kernel;
using tissueguard::policy::detail::set_gemm_own_kernel;

namespace {

constexpr float kSentinel = 12345.0f;

struct Case {
  long M, N, K;
  bool transposed_a;  // gemm: A stored [K][M]
  bool accumulate;
};

std::vector<float> random_values(std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> d;
  std::vector<float> v(n);
  for (float& x : v) x = d(rng);
  return v;
}

// The worst |c - exact| over the bound 4 K eps sum_k |a b| + eps |c0| (+ a floor), and
// whether anything outside the M x N block of C changed. nt: C = A B^T with B [N][K].
struct Outcome {
  double worst_ratio{0};
  bool outside_untouched{true};
};

Outcome run(const Case& c, bool nt, unsigned seed) {
  const long lda = (c.transposed_a ? c.M : c.K) + 3, ldb = (nt ? c.K : c.N) + 5, ldc = c.N + 7;
  const std::vector<float> a =
      random_values(static_cast<std::size_t>(lda) * std::max(c.M, c.K) + 1, seed);
  const std::vector<float> b =
      random_values(static_cast<std::size_t>(ldb) * std::max(c.N, c.K) + 1, seed + 1);
  std::vector<float> out = random_values(static_cast<std::size_t>(ldc) * c.M, seed + 2);
  for (long m = 0; m < c.M; ++m)
    for (long n = c.N; n < ldc; ++n) out[static_cast<std::size_t>(m * ldc + n)] = kSentinel;
  const std::vector<float> before = out;
  auto A = [&](long m, long k) {
    return a[static_cast<std::size_t>(c.transposed_a ? k * lda + m : m * lda + k)];
  };
  auto B = [&](long k, long n) {
    return b[static_cast<std::size_t>(nt ? n * ldb + k : k * ldb + n)];
  };
  if (nt)
    gemm_nt(c.M, c.N, c.K, a.data(), lda, b.data(), ldb, out.data(), ldc, c.accumulate);
  else if (c.transposed_a)
    gemm(c.M, c.N, c.K, a.data(), 1, lda, b.data(), ldb, out.data(), ldc, c.accumulate);
  else
    gemm(c.M, c.N, c.K, a.data(), lda, 1, b.data(), ldb, out.data(), ldc, c.accumulate);
  Outcome o;
  const double eps = 1.2e-7;
  for (long m = 0; m < c.M; ++m) {
    for (long n = 0; n < c.N; ++n) {
      const std::size_t i = static_cast<std::size_t>(m * ldc + n);
      double exact = c.accumulate ? before[i] : 0.0,
             scale = c.accumulate ? std::fabs(before[i]) : 0.0;
      for (long k = 0; k < c.K; ++k) {
        exact += static_cast<double>(A(m, k)) * B(k, n);
        scale += std::fabs(static_cast<double>(A(m, k)) * B(k, n));
      }
      const double bound = 4.0 * (static_cast<double>(c.K) + 1.0) * eps * scale + 1e-30;
      o.worst_ratio = std::max(o.worst_ratio, std::fabs(out[i] - exact) / bound);
    }
    for (long n = c.N; n < ldc; ++n)
      if (out[static_cast<std::size_t>(m * ldc + n)] != kSentinel) o.outside_untouched = false;
  }
  return o;
}

std::vector<Case> cases() {
  std::vector<Case> all;
  for (long M : {1L, 5L, 6L, 7L, 13L, 64L, 200L})
    for (long N : {1L, 3L, 4L, 15L, 16L, 17L, 48L, 50L, 100L, 130L})
      for (long K : {0L, 1L, 7L, 16L, 33L, 256L, 300L})
        for (bool t : {false, true})
          for (bool acc : {false, true}) all.push_back({M, N, K, t, acc});
  return all;
}

void check_all(bool nt) {
  unsigned seed = 1;
  for (const Case& c : cases()) {
    if (nt && c.transposed_a) continue;
    CAPTURE(c.M);
    CAPTURE(c.N);
    CAPTURE(c.K);
    CAPTURE(c.transposed_a);
    CAPTURE(c.accumulate);
    const Outcome o = run(c, nt, seed += 3);
    CHECK(o.worst_ratio <= 1.0);
    CHECK(o.outside_untouched);
  }
}

}  // namespace

TEST_CASE("gemm gives the float64 product to float rounding on every shape class") {
  MESSAGE("own vector kernel on this CPU: " << std::string(gemm_own_kernel() ? "yes"
                                                                             : "no (the BLAS)"));
  check_all(false);
}

TEST_CASE("gemm_nt gives the float64 product of A and B transposed on every shape class") {
  check_all(true);
}

TEST_CASE("the BLAS path of both products gives the same to float rounding") {
  set_gemm_own_kernel(false);
  CHECK_FALSE(gemm_own_kernel());
  check_all(false);
  check_all(true);
  set_gemm_own_kernel(true);
}

TEST_CASE("the rounding bound flags a product one part in a thousand off") {
  // The judge's bound must not pass anything: a product perturbed by 1e-3 of its scale fails.
  const long K = 64;
  const std::vector<float> a = random_values(K, 7), b = random_values(K, 8);
  float c = 0;
  gemm(1, 1, K, a.data(), K, 1, b.data(), 1, &c, 1, false);
  double exact = 0, scale = 0;
  for (long k = 0; k < K; ++k) {
    exact += static_cast<double>(a[k]) * b[k];
    scale += std::fabs(static_cast<double>(a[k]) * b[k]);
  }
  const double bound = 4.0 * (K + 1.0) * 1.2e-7 * scale;
  CHECK(std::fabs(c - exact) <= bound);
  CHECK(std::fabs(c + 1e-3 * scale - exact) > bound);
}
