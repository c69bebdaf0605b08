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
// points: log4(n / k) cuts in all. A point not below the threshold cannot be among the k least: its
// index is above every buffered one, so even an equal distance orders after the k-th. The
// scan compares 16 distances per instruction and touches only the lanes that pass.
TG_VECTOR_CLONES void smallest_k(const float* d, int n, int k, std::int64_t* out) {
  thread_local std::vector<std::int64_t> buffer, scratch;
  const int cap = 4 * k;
  buffer.resize(static_cast<std::size_t>(cap) + 16);
  scratch.resize(2 * buffer.size());
  std::int64_t* keys = buffer.data();
  int size = 0;
  float threshold = __builtin_inff();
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
  if (size > k) select_least(keys, size, k, scratch.data());
  for (int i = 0; i < k; ++i) out[i] = static_cast<std::int64_t>(keys[i] & 0xffffffff);
}

}  // namespace tissueguard::policy::detail
