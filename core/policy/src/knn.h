#pragma once
// The k-nearest selection of the set-abstraction layers' grouping (internal to core/policy):
// the distances are one vector loop (geometry.cpp), the selection this one.
#include <cstdint>

namespace tissueguard::policy::detail {

/// Writes the indices of the k smallest of d[0..n) to out, unordered: the k least (distance,
/// index) pairs, so a tie at the k-th distance keeps the lower indices, which is exactly the
/// set a one-pass max-heap keeps. Needs 1 <= k <= n and finite d >= 0.
void smallest_k(const float* d, int n, int k, std::int64_t* out);

}  // namespace tissueguard::policy::detail
