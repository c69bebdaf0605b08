#pragma once
// Vector helpers of the CPU kernels (fused.cpp, geometry.cpp): GCC vector types, whose
// instructions the target clone decides (one zmm for 16 floats under AVX-512, two ymm under
// AVX2, four xmm on the baseline). Internal to core/policy.
#include <cstdint>
#include <cstring>

// The hot loops are compiled for AVX-512 and AVX2 beside the baseline, and the loader picks
// the best the CPU has (GCC function multi-versioning; one binary for every x86-64 machine).
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)
#define TG_VECTOR_CLONES \
  __attribute__((target_clones("arch=x86-64-v4", "arch=x86-64-v3", "default")))
#else
#define TG_VECTOR_CLONES
#endif

namespace tissueguard::policy::simd {

using v16 = float __attribute__((vector_size(64)));
using v8 = float __attribute__((vector_size(32)));
using v16i = std::int32_t __attribute__((vector_size(64)));
/// Eight doubles: the kernels' sums that must stay in double, a vector at a time.
using v8d = double __attribute__((vector_size(64)));

template <int N>
struct VecOf;
template <>
struct VecOf<16> {
  using type = v16;
};
template <>
struct VecOf<8> {
  using type = v8;
};

template <typename V>
[[gnu::always_inline]] inline V load(const float* p) {
  V v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
template <typename V>
[[gnu::always_inline]] inline void store(float* p, V v) {
  std::memcpy(p, &v, sizeof v);
}
/// Eight floats from p, widened to double.
[[gnu::always_inline]] inline v8d load_widened(const float* p) {
  return __builtin_convertvector(load<v8>(p), v8d);
}
[[gnu::always_inline]] inline v8d load_d(const double* p) {
  v8d v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
[[gnu::always_inline]] inline void store_d(double* p, v8d v) { std::memcpy(p, &v, sizeof v); }
/// v rounded to float into p[0..8).
[[gnu::always_inline]] inline void store_narrowed(float* p, v8d v) {
  store(p, __builtin_convertvector(v, v8));
}
/// Sum of n floats in double lanes (a scalar double sum is one dependent add a value).
[[gnu::always_inline]] inline double sum_widened(const float* p, int n) {
  v8d acc = {};
  int c = 0;
  for (; c + 8 <= n; c += 8) acc += load_widened(p + c);
  double s = 0;
  for (int i = 0; i < 8; ++i) s += acc[i];
  for (; c < n; ++c) s += p[c];
  return s;
}
/// The lanes' sum in double, as four pairs, two pairs and one (three dependent additions).
[[gnu::always_inline]] inline double hsum_d(v8d v) {
  return ((v[0] + v[4]) + (v[2] + v[6])) + ((v[1] + v[5]) + (v[3] + v[7]));
}

template <typename V>
[[gnu::always_inline]] inline float hsum(V v) {
  float s = 0;
  for (std::size_t i = 0; i < sizeof v / sizeof(float); ++i) s += v[i];
  return s;
}
template <typename V>
[[gnu::always_inline]] inline V relu(V v) {
  const V zero = {};
  return v > zero ? v : zero;
}

/// One stage of transpose16: rows i and i + b (i & b == 0) swap their off-diagonal b-lane
/// blocks.
[[gnu::always_inline]] inline void transpose16_stage(v16* x, int b, v16i lo, v16i hi) {
  for (int i = 0; i < 16; ++i) {
    if (i & b) continue;
    const v16 a = x[i], c = x[i + b];
    x[i] = __builtin_shuffle(a, c, lo);
    x[i + b] = __builtin_shuffle(a, c, hi);
  }
}

/// Transposes 16 rows of 16 lanes in place (r[i][l] becomes r[l][i]): four stages that swap
/// the off-diagonal blocks of 8, 4, 2 and 1 lanes, 16 two-vector shuffles each, instead of 256
/// scalar moves through memory.
[[gnu::always_inline]] inline void transpose16(v16* r) {
  transpose16_stage(r, 8, v16i{0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19, 20, 21, 22, 23},
                    v16i{8, 9, 10, 11, 12, 13, 14, 15, 24, 25, 26, 27, 28, 29, 30, 31});
  transpose16_stage(r, 4, v16i{0, 1, 2, 3, 16, 17, 18, 19, 8, 9, 10, 11, 24, 25, 26, 27},
                    v16i{4, 5, 6, 7, 20, 21, 22, 23, 12, 13, 14, 15, 28, 29, 30, 31});
  transpose16_stage(r, 2, v16i{0, 1, 16, 17, 4, 5, 20, 21, 8, 9, 24, 25, 12, 13, 28, 29},
                    v16i{2, 3, 18, 19, 6, 7, 22, 23, 10, 11, 26, 27, 14, 15, 30, 31});
  transpose16_stage(r, 1, v16i{0, 16, 2, 18, 4, 20, 6, 22, 8, 24, 10, 26, 12, 28, 14, 30},
                    v16i{1, 17, 3, 19, 5, 21, 7, 23, 9, 25, 11, 27, 13, 29, 15, 31});
}

/// exp(x) for x <= 0, 16 lanes: 2^n * p(r) with r = x - n ln 2 in [-ln2/2, ln2/2] and a
/// degree-6 polynomial (relative error ~2e-7, as glibc's expf to float resolution). Below
/// -87.3 the result is 0 (exp underflows float there anyway).
[[gnu::always_inline]] inline v16 exp_nonpositive(v16 x) {
  const v16 lo = v16{} - 87.3f;
  const v16i underflow = x < lo;
  x = x < lo ? lo : x;
  const v16 n =
      __builtin_convertvector(__builtin_convertvector(x * 1.44269504088896341f - 0.5f, v16i), v16);
  // Truncation of a negative value rounds up: n is round(x log2 e) within one.
  const v16 r = x - n * 0.693359375f + n * 2.12194440e-4f;
  v16 p = v16{} + 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  p = p * r * r + r + 1.0f;
  const v16i bits = (__builtin_convertvector(n, v16i) + 127) << 23;
  v16 scale;
  std::memcpy(&scale, &bits, sizeof scale);
  v16 out = p * scale;
  return underflow ? v16{} : out;
}

}  // namespace tissueguard::policy::simd
