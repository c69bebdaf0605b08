#pragma once
// The arithmetic of one DeformerNet forward pass, counted from the architecture (the
// roofline of `tissueguard bench`): the multiply-adds of every matrix product, 2 FLOPs
// each, per stage. Element-wise work (GroupNorm, ReLU, the density product) is left out:
// it is memory-bound and a few percent of the count, and a GEMM peak does not measure it.
#include <string>
#include <vector>

#include "tissueguard/policy/architecture.h"

namespace tissueguard::policy {

struct StageCost {
  std::string name;  ///< "geometry", "sa1" .. "saN" (both towers), "head"
  double flops{0};   ///< per member and input pair [FLOP]; geometry: per input pair, shared
};

/// Geometry (density, FPS and kNN of both clouds: 8 FLOPs per pairwise distance, 10 per
/// density kernel term), then every set-abstraction level of both towers, then the head.
/// Thread-safe; throws ModelError on an architecture that does not validate.
std::vector<StageCost> forward_costs(const Architecture& arch);

/// The FLOPs of `members` members on one input pair: geometry once, the rest per member.
double ensemble_flops(const Architecture& arch, int members);

}  // namespace tissueguard::policy
