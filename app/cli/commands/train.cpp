// tissueguard train: trains a DeformerNet ensemble from a datagen dataset.
#ifdef HAVE_TG_POLICY
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <sstream>

#include "command.h"
#include "tissueguard/config/app_config.h"
#include "tissueguard/core/error.h"
#include "tissueguard/io/output.h"
#include "tissueguard/policy/runtime.h"
#ifdef HAVE_TG_RENDER
#include "tissueguard/render/plot.h"
#endif
#include "tissueguard/train/trainer.h"

namespace tissueguard::cli {
namespace {

std::string clock_text(double s) {
  if (!std::isfinite(s) || s < 0) return "--:--";
  const long t = std::lround(s);
  char buf[32];
  if (t >= 3600)
    std::snprintf(buf, sizeof buf, "%ld:%02ld:%02ld", t / 3600, (t / 60) % 60, t % 60);
  else
    std::snprintf(buf, sizeof buf, "%02ld:%02ld", t / 60, t % 60);
  return buf;
}

double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? NAN : s / static_cast<double>(v.size());
}

constexpr const char* kCurveFile = "learning-curve.png";

#ifdef HAVE_TG_RENDER
// The run's learning curves: held-out translation error by epoch (mean member, ensemble,
// the ensemble near the goal) beside the zero-motion predictor, and the training loss. The
// zero-motion error is drawn per epoch: a resume on other data changes the held-out samples.
void write_learning_curve(const std::vector<train::EpochRecord>& h, const std::string& path) {
  render::Panel err{"held-out translation error", "epoch", "mm", {}, {}, {}, {}, {}, {}};
  render::Series member{"mean member", {}, {}, {0.1, 0.3, 0.8}};
  render::Series ensemble{"ensemble", {}, {}, {0.0, 0.55, 0.25}};
  render::Series near{"ensemble, true translation < 1 mm", {}, {}, {0.85, 0.45, 0.0}};
  render::Series trivial{"zero motion", {}, {}, {0.85, 0.1, 0.1}};
  trivial.dashed = true;
  render::Panel loss{"training loss", "epoch", "loss", {}, {}, {}, {}, {}, {}};
  render::Series train_loss{"mean over members", {}, {}, {0.3, 0.3, 0.3}};
  for (const auto& r : h) {
    const double x = r.epoch;
    member.x.push_back(x), member.y.push_back(r.val_position_mm);
    ensemble.x.push_back(x), ensemble.y.push_back(r.ensemble_position_mm);
    near.x.push_back(x), near.y.push_back(r.near_goal_position_mm);
    trivial.x.push_back(x), trivial.y.push_back(r.trivial_position_mm);
    train_loss.x.push_back(x), train_loss.y.push_back(r.train_loss);
  }
  for (auto* s : {&member, &ensemble, &near, &train_loss}) s->markers = true;
  err.series = {member, ensemble, near, trivial};
  loss.series = {train_loss};
  loss.legend = false;
  render::Figure f{"training history", 2, {err, loss}};
  render::write_figure_png(f, 1200, 500, path);
}
#endif

#ifdef HAVE_TG_RENDER
// Several runs' held-out error of the mean member against the samples each member trained
// on: runs of other architectures or resolutions side by side on what they cost in data.
void write_curves(const std::vector<std::string>& files, const std::vector<std::string>& labels,
                  const std::string& path) {
  static const render::Rgb kColours[] = {
      {0.1, 0.3, 0.8}, {0.85, 0.45, 0.0}, {0.0, 0.55, 0.25}, {0.55, 0.2, 0.7}, {0.3, 0.3, 0.3}};
  render::Panel err;
  err.title = "held-out translation error, mean member";
  err.x_label = "member-samples trained";
  err.y_label = "mm";
  double trivial_mm = std::numeric_limits<double>::quiet_NaN();
  for (std::size_t i = 0; i < files.size(); ++i) {
    const std::vector<train::EpochRecord> h = train::read_history(files[i]);
    render::Series s{labels[i], {}, {}, kColours[i % std::size(kColours)]};
    s.markers = true;
    for (const auto& r : h) {
      if (!std::isfinite(r.member_samples))
        throw FormatError(files[i] + ": epoch " + std::to_string(r.epoch) +
                          " has no member_samples (a history written before that column)");
      s.x.push_back(r.member_samples), s.y.push_back(r.val_position_mm);
    }
    if (i == 0 && !h.empty()) trivial_mm = h.back().trivial_position_mm;
    err.series.push_back(s);
  }
  // The zero-motion predictor on the first run's held-out samples (its last epoch's).
  if (std::isfinite(trivial_mm))
    err.hlines.push_back({trivial_mm, "zero motion (" + labels.front() + ")", {0.85, 0.1, 0.1}});
  render::Figure f{"learning curves", 1, {err}};
  render::write_figure_png(f, 900, 520, path);
}
#endif

bool ensemble_file(const std::filesystem::path& p) {
  const std::string name = p.filename().string();
  const bool member = name.rfind("member-", 0) == 0 && p.extension() == ".tgm";
  return name == "manifest.yaml" || name == "checkpoint" || name == "history.csv" ||
         name == kCurveFile || member;
}

// --force: the new ensemble is trained into a directory beside DIR and moved in only once it
// is whole, so that a run that fails (a mistyped --data, an interrupt) leaves DIR's ensemble
// as it was. Then the old ensemble's files go, so that no member of it is left beside the new
// ones; anything else in DIR (a README) stays.
class Replacement {
 public:
  explicit Replacement(const std::string& dir) : dir_(dir) {
    namespace fs = std::filesystem;
    fs::path d = fs::absolute(dir).lexically_normal();
    if (d.filename().empty()) d = d.parent_path();  // a trailing '/'
    staging_ =
        (d.parent_path() / ("." + d.filename().string() + ".new-" + std::to_string(::getpid())))
            .string();
    io::lock_output_dir(dir, "--out");
    io::claim_output_dir(staging_, "--out (its replacement beside it)");
  }
  ~Replacement() {
    std::error_code ec;
    std::filesystem::remove_all(staging_, ec);
  }
  Replacement(const Replacement&) = delete;
  Replacement& operator=(const Replacement&) = delete;
  const std::string& staging() const { return staging_; }
  void commit() {
    namespace fs = std::filesystem;
    for (const auto& e : fs::directory_iterator(dir_))
      if (ensemble_file(e.path())) fs::remove_all(e.path());
    for (const auto& e : fs::directory_iterator(staging_))
      fs::rename(e.path(), fs::path(dir_) / e.path().filename());
  }

