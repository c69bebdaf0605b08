#pragma once
#include <string>

namespace tissueguard::config {

/// `policy.train`: the training numbers (the reference's defaults; see core/policy
/// Hyperparameters, which these fill).
struct PolicyTrainSettings {
  std::string arch{"lite"};          ///< lite | reference | reference_bimanual
  int members{5};                    ///< ensemble size
  int epochs{200};                   ///< [epochs]
  int batch{150};                    ///< samples per step and member
  double learning_rate{1e-3};        ///< Adam step size
  double lr_decay{0.1};              ///< factor applied every lr_step_epochs
  int lr_step_epochs{100};           ///< [epochs]
  double rotation_weight{54.65};     ///< loss = MSE(p [mm]) + w * mean geodesic [rad]
  double near_goal_scale_mm{0.0};    ///< 0: plain MSE; S: errors weighted S^2 / (S^2 + |p|^2) [mm]
  double validation_fraction{0.05};  ///< held-out share of the samples
  double dropout_rate{0.0};          ///< last-hidden-layer dropout while training (MC models)
};

/// The ensemble the servo loop runs.
struct PolicySettings {
  std::string ensemble_dir{"assets/ensemble"};  ///< directory with manifest.yaml
  std::string kind{"ensemble"};                 ///< ensemble | mc_dropout | oracle (sim only)
  double mc_dropout_rate{0.5};                  ///< MC dropout rate (0.25, 0.5, 0.75)
  int mc_samples{100};                          ///< MC dropout samples K
  int threads{0};                               ///< torch threads, 0 = all cores
  std::string device{"cpu"};                    ///< torch device (cpu, cuda)
  long seed{2022};                              ///< MC dropout and FPS seed
  bool batched{false};                          ///< members in one batched forward
  bool keep_heap{true};                         ///< mallopt: never trim/mmap (3-8x faster)
  double oracle_noise_translation_mm{0};        ///< oracle: per-axis action noise sigma [mm]
  bool oracle_translation_only{false};          ///< oracle: never rotate
  double oracle_noise_rotation_deg{0};  ///< oracle: per-axis rotation-vector noise sigma [deg]
  PolicyTrainSettings train;
};

}  // namespace tissueguard::config
