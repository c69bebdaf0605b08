#include "gemm.h"

#include <cblas.h>

#include <algorithm>
#include <atomic>
#include <cstring>

#include "simd.h"

namespace tissueguard::policy::detail {

namespace {

std::atomic<bool> g_own{true};

bool cpu_has_avx512() {
#if defined(__x86_64__) && defined(__GNUC__)
  // The level the kernels are compiled for (AVX-512 F, BW, CD, DQ, VL), as the target clones'
  // resolver decides.
  static const bool has = __builtin_cpu_supports("x86-64-v4");
  return has;
#else
  return false;
#endif
}

#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define TG_AVX512 __attribute__((target("arch=x86-64-v4")))
#else
#define TG_AVX512
#endif

using simd::v16;

// MR rows of C by NV vectors of 16 columns, over K: MR x NV accumulators in registers, one load
// of B's row and MR broadcasts of A per k. kAccumulate: start from C.
template <int MR, int NV>
[[gnu::always_inline]] inline void tile(const float* a, long a_row, long a_col, const float* b,
                                        long ldb, float* c, long ldc, long K, bool accumulate) {
  v16 acc[MR][NV];
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NV; ++j)
      acc[i][j] = accumulate ? simd::load<v16>(c + i * ldc + 16 * j) : v16{};
  for (long k = 0; k < K; ++k) {
    v16 bv[NV];
    for (int j = 0; j < NV; ++j) bv[j] = simd::load<v16>(b + k * ldb + 16 * j);
    for (int i = 0; i < MR; ++i) {
      const float s = a[i * a_row + k * a_col];
      for (int j = 0; j < NV; ++j) acc[i][j] += s * bv[j];
    }
  }
  for (int i = 0; i < MR; ++i)
    for (int j = 0; j < NV; ++j) simd::store(c + i * ldc + 16 * j, acc[i][j]);
}

template <int NV>
[[gnu::always_inline]] inline void rows(int mr, const float* a, long a_row, long a_col,
                                        const float* b, long ldb, float* c, long ldc, long K,
                                        bool accumulate) {
  switch (mr) {
    case 6:
      return tile<6, NV>(a, a_row, a_col, b, ldb, c, ldc, K, accumulate);
    case 5:
      return tile<5, NV>(a, a_row, a_col, b, ldb, c, ldc, K, accumulate);
    case 4:
      return tile<4, NV>(a, a_row, a_col, b, ldb, c, ldc, K, accumulate);
    case 3:
      return tile<3, NV>(a, a_row, a_col, b, ldb, c, ldc, K, accumulate);
    case 2:
      return tile<2, NV>(a, a_row, a_col, b, ldb, c, ldc, K, accumulate);
    default:
      return tile<1, NV>(a, a_row, a_col, b, ldb, c, ldc, K, accumulate);
  }
}

// Blocks of 256 k (a panel of B of 256 x 64 floats, reused by every row tile), 64, 48, 32 or
// 16 columns at a time, 6 rows at a time (24 accumulators of the 32 registers: 4 loads of B
// and 6 broadcasts of A per 24 multiply-adds). Columns past the last multiple of 16 go through
// a zero-padded copy. B's panel is not copied to contiguous memory: in the training step
// that was 6-19 % slower on most of its products, timed call by call.
TG_AVX512 void own_gemm(long M, long N, long K, const float* a, long a_row, long a_col,
                        const float* b, long ldb, float* c, long ldc, bool accumulate) {
  constexpr long kBlock = 256;
  const long N16 = N / 16 * 16;
  for (long k0 = 0; k0 < K || k0 == 0; k0 += kBlock) {
    const long kk = std::min(kBlock, K - k0);
    const bool acc = accumulate || k0 > 0;
    const float* ak = a + k0 * a_col;
    const float* bk = b + k0 * ldb;
    for (long n = 0; n < N16;) {
      const long left = N16 - n;
      const int nv = left >= 64 ? 4 : left >= 48 ? 3 : left >= 32 ? 2 : 1;
      for (long m = 0; m < M; m += 6) {
        const int mr = static_cast<int>(std::min<long>(6, M - m));
        const float* ap = ak + m * a_row;
        float* cp = c + m * ldc + n;
        if (nv == 4)
          rows<4>(mr, ap, a_row, a_col, bk + n, ldb, cp, ldc, kk, acc);
        else if (nv == 3)
          rows<3>(mr, ap, a_row, a_col, bk + n, ldb, cp, ldc, kk, acc);
        else if (nv == 2)
          rows<2>(mr, ap, a_row, a_col, bk + n, ldb, cp, ldc, kk, acc);
        else
          rows<1>(mr, ap, a_row, a_col, bk + n, ldb, cp, ldc, kk, acc);
      }
      n += 16L * nv;
    }
    if (N16 == N) continue;
    const long tail = N - N16;
    thread_local float pb[kBlock * 16];
    thread_local float pc[6 * 16];
    for (long k = 0; k < kk; ++k) {
      std::memcpy(pb + k * 16, bk + k * ldb + N16, sizeof(float) * tail);
      std::memset(pb + k * 16 + tail, 0, sizeof(float) * (16 - tail));
    }
    for (long m = 0; m < M; m += 6) {
      const int mr = static_cast<int>(std::min<long>(6, M - m));
      for (int i = 0; i < mr; ++i)
        std::memcpy(pc + i * 16, c + (m + i) * ldc + N16, sizeof(float) * tail);
      rows<1>(mr, ak + m * a_row, a_row, a_col, pb, 16, pc, 16, kk, acc);
      for (int i = 0; i < mr; ++i)
        std::memcpy(c + (m + i) * ldc + N16, pc + i * 16, sizeof(float) * tail);
    }
    if (K == 0) break;
  }
}

// Sixteen vectors' lane sums in one vector, by folding pairs in halves four times (15 adds):
// lane l holds the sum of v[kFolded[l]].
constexpr int kFolded[16] = {0, 8, 4, 12, 2, 10, 6, 14, 1, 9, 5, 13, 3, 11, 7, 15};
[[gnu::always_inline]] inline v16 lane_sums(const v16 (&v)[16]) {
  v16 a[8], b[4], c[2];
  for (int i = 0; i < 8; ++i)
    a[i] = __builtin_shufflevector(v[2 * i], v[2 * i + 1], 0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19,
                                   20, 21, 22, 23) +
           __builtin_shufflevector(v[2 * i], v[2 * i + 1], 8, 9, 10, 11, 12, 13, 14, 15, 24, 25, 26,
                                   27, 28, 29, 30, 31);
  for (int i = 0; i < 4; ++i)
    b[i] = __builtin_shufflevector(a[2 * i], a[2 * i + 1], 0, 1, 2, 3, 16, 17, 18, 19, 8, 9, 10, 11,
                                   24, 25, 26, 27) +
           __builtin_shufflevector(a[2 * i], a[2 * i + 1], 4, 5, 6, 7, 20, 21, 22, 23, 12, 13, 14,
                                   15, 28, 29, 30, 31);
  for (int i = 0; i < 2; ++i)
    c[i] = __builtin_shufflevector(b[2 * i], b[2 * i + 1], 0, 1, 16, 17, 4, 5, 20, 21, 8, 9, 24, 25,
                                   12, 13, 28, 29) +
           __builtin_shufflevector(b[2 * i], b[2 * i + 1], 2, 3, 18, 19, 6, 7, 22, 23, 10, 11, 26,
                                   27, 14, 15, 30, 31);
  return __builtin_shufflevector(c[0], c[1], 0, 16, 2, 18, 4, 20, 6, 22, 8, 24, 10, 26, 12, 28, 14,
                                 30) +
         __builtin_shufflevector(c[0], c[1], 1, 17, 3, 19, 5, 21, 7, 23, 9, 25, 11, 27, 13, 29, 15,
                                 31);
}

// MR x NR (at most 4 x 4) dot products along k, 16 lanes each, then summed across the lanes
// together; the k past the last multiple of 16 one at a time.
template <int MR, int NR>
[[gnu::always_inline]] inline void dot_tile(const float* a, long lda, const float* b, long ldb,
                                            float* c, long ldc, long K, bool accumulate) {
  v16 acc[16] = {};
  long k = 0;
  for (; k + 16 <= K; k += 16) {
    v16 bv[NR];
    for (int j = 0; j < NR; ++j) bv[j] = simd::load<v16>(b + j * ldb + k);
    for (int i = 0; i < MR; ++i) {
      const v16 av = simd::load<v16>(a + i * lda + k);
      for (int j = 0; j < NR; ++j) acc[i * 4 + j] += av * bv[j];
    }
  }
  const v16 sums = lane_sums(acc);
  for (int l = 0; l < 16; ++l) {
    const int i = kFolded[l] / 4, j = kFolded[l] % 4;
    if (i >= MR || j >= NR) continue;
    float s = sums[l];
    for (long t = k; t < K; ++t) s += a[i * lda + t] * b[j * ldb + t];
    c[i * ldc + j] = accumulate ? c[i * ldc + j] + s : s;
  }
}

template <int MR>
[[gnu::always_inline]] inline void dot_rows(int nr, const float* a, long lda, const float* b,
                                            long ldb, float* c, long ldc, long K, bool accumulate) {
  switch (nr) {
    case 4:
      return dot_tile<MR, 4>(a, lda, b, ldb, c, ldc, K, accumulate);
    case 3:
      return dot_tile<MR, 3>(a, lda, b, ldb, c, ldc, K, accumulate);
    case 2:
      return dot_tile<MR, 2>(a, lda, b, ldb, c, ldc, K, accumulate);
    default:
      return dot_tile<MR, 1>(a, lda, b, ldb, c, ldc, K, accumulate);
  }
}

// Tiles of 4 x 4 (16 accumulators, 8 loads per 16 multiply-adds), the whole of k in one pass
// (the rows are at most a few thousand floats: in L1/L2 across a tile).
TG_AVX512 void own_gemm_nt(long M, long N, long K, const float* a, long lda, const float* b,
                           long ldb, float* c, long ldc, bool accumulate) {
  for (long n = 0; n < N; n += 4) {
    const int nr = static_cast<int>(std::min<long>(4, N - n));
    for (long m = 0; m < M; m += 4) {
      const int mr = static_cast<int>(std::min<long>(4, M - m));
      const float* ap = a + m * lda;
      const float* bp = b + n * ldb;
      float* cp = c + m * ldc + n;
      switch (mr) {
        case 4:
          dot_rows<4>(nr, ap, lda, bp, ldb, cp, ldc, K, accumulate);
          break;
        case 3:
          dot_rows<3>(nr, ap, lda, bp, ldb, cp, ldc, K, accumulate);
          break;
        case 2:
          dot_rows<2>(nr, ap, lda, bp, ldb, cp, ldc, K, accumulate);
          break;
        default:
          dot_rows<1>(nr, ap, lda, bp, ldb, cp, ldc, K, accumulate);
      }
    }
  }
}

}  // namespace

