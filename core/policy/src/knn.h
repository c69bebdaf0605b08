#pragma once
// The k-nearest selection of the set-abstraction layers' grouping (internal to core/policy):
// squared distances in one vector loop, then the selection.
#include <cstdint>

namespace tissueguard::policy::detail {

/// Writes the indices of the k smallest of d[0..n) to out, unordered: the k least (distance,
/// index) pairs, so a tie at the k-th distance keeps the lower indices, which is exactly the
/// set a one-pass max-heap keeps. Returns the k-th least distance. Needs 1 <= k <= n and
/// finite d >= 0. `bound`: a distance that at least k of d are below, where the scan starts
/// (the fewer pass it, the fewer candidates are sorted); if fewer are below it, the scan is
/// redone without it, so the result never depends on it.
float smallest_k(const float* d, int n, int k, std::int64_t* out, float bound = __builtin_inff());

/// The kNN grouping of one set-abstraction level: for each of `count` centres (indices into
/// the n points, columns x, y, z readable to a multiple of 16, padding far away), the k
/// nearest points into idx[s * k ...], unordered (as smallest_k). With `bounded`, a centre's
/// scan starts from the triangle inequality over the centres grouped before it (an earlier
/// centre q at squared distance d, whose k-th neighbour is at r^2, puts k points within
/// (sqrt(d) + r)^2); without, from infinity. The same sets either way. `distances` (count x n,
/// optional) receives the squared distances the selection saw.
void group_nearest(const float* x, const float* y, const float* z, int n, const int* centres,
                   int count, int k, std::int64_t* idx, bool bounded = true,
                   float* distances = nullptr);

}  // namespace tissueguard::policy::detail
