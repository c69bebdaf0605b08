#pragma once
// The products of the CPU kernels (fused.cpp, fused_backward.cpp): C = op(A) B + (C or 0) in
// float, with A given by its two strides, so that a transposed A costs no copy. On a CPU with
// AVX-512 they run as register-tiled vector loops: the BLAS this project links (OpenBLAS
// 0.3.21) takes its AVX2 kernels on CPUs it does not know, at about half of their multiply-add
// rate (bench/`tissueguard bench` measures both). Elsewhere they call the BLAS. Internal to
// core/policy.

namespace tissueguard::policy::detail {

/// C[m][n] = (accumulate ? C[m][n] : 0) + sum_k A(m, k) B[k][n] for m < M, n < N, k < K, with
/// A(m, k) = a[m * a_row + k * a_col] (one of a_row, a_col must be 1: A row-major or
/// transposed), B row-major with leading dimension ldb, C with ldc. Thread-safe; no threads
/// of its own.
void gemm(long M, long N, long K, const float* a, long a_row, long a_col, const float* b, long ldb,
          float* c, long ldc, bool accumulate);

/// C[m][n] = (accumulate ? C[m][n] : 0) + sum_k A[m][k] B[n][k]: both operands row-major along
/// k (a layer's weight as stored, [out][in], times its input rows, without a transpose), with
/// leading dimensions lda, ldb, ldc. Thread-safe; no threads of its own.
void gemm_nt(long M, long N, long K, const float* a, long lda, const float* b, long ldb, float* c,
             long ldc, bool accumulate);

/// Whether gemm runs its own vector loops on this CPU (AVX-512) rather than the BLAS.
bool gemm_own_kernel();

/// Forces gemm onto the BLAS (false) or back to the CPU's choice (true), for tests and
/// benchmarks that compare the two.
void set_gemm_own_kernel(bool own);

}  // namespace tissueguard::policy::detail
