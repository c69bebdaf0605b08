#pragma once
#include <string>

namespace tissueguard::config {

/// The ensemble the servo loop runs.
struct PolicySettings {
  std::string ensemble_dir{"assets/ensemble"};  ///< directory with manifest.yaml
  std::string kind{"ensemble"};                 ///< ensemble | mc_dropout
  double mc_dropout_rate{0.5};                  ///< MC dropout rate (0.25, 0.5, 0.75)
  int mc_samples{100};                          ///< MC dropout samples K
  int threads{0};                               ///< torch threads, 0 = all cores
  std::string device{"cpu"};                    ///< torch device (cpu, cuda)
  long seed{2022};                              ///< MC dropout and FPS seed
};

}  // namespace tissueguard::config
