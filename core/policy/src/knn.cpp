#include "knn.h"

#include <algorithm>
#include <cstring>
#include <vector>

#include "simd.h"

namespace tissueguard::policy::detail {

namespace {

using simd::v16;

// (distance, index) as one integer whose order is the pairs' lexicographic order: a finite
// float >= 0 orders as its bit pattern (below 2^31, so the key is a positive int64).
[[gnu::always_inline]] inline std::int64_t key(float d, int j) {
  std::uint32_t bits = 0;
  std::memcpy(&bits, &d, sizeof bits);
  return static_cast<std::int64_t>((static_cast<std::uint64_t>(bits) << 32) |
                                   static_cast<std::uint32_t>(j));
}

[[gnu::always_inline]] inline float distance_of(std::int64_t k) {
  const auto bits = static_cast<std::uint32_t>(static_cast<std::uint64_t>(k) >> 32);
  float d = 0;
  std::memcpy(&d, &bits, sizeof d);
  return d;
}

// Bit i set where lane i of v is below t: one vector compare, the lanes' bits summed.
[[gnu::always_inline]] inline unsigned below(v16 v, float t) {
  using v16u = std::uint32_t __attribute__((vector_size(64)));
  const v16u lane = {1u << 0, 1u << 1, 1u << 2,  1u << 3,  1u << 4,  1u << 5,  1u << 6,  1u << 7,
                     1u << 8, 1u << 9, 1u << 10, 1u << 11, 1u << 12, 1u << 13, 1u << 14, 1u << 15};
  const v16u bits = reinterpret_cast<v16u>(v < t) & lane;
  unsigned sum = 0;
  for (int i = 0; i < 16; ++i) sum |= bits[i];
  return sum;
}

// Moves the k least of the distinct keys a[0..n) to a[0..k), the k-th least at a[k - 1]:
// quickselect whose partition writes every key to both sides and advances one of them
// (no branch on the data), then an insertion sort of the last few.
void select_least(std::int64_t* a, int n, int k, std::int64_t* tmp) {
  int lo = 0, hi = n;
  const int want = k - 1;
  while (hi - lo > 16) {
    const std::int64_t x = a[lo], y = a[(lo + hi) / 2], z = a[hi - 1];
    const std::int64_t pivot = std::max(std::min(x, y), std::min(std::max(x, y), z));
    int l = 0, r = 0;
    std::int64_t* right = tmp + (hi - lo);
    for (int i = lo; i < hi; ++i) {
      const std::int64_t v = a[i];
      const bool s = v < pivot;
      tmp[l] = v;
      right[r] = v;
      l += s;
      r += !s;
    }
    std::memcpy(a + lo, tmp, sizeof(std::int64_t) * l);
    std::memcpy(a + lo + l, right, sizeof(std::int64_t) * r);
    // The pivot is a key: it is the least of the right side. A right side of one key
    // fixes its rank; the pivot leading the right side after the left keeps it shrinking.
    if (want < lo + l) {
      hi = lo + l;
    } else {
      // Put the pivot first on the right: then it has rank lo + l.
      for (int i = lo + l; i < hi; ++i)
        if (a[i] == pivot) {
          std::swap(a[i], a[lo + l]);
          break;
        }
      if (want == lo + l) return;
      lo = lo + l + 1;
    }
  }
  for (int i = lo + 1; i < hi; ++i) {
    const std::int64_t v = a[i];
    int j = i;
    for (; j > lo && a[j - 1] > v; --j) a[j] = a[j - 1];
    a[j] = v;
  }
}

}  // namespace

// Candidates below a threshold go to a buffer of 4k keys; a full buffer is cut to its k least
// and the threshold drops to the k-th, so the buffer refills after about four times as many
// points: log4(n / k) cuts in all (none or one from a good first bound). A point not below the
// threshold cannot be among the k least: its index is above every buffered one, so even an
// equal distance orders after the k-th. The scan compares 16 distances per instruction and
// touches only the lanes that pass.
TG_VECTOR_CLONES float smallest_k(const float* d, int n, int k, std::int64_t* out, float bound) {
  thread_local std::vector<std::int64_t> buffer, scratch;
  const int cap = 4 * k;
  buffer.resize(static_cast<std::size_t>(cap) + 16);
  scratch.resize(2 * buffer.size());
  std::int64_t* keys = buffer.data();
  for (;;) {
    int size = 0;
    float threshold = bound;
    int j = 0;
    for (; j + 16 <= n; j += 16) {
      unsigned pass = below(simd::load<v16>(d + j), threshold);
      while (pass) {
        const int i = __builtin_ctz(pass);
        pass &= pass - 1;
        keys[size++] = key(d[j + i], j + i);
      }
      if (size >= cap) {
        select_least(keys, size, k, scratch.data());
        size = k;
        threshold = distance_of(keys[k - 1]);
      }
    }
    for (; j < n; ++j)
      if (d[j] < threshold) keys[size++] = key(d[j], j);
    if (size < k) {
      // A bound that fewer than k distances are below (not one the grouping gives): again
      // without it.
      bound = __builtin_inff();
      continue;
    }
    if (size > k) select_least(keys, size, k, scratch.data());
    std::int64_t kth = keys[0];
    for (int i = 0; i < k; ++i) {
      out[i] = static_cast<std::int64_t>(keys[i] & 0xffffffff);
      kth = std::max(kth, keys[i]);
    }
    return distance_of(kth);
  }
}

namespace {

// Squared distances of the n points (columns padded to a multiple of 16) to point q.
[[gnu::always_inline]] inline void distances_to(const float* x, const float* y, const float* z,
                                                int n, int q, float* d) {
  const float qx = x[q], qy = y[q], qz = z[q];
  for (int j = 0; j < n; j += 16) {
    const v16 dx = simd::load<v16>(x + j) - qx, dy = simd::load<v16>(y + j) - qy,
              dz = simd::load<v16>(z + j) - qz;
    simd::store(d + j, dx * dx + dy * dy + dz * dz);
  }
}

// The least (sqrt(d[j]) + r[j])^2 over j: with r[j] the k-th distance's root of a point
// already grouped (infinity for the others), the k points of that group lie within that
// squared distance of the query (triangle inequality).
[[gnu::always_inline]] inline float triangle_bound(const float* d, const float* r, int n) {
  v16 best = v16{} + __builtin_inff();
  for (int j = 0; j < n; j += 16) {
    const v16 dv = simd::load<v16>(d + j);
    v16 root;
    for (int i = 0; i < 16; ++i) root[i] = __builtin_sqrtf(dv[i]);
    const v16 reach = root + simd::load<v16>(r + j);
    best = reach < best ? reach : best;
  }
  float b = best[0];
  for (int i = 1; i < 16; ++i) b = std::min(b, best[i]);
  return b * b;
}

}  // namespace

TG_VECTOR_CLONES void group_nearest(const float* x, const float* y, const float* z, int n,
                                    const int* centres, int count, int k, std::int64_t* idx,
                                    bool bounded, float* distances) {
  const int padded = (n + 15) / 16 * 16;
  thread_local std::vector<float> d, radius;
  d.resize(static_cast<std::size_t>(padded));
  radius.assign(static_cast<std::size_t>(padded), __builtin_inff());
  for (int s = 0; s < count; ++s) {
    const int q = centres[s];
    distances_to(x, y, z, n, q, d.data());
    // The result does not depend on the bound (smallest_k rescans below k candidates); the
    // margin keeps rounding (a few units in the last place of the distances and the bound)
    // from putting it below the k-th distance, which would cost that second scan.
    float bound = __builtin_inff();
    if (bounded) bound = triangle_bound(d.data(), radius.data(), padded) * 1.0001f + 1e-30f;
    const float kth = smallest_k(d.data(), n, k, idx + static_cast<std::size_t>(s) * k, bound);
    radius[static_cast<std::size_t>(q)] = __builtin_sqrtf(kth);
    if (distances) std::copy(d.begin(), d.begin() + n, distances + static_cast<std::size_t>(s) * n);
  }
}

}  // namespace tissueguard::policy::detail