void gemm_nt(long M, long N, long K, const float* a, long lda, const float* b, long ldb, float* c,
             long ldc, bool accumulate) {
  if (M <= 0 || N <= 0) return;
  if (gemm_own_kernel()) return own_gemm_nt(M, N, K, a, lda, b, ldb, c, ldc, accumulate);
  cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasTrans, static_cast<int>(M), static_cast<int>(N),
              static_cast<int>(K), 1.0f, a, static_cast<int>(std::max(lda, K)), b,
              static_cast<int>(std::max(ldb, K)), accumulate ? 1.0f : 0.0f, c,
              static_cast<int>(ldc));
}

bool gemm_own_kernel() { return g_own.load() && cpu_has_avx512(); }
void set_gemm_own_kernel(bool own) { g_own = own; }

void gemm(long M, long N, long K, const float* a, long a_row, long a_col, const float* b, long ldb,
          float* c, long ldc, bool accumulate) {
  if (M <= 0 || N <= 0) return;
  if (gemm_own_kernel()) return own_gemm(M, N, K, a, a_row, a_col, b, ldb, c, ldc, accumulate);
  const bool transposed = a_col != 1;
  cblas_sgemm(CblasRowMajor, transposed ? CblasTrans : CblasNoTrans, CblasNoTrans,
              static_cast<int>(M), static_cast<int>(N), static_cast<int>(K), 1.0f, a,
              static_cast<int>(transposed ? std::max(a_col, M) : std::max(a_row, K)), b,
              static_cast<int>(std::max(ldb, N)), accumulate ? 1.0f : 0.0f, c,
              static_cast<int>(ldc));
}

}  // namespace tissueguard::policy::detail
