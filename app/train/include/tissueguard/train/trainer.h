#pragma once
#include <Eigen/Core>
// Training a DeformerNet ensemble from a `tissueguard datagen` dataset (torch-free interface).
// All members train together as one batched computation (stacked weights), each with its
// own initialisation seed and its own data order, which is what makes them an ensemble.
#include <functional>
#include <string>
#include <vector>

#include "tissueguard/core/member_prediction.h"
#include "tissueguard/policy/architecture.h"
#include "tissueguard/policy/model_file.h"

namespace tissueguard::train {

using policy::Architecture;
using policy::ManifestValidation;

/// The training numbers, in one place. Defaults are the reference's (deformernet_core).
struct Hyperparameters {
  double learning_rate{1e-3};  ///< Adam step size
  double lr_decay{0.1};        ///< multiplied into the rate every lr_step_epochs
  int lr_step_epochs{100};     ///< [epochs]
  int epochs{200};
  int batch{150};                 ///< samples per step and member
  double rotation_weight{54.65};  ///< loss = MSE(p [mm]) + w * mean geodesic angle [rad]
  /// 0: plain MSE (the reference). S > 0: each sample's squared error weighted by
  /// S^2 / (S^2 + |p|^2), normalised over the batch, so that near-goal samples (what stops
  /// the loop) are not drowned by the large errors of long motions [mm].
  double near_goal_scale_mm{0.0};
  double validation_fraction{0.05};
  double dropout_rate{0.0};  ///< dropout on the last hidden layer (MC-dropout models)
};

struct TrainProgress {
  int epoch{0};  ///< 1-based
  int epochs{0};
  std::size_t step{0}, steps{0};  ///< within the epoch
  double loss{0};                 ///< mean over members of the running training loss
  bool epoch_done{false};
  std::vector<double> val_position_mm;   ///< per member, after each epoch
  std::vector<double> val_rotation_deg;  ///< per member, after each epoch
  double elapsed_s{0}, eta_s{0};
  /// Training throughput since the first step of this run: samples times members per
  /// second of wall time (data loading not counted).
  double member_samples_per_s{0};
  /// Where the steps' wall time went since the first step of this run [s]: assembling the
  /// batches (the data path: the members' sample order gathered into tensors with their
  /// geometry), the forward pass with the loss, the backward pass, the optimiser's step.
  double batch_s{0}, forward_s{0}, backward_s{0}, optimizer_s{0};
};

/// One epoch of a training run: a row of OUT/history.csv (and of OUT/checkpoint/history.csv,
/// which a resumed run continues). Errors are on the held-out split, in mm and degrees.
struct EpochRecord {
  int epoch{0};  ///< 1-based, counted over resumes
  double learning_rate{0};
  double train_loss{0};            ///< mean over members of the epoch's running loss
  double val_position_mm{0};       ///< mean over members
  double val_rotation_deg{0};      ///< mean over members
  double ensemble_position_mm{0};  ///< the members' mean translation
  double ensemble_rotation_deg{0};
  double near_goal_position_mm{0};  ///< the ensemble on true translations below 1 mm (NaN: none)
  double trivial_position_mm{0};    ///< the zero-motion predictor on the same samples
  double member_samples_per_s{0};   ///< this epoch's training throughput
  /// Samples each member has trained on by the end of this epoch, over the run and those it
  /// resumed (the steps times the batch; NaN where a history written before this column
  /// leaves the count unknown).
  double member_samples{0};
};

/// The history file: a header line, then one row per epoch. Throws ModelError (a write that
/// fails) / FormatError (the file and line of a bad row). Reads files without the
/// member_samples column too (member_samples NaN).
void write_history(const std::string& path, const std::vector<EpochRecord>& rows);
std::vector<EpochRecord> read_history(const std::string& path);

struct TrainOptions {
  std::string data;  ///< dataset directory or shard file
  std::string out;   ///< ensemble directory to write
  int members{5};
  Architecture arch;
  Hyperparameters hp;
  long seed{2022};     ///< member i uses seed + i
  bool resume{false};  ///< continue from out/checkpoint
  int threads{0};      ///< torch threads, 0 = all cores
  std::string device{"cpu"};
  std::size_t max_samples{0};  ///< 0 = all
  /// false: LibTorch's operators instead of the fused CPU kernels (benchmarks only; the
  /// same network, slower).
  bool fused_kernels{true};
  /// Each member trains on its own resample with replacement of the training split
  /// (member_training_samples), for diversity beyond the seeds and the data order.
  bool bootstrap{false};
  std::function<void(const TrainProgress&)> progress;  ///< called per step and per epoch
};

struct TrainReport {
  std::vector<double> val_position_mm, val_rotation_deg;  ///< per member, final
  int epochs{0};
  std::size_t train_samples{0}, val_samples{0};
  double seconds{0};
  ManifestValidation validation;     ///< the ensemble and the trivial predictor, same samples
  std::vector<EpochRecord> history;  ///< every epoch, those before a resume included
};

struct ValidateOptions {
  std::string data;      ///< the dataset the ensemble was trained on, or a test set (test_set)
  std::string ensemble;  ///< ensemble directory (manifest.yaml)
  long seed{2022};       ///< the training base seed: it fixes the 95/5 split
  double validation_fraction{Hyperparameters{}.validation_fraction};  ///< the training's
  std::size_t max_samples{0};
  int threads{0};
  std::string device{"cpu"};
  bool write{true};  ///< store the result as the manifest's `validation` block
  /// `data` is a test set the ensemble never trained on (another seed or scenario): every
  /// sample is measured, the data's identity and the seed are not checked, and nothing is
  /// written (the manifest's block stays the training's own held-out figures).
  bool test_set{false};
  /// Keep every measured sample's member predictions (ValidateReport::samples), for the
  /// spread-against-error analysis (spread.h).
  bool keep_predictions{false};
};

/// One measured sample: each member's prediction (translation [mm], rotation after
/// Gram-Schmidt, as the loop receives them) and the label.
struct SamplePredictions {
  std::size_t index{0};  ///< in the dataset's order
  MemberPredictions members;
  Eigen::Vector3d label_translation_mm{Eigen::Vector3d::Zero()};
  Eigen::Matrix3d label_rotation{Eigen::Matrix3d::Identity()};
};

struct ValidateReport {
  std::vector<double> val_position_mm, val_rotation_deg;  ///< per member
  ManifestValidation validation;
  /// Non-empty when the data could be checked only in part (an ensemble from before the
  /// content identity): what was and was not checked.
  std::string identity_note;
  std::vector<SamplePredictions> samples;  ///< only with ValidateOptions::keep_predictions
};

/// Re-measures an ensemble on the held-out split its training used (same data, same seed:
/// the same samples), or on every sample of a test set (`test_set`), with the ensemble
/// aggregate and the trivial predictor beside it.
/// Throws FormatError / ModelError.
ValidateReport validate_ensemble(const ValidateOptions& o);

/// Throws FormatError for a bad dataset, ModelError for a bad checkpoint or output.
TrainReport train_ensemble(const TrainOptions& o);

/// The samples each member (one per seed) trains on, drawn from `train` (the training
/// split): all of `train` for every member, or with `bootstrap` each member's own resample
/// with replacement of it, as many draws as samples, seeded by the member's seed alone (the
/// same on every epoch and on a resume). The trainer shuffles each epoch within these.
std::vector<std::vector<std::size_t>> member_training_samples(const std::vector<std::size_t>& train,
                                                              const std::vector<long>& seeds,
                                                              bool bootstrap);

/// The translation term of the training loss for one member's batch [mm^2]: the mean squared
/// error per axis, each sample weighted S^2 / (S^2 + |p|^2) and normalised over the batch when
/// near_goal_scale_mm S > 0 (Hyperparameters::near_goal_scale_mm). The trainer's own loss,
/// exposed for its test. Throws ModelError when the two lists differ in length or are empty.
double translation_loss_mm2(const std::vector<Eigen::Vector3d>& predicted_mm,
                            const std::vector<Eigen::Vector3d>& true_mm, double near_goal_scale_mm);

}  // namespace tissueguard::train
