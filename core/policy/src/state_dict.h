#pragma once
// Reads a PyTorch state dict written by torch.save (zip container + pickle protocol 2).
// LibTorch 1.13's own unpickler turns the OrderedDict of a state dict into None, so this
// reads the handful of pickle opcodes a state dict uses itself.
#include <string>

#include "tissueguard/policy/model_file.h"

namespace tissueguard::policy::detail {

/// name -> tensor (float32; float64 and float16 are converted). Throws ModelError naming
/// the file for anything that is not a plain dict of dense CPU tensors.
TensorMap read_state_dict_file(const std::string& path);

}  // namespace tissueguard::policy::detail
