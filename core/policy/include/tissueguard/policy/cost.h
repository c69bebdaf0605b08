#pragma once
// The arithmetic of one DeformerNet forward pass and of one training step, counted from the
// architecture (the rooflines of `tissueguard bench`): the multiply-adds of every matrix
// product, 2 FLOPs each, per stage. Element-wise work (GroupNorm, ReLU, the density product) is
// left out: it is memory-bound and a few percent of the count, and a GEMM peak does not measure it.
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

/// The arithmetic of one member-sample's training step, per stage ("sa1" .. "saN", "head"):
/// the forward pass, every product's weight gradient, and its input gradient unless the
/// input is data (the cloud, the offsets, the densities). No geometry: the trainer computes
/// it once per sample at load. What the fused backward recomputes is not counted, as a
/// roofline counts the algorithm's work, not an implementation's. Thread-safe; throws
/// ModelError on an architecture that does not validate.
std::vector<StageCost> training_costs(const Architecture& arch);

/// The sum of training_costs: FLOPs per member-sample of a training step.
double training_flops(const Architecture& arch);

}  // namespace tissueguard::policy