 private:
  std::string dir_, staging_;
};

int plot(Args& args, const std::string& list) {
  std::vector<std::string> files, labels;
  std::stringstream in(list);
  for (std::string f; std::getline(in, f, ',');)
    if (!f.empty()) files.push_back(f);
  if (files.empty()) throw UsageError("--plot: name at least one history.csv");
  if (auto l = args.get("labels")) {
    std::stringstream ls(*l);
    for (std::string x; std::getline(ls, x, ',');) labels.push_back(x);
    if (labels.size() != files.size())
      throw UsageError("--labels: " + std::to_string(labels.size()) + " labels for " +
                       std::to_string(files.size()) + " histories");
  } else {
    for (const auto& f : files) {
      const std::string dir = std::filesystem::path(f).parent_path().string();
      labels.push_back(dir.empty() ? f : dir);
    }
  }
  const std::string out = args.require("out");
  const bool force = args.flag("force");
  args.finish();
  io::check_output_file(out, "--out", files, force);
#ifdef HAVE_TG_RENDER
  write_curves(files, labels, out);
  std::cout << "learning curves of " << files.size() << " runs -> " << out << "\n";
  return kExitOk;
#else
  throw UsageError("--plot: this build has no renderer (libpng)");
#endif
}

int run(Args& args) {
  if (auto list = args.get("plot")) return plot(args, *list);
  // Defaults: the config's policy.train section when --config is given, else the
  // reference's numbers (the same values config/default.yaml documents).
  config::PolicySettings ps;
  if (auto cfg = args.get("config")) ps = config::load_app_config(*cfg).policy;
  train::TrainOptions o;
  o.hp.epochs = ps.train.epochs;
  o.hp.batch = ps.train.batch;
  o.hp.learning_rate = ps.train.learning_rate;
  o.hp.lr_decay = ps.train.lr_decay;
  o.hp.lr_step_epochs = ps.train.lr_step_epochs;
  o.hp.rotation_weight = ps.train.rotation_weight;
  o.hp.near_goal_scale_mm = ps.train.near_goal_scale_mm;
  o.hp.validation_fraction = ps.train.validation_fraction;
  o.hp.dropout_rate = ps.train.dropout_rate;
  o.data = args.require("data");
  o.out = args.require("out");
  o.members = static_cast<int>(args.get_int("members", ps.train.members, {1, 64}));
  o.arch = policy::architecture_by_name(args.get_or("arch", ps.train.arch));
  {
    const int points = static_cast<int>(args.get_int("points", o.arch.points, {16, 8192}));
    const double width = args.get_double("width", 1.0, {0.125, 8.0});
    try {
      o.arch = policy::resized(o.arch, points, width);
      if (args.flag("cross-offsets")) o.arch = policy::with_cross_offsets(o.arch);
      if (args.flag("grasp-centred")) o.arch = policy::with_grasp_centring(o.arch);
    } catch (const ModelError& e) {
      throw UsageError(std::string("flags --points/--width: ") + e.what());
    }
  }
  o.hp.epochs = static_cast<int>(args.get_int("epochs", o.hp.epochs, {1, 100000}));
  o.hp.batch = static_cast<int>(args.get_int("batch", o.hp.batch, {1, 100000}));
  o.hp.learning_rate = args.get_double("lr", o.hp.learning_rate, {1e-8, 1.0});
  o.hp.lr_step_epochs = static_cast<int>(args.get_int("lr-step", o.hp.lr_step_epochs, {1, 100000}));
  o.hp.dropout_rate = args.get_double("dropout", o.hp.dropout_rate, {0.0, 0.95});
  o.hp.rotation_weight = args.get_double("rotation-weight", o.hp.rotation_weight, {0.0, 1e6});
  o.hp.near_goal_scale_mm =
      args.get_double("near-goal-scale", o.hp.near_goal_scale_mm, {0.0, 1000.0});
  o.bootstrap = args.flag("bootstrap");
  o.resume = args.flag("resume");
  const bool force = args.flag("force");
  o.threads = static_cast<int>(args.get_int("threads", ps.threads, {0, 256}));
  o.seed = args.get_int("seed", ps.seed, {0, 4294967295L});
  o.device = args.get_or("device", ps.device);
  o.max_samples = static_cast<std::size_t>(args.get_int("max-samples", 0, {0, 1000000000000L}));
  const bool quiet = args.flag("quiet");
  args.finish();
  if (const std::string why = policy::device_problem(o.device); !why.empty())
    throw UsageError("flag --device: " + why);
  if (o.resume && force)
    throw UsageError("--resume continues the ensemble in --out, --force replaces it: give one");
  if (io::same_or_inside(o.data, o.out))
    throw io::OutputConflict(o.out + ": --out would write over the dataset " + o.data);
  const std::string out = o.out;
  std::optional<Replacement> replacement;
  if (force) {
    replacement.emplace(out);
    o.out = replacement->staging();
  } else if (o.resume) {
    io::lock_output_dir(out, "--out");
  } else {
    io::claim_output_dir(out, "--out", {o.data});
  }

  const bool tty = isatty(STDERR_FILENO);
  o.progress = [&](const train::TrainProgress& p) {
    if (quiet) return;
    if (!p.epoch_done && !tty && p.step != p.steps) return;  // logs: one line per epoch
    const int width = 24;
    const int filled =
        static_cast<int>(width * static_cast<double>(p.step) / static_cast<double>(p.steps));
    std::ostringstream line;
    line << "epoch " << p.epoch << "/" << p.epochs << " ["
         << std::string(static_cast<std::size_t>(filled), '#')
         << std::string(static_cast<std::size_t>(width - filled), '.') << "] loss ";
    char buf[160];
    std::snprintf(buf, sizeof buf, "%.3f", p.loss);
    line << buf;
    if (!p.val_position_mm.empty()) {
      std::snprintf(buf, sizeof buf, "  val %.2f mm %.2f deg", mean(p.val_position_mm),
                    mean(p.val_rotation_deg));
      line << buf;
    }
    std::snprintf(buf, sizeof buf, "  %.0f member-samples/s", p.member_samples_per_s);
    line << buf << "  elapsed " << clock_text(p.elapsed_s) << "  ETA " << clock_text(p.eta_s);
    if (p.epoch_done) {
      std::cerr << (tty ? "\r\x1b[K" : "") << line.str() << "\n";
      if (!p.val_position_mm.empty()) {
        std::cerr << "  per member:";
        for (std::size_t m = 0; m < p.val_position_mm.size(); ++m) {
          std::snprintf(buf, sizeof buf, " [%zu] %.2f mm %.2f deg", m, p.val_position_mm[m],
                        p.val_rotation_deg[m]);
          std::cerr << buf;
        }
        std::cerr << "\n";
      }
    } else if (tty) {
      std::cerr << "\r\x1b[K" << line.str() << std::flush;
    }
  };
  const auto r = train::train_ensemble(o);
#ifdef HAVE_TG_RENDER
  if (!r.history.empty())
    write_learning_curve(r.history, (std::filesystem::path(o.out) / kCurveFile).string());
#endif
  if (replacement) replacement->commit();
  std::cout << "trained " << o.members << " " << o.arch.name << " members on " << r.train_samples
            << " samples (" << r.val_samples << " validation) in " << clock_text(r.seconds)
            << " -> " << out << "\n";
  char buf[96];
  for (std::size_t m = 0; m < r.val_position_mm.size(); ++m) {
    std::snprintf(buf, sizeof buf, "  member %zu: %.3f mm, %.3f deg\n", m, r.val_position_mm[m],
                  r.val_rotation_deg[m]);
    std::cout << buf;
  }
  const auto& v = r.validation;
  std::snprintf(buf, sizeof buf, "  ensemble: %.3f mm, %.3f deg; zero motion: %.3f mm, %.3f deg\n",
                v.ensemble_position_mm, v.ensemble_rotation_deg, v.trivial_position_mm,
                v.trivial_rotation_deg);
  std::cout << buf;
  for (const auto& b : v.bins) {
    if (b.samples == 0) continue;
    std::printf(
        "  true translation %g-%g mm (%ld samples): %.3f mm (zero motion %.3f), %.3f deg (zero "
        "motion %.3f)\n",
        b.lo_mm, b.hi_mm, b.samples, b.ensemble_position_mm, b.trivial_position_mm,
        b.ensemble_rotation_deg, b.trivial_rotation_deg);
  }
  return kExitOk;
}

const Registration reg{
    "train", "train a DeformerNet ensemble on a datagen dataset",
    "--data DIR --out DIR [--members 5] [--arch lite|reference|reference_bimanual]\n"
    "       [--points P] [--width X] [--cross-offsets] [--grasp-centred]\n"
    "       [--epochs E] [--batch B] [--lr R] [--lr-step E] [--dropout P] [--bootstrap]\n"
    "       [--resume | --force]\n"
    "       [--threads T] [--seed S] [--device cpu|cuda] [--max-samples N] [--quiet]\n"
    "       [--config F]\n"
    "       tissueguard train --plot H.csv[,H.csv...] --out F.png [--labels A,B...] [--force]\n\n"
    "  --plot           the held-out error of each run's mean member (its history.csv, or\n"
    "                   DIR/checkpoint/history.csv while it trains) against the samples each\n"
    "                   member trained on, with the first run's zero-motion error, to F.png\n"
    "                   (an existing F.png only with --force); labels default to the\n"
    "                   histories' directories\n"
    "  --data DIR       dataset directory (shards + dataset.yaml) from tissueguard datagen\n"
    "  --out DIR        ensemble directory to write: manifest.yaml + member-I.tgm, the\n"
    "                   epochs' history.csv and learning-curve.png;\n"
    "                   DIR/checkpoint holds the state after every epoch. DIR must be new\n"
    "                   or empty unless --resume or --force\n"
    "  --members N      ensemble size (default 5); member i is seeded with S + i\n"
    "  --arch A         network configuration (default lite; see docs/policy.md)\n"
    "  --points P       points per cloud instead of the configuration's (the dataset needs\n"
    "                   at least P; each cloud is farthest-point sampled to P)\n"
    "  --width X        every convolution and head layer X times as wide (default 1)\n"
    "  --cross-offsets  each point also gets its offset to the nearest point of the other\n"
    "                   cloud (3 more input channels per tower; docs/policy.md)\n"
    "  --grasp-centred  both clouds relative to the current cloud's grasp (docs/policy.md)\n"
    "  --epochs E       epochs (default 200, the reference's)\n"
    "  --batch B        samples per step and member (default 150)\n"
    "  --lr R           Adam learning rate (default 1e-3), x0.1 every --lr-step epochs (100)\n"
    "  --dropout P      dropout on the last hidden layer (for MC-dropout models; default 0)\n"
    "  --rotation-weight W  loss = MSE(p [mm]) + W * mean geodesic angle [rad] (default 54.65)\n"
    "  --near-goal-scale S  weight each sample's squared translation error by\n"
    "                   S^2 / (S^2 + |p|^2), normalised over the batch [mm] (default 0: plain "
    "MSE)\n"
    "  --bootstrap      each member trains on its own resample with replacement of the\n"
    "                   training split (seeded by the member's seed; give it again on\n"
    "                   --resume)\n"
    "  --resume         continue from DIR/checkpoint\n"
    "  --force          replace the ensemble in DIR: the new one is trained beside DIR and\n"
    "                   moved in when whole, then the old manifest, members and checkpoint\n"
    "                   go (a failed run leaves DIR as it was; other files stay)\n"
    "  --threads T      torch threads (default: all cores)\n"
    "  --seed S         base seed (default 2022)\n"
    "  --device D       torch device (default cpu)\n"
    "  --max-samples N  use only the first N samples (0 = all)\n"
    "  --quiet          no progress bar\n"
    "  --config F       take the defaults from F's policy.train section (flags override)\n"
    "  The loss is MSE(translation [mm]) + 54.65 x mean geodesic angle [rad]; validation\n"
    "  (5 %) reports the mean translation error [mm] and rotation error [deg] per member.",
    run};

}  // namespace
}  // namespace tissueguard::cli
#endif
