// The ensemble trainer: streams a datagen dataset into memory once (down-sampled to the
// architecture's point count by FPS), computes every sample's geometry once, then trains
// all members as one batched graph with per-member data order.
#include "tissueguard/train/trainer.h"

#include <ATen/Parallel.h>
#include <torch/csrc/autograd/profiler_legacy.h>
#include <torch/torch.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <numeric>
#include <random>
#include <sstream>
#include <thread>

#include "tissueguard/core/error.h"
#include "tissueguard/core/utc_time.h"
#include "tissueguard/io/dataset.h"
#include "tissueguard/io/output.h"
#include "tissueguard/policy/ensemble.h"
#include "tissueguard/policy/model_file.h"
#include "tissueguard/policy/runtime.h"
#include "tissueguard/policy/torch_network.h"

namespace tissueguard::train {

using namespace policy;

namespace fs = std::filesystem;
using torch::Tensor;

namespace {

constexpr double kRadToDeg = 57.29577951308232;

struct Example {
  std::vector<float> current;  // P x current_features(), channels last
  std::vector<float> goal;     // P x goal_features()
  float translation_mm[3];
  float rotation[9];  // row-major
  // Compact: a `reference` sample's full geometry is 1.2 MB, so 30,000 samples would not
  // fit in memory; make_batch expands it per step.
  CompactTowerGeometry geo_current, geo_goal;
};

// Farthest-point subsample of a channel-major C x P cloud to `points` columns (all channels
// follow the xyz choice), returned channels last.
std::vector<float> subsample(const Eigen::MatrixXf& cloud, int points) {
  const int P = static_cast<int>(cloud.cols()), C = static_cast<int>(cloud.rows());
  std::vector<float> xyz(static_cast<std::size_t>(3 * P));
  for (int j = 0; j < P; ++j)
    for (int c = 0; c < 3; ++c) xyz[static_cast<std::size_t>(3 * j + c)] = cloud(c, j);
  std::vector<int> keep(static_cast<std::size_t>(points));
  if (P == points)
    std::iota(keep.begin(), keep.end(), 0);
  else
    keep = farthest_point_sample(xyz.data(), P, points, 0);
  std::vector<float> out(static_cast<std::size_t>(points * C));
  for (int j = 0; j < points; ++j)
    for (int c = 0; c < C; ++c)
      out[static_cast<std::size_t>(j * C + c)] = cloud(c, keep[static_cast<std::size_t>(j)]);
  return out;
}

// What the training saw, independent of where the dataset lies and of its dataset.yaml
// (whose timestamps and shard order change when the same data is generated again): the
// sample count, the point count and a CRC-32 over every example's floats as loaded.
std::string content_identity(const std::vector<Example>& ex, int points) {
  std::uint32_t crc = 0;
  for (const Example& e : ex) {
    crc = crc32(e.current.data(), e.current.size() * sizeof(float), crc);
    crc = crc32(e.goal.data(), e.goal.size() * sizeof(float), crc);
    crc = crc32(e.translation_mm, sizeof e.translation_mm, crc);
    crc = crc32(e.rotation, sizeof e.rotation, crc);
  }
  char buf[96];
  std::snprintf(buf, sizeof buf, "%zu samples of %d points, content crc32 %08x", ex.size(), points,
                crc);
  return buf;
}

std::vector<Example> load_examples(const TrainOptions& o, std::string& identity) {
  io::DatasetReader reader(o.data);
  const Architecture& a = o.arch;
  if (reader.channels() != a.current_channels)
    throw FormatError(o.data + ": dataset has " + std::to_string(reader.channels()) +
                      " channels, architecture " + a.name + " needs " +
                      std::to_string(a.current_channels));
  if (reader.points() < a.points)
    throw FormatError(o.data + ": dataset has " + std::to_string(reader.points()) +
                      " points, architecture " + a.name + " needs at least " +
                      std::to_string(a.points));
  std::vector<Example> ex;
  io::Sample s;
  while (reader.next(s)) {
    Example e;
    e.current = subsample(s.current, a.points);
    e.goal = subsample(s.goal, a.points);
    for (int c = 0; c < 3; ++c) e.translation_mm[c] = s.translation_m.at(0)[c] * 1000.0f;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) e.rotation[r * 3 + c] = s.rotation.at(0)(r, c);
    ex.push_back(std::move(e));
    if (o.max_samples && ex.size() >= o.max_samples) break;
  }
  if (ex.size() < 2)
    throw FormatError(o.data + ": need at least 2 samples, found " + std::to_string(ex.size()));
  identity = content_identity(ex, a.points);
  // Geometry (and the towers' inputs) once per sample, on every core; the identity above is
  // the data's, before anything derived from it.
  const unsigned workers = std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (unsigned w = 0; w < workers; ++w)
    pool.emplace_back([&, w] {
      std::vector<float> cm(static_cast<std::size_t>(3 * a.points));
      for (std::size_t i = w; i < ex.size(); i += workers) {
        for (int side = 0; side < 2; ++side) {
          const auto& src = side == 0 ? ex[i].current : ex[i].goal;
          const int C = side == 0 ? a.current_channels : 3;
          for (int j = 0; j < a.points; ++j)
            for (int c = 0; c < 3; ++c)
              cm[static_cast<std::size_t>(c * a.points + j)] =
                  src[static_cast<std::size_t>(j * C + c)];
          (side == 0 ? ex[i].geo_current : ex[i].geo_goal) =
              compact_tower_geometry(cm.data(), a.points, a);
        }
        if (a.cross_offsets || a.grasp_centred) {
          TowerInputs t = tower_inputs(a, ex[i].current.data(), ex[i].goal.data());
          ex[i].current = std::move(t.current);
          ex[i].goal = std::move(t.goal);
        }
      }
    });
  for (auto& t : pool) t.join();
  return ex;
}

struct Batch {
  detail::BatchGeometry geo;
  Tensor current, goal;   // [G, B*P, current_features], [G, B*P, goal_features]
  Tensor translation_mm;  // [G, B, 3]
  Tensor rotation;        // [G, B, 3, 3]
};

// groups x B examples (group-major) into tensors.
// The labels of samples idx (groups x B, group-major): b.translation_mm [groups, B, 3] and
// b.rotation [groups, B, 3, 3], on the CPU.
void batch_labels(const std::vector<Example>& ex, const std::vector<std::size_t>& idx, int groups,
                  Batch& b) {
  const long n = static_cast<long>(idx.size()), B = n / groups;
  b.translation_mm = torch::empty({groups, B, 3});
  b.rotation = torch::empty({groups, B, 3, 3});
  float* pt = b.translation_mm.data_ptr<float>();
  float* pr = b.rotation.data_ptr<float>();
  for (long i = 0; i < n; ++i) {
    const Example& e = ex[idx[static_cast<std::size_t>(i)]];
    std::copy(e.translation_mm, e.translation_mm + 3, pt + i * 3);
    std::copy(e.rotation, e.rotation + 9, pr + i * 9);
  }
}

Batch make_batch(const std::vector<Example>& ex, const std::vector<std::size_t>& idx, int groups,
                 const Architecture& a, const torch::Device& dev) {
  const long n = static_cast<long>(idx.size()), B = n / groups, P = a.points,
             C = a.current_features(), CG = a.goal_features();
  Batch b;
  std::vector<TowerGeometry> full(static_cast<std::size_t>(2 * n));
  std::vector<const TowerGeometry*> gc(static_cast<std::size_t>(n)), gg(gc.size());
  b.current = torch::empty({groups, B * P, C});
  b.goal = torch::empty({groups, B * P, CG});
  batch_labels(ex, idx, groups, b);
  float* pc = b.current.data_ptr<float>();
  float* pg = b.goal.data_ptr<float>();
  // The samples in parallel: each writes its own rows.
  at::parallel_for(0, n, 1, [&](long begin, long end) {
    for (long i = begin; i < end; ++i) {
      const Example& e = ex[idx[static_cast<std::size_t>(i)]];
      std::copy(e.current.begin(), e.current.end(), pc + i * P * C);
      std::copy(e.goal.begin(), e.goal.end(), pg + i * P * CG);
      const auto k = static_cast<std::size_t>(i);
      full[2 * k] = expand(e.geo_current);
      full[2 * k + 1] = expand(e.geo_goal);
      gc[k] = &full[2 * k];
      gg[k] = &full[2 * k + 1];
    }
  });
  b.geo = detail::batch_geometry(gc, gg, groups, dev);
  if (dev != torch::kCPU) {
    b.current = b.current.to(dev);
    b.goal = b.goal.to(dev);
    b.translation_mm = b.translation_mm.to(dev);
    b.rotation = b.rotation.to(dev);
  }
  return b;
}

// Forward with optional dropout on the last hidden layer: [M, B, outputs].
Tensor forward(const detail::StackedParams& p, const Batch& b, double dropout, bool train) {
  Tensor h = detail::head_hidden(p, detail::encode(p, b.geo, b.current, b.goal));
  if (dropout > 0) h = torch::dropout(h, dropout, train);
  return detail::head_output(p, h);
}

// Mean errors over `val`: per member, of the ensemble (mean translation, SVD-mean rotation
// as the loop aggregates them) and of the trivial predictor (zero motion).
struct Validation {
  std::vector<double> pos, rot;  // per member [mm], [deg]
  ManifestValidation whole;
};

Validation validate(const detail::StackedParams& p, const std::vector<Example>& ex,
                    const std::vector<std::size_t>& val, int batch, const torch::Device& dev,
                    std::vector<SamplePredictions>* keep = nullptr) {
  torch::NoGradGuard ng;
  const int M = p.members;
  std::vector<double> sp(static_cast<std::size_t>(M), 0.0), sr(static_cast<std::size_t>(M), 0.0);
  double ep = 0, er = 0, tp = 0, tr = 0;
  // Bins of the true translation [mm]: at the goal, near it, on the way, far.
  const std::vector<double> edges = {0.0,  1.0,  3.0,
                                     10.0, 30.0, std::numeric_limits<double>::infinity()};
  std::vector<ValidationBin> bins(edges.size() - 1);
  for (std::size_t k = 0; k + 1 < edges.size(); ++k)
    bins[k].lo_mm = edges[k], bins[k].hi_mm = edges[k + 1];
  std::vector<std::array<double, 4>> bin_sum(bins.size(), {0, 0, 0, 0});
  // Through the loop's own fused CPU kernels where they cover the members (LibTorch's
  // operators are about 15 times slower at inference): a snapshot of this epoch's weights.
  std::unique_ptr<detail::FusedInference> fused;
  if (detail::fused_training_kernels() && detail::FusedInference::supports(p))
    fused = std::make_unique<detail::FusedInference>(p);
  for (std::size_t s = 0; s < val.size(); s += static_cast<std::size_t>(batch)) {
    std::vector<std::size_t> idx(
        val.begin() + static_cast<long>(s),
        val.begin() + static_cast<long>(std::min(val.size(), s + static_cast<std::size_t>(batch))));
    Batch b;     // the network's inputs only where LibTorch's operators take them
    Tensor out;  // [M, B, 9]
    if (fused) {
      batch_labels(ex, idx, 1, b);
      const long nb = static_cast<long>(idx.size()), O = fused->outputs();
      out = torch::empty({M, nb, O});
      std::vector<float> rows(static_cast<std::size_t>(M * O));
      float* po = out.data_ptr<float>();
      for (long i = 0; i < nb; ++i) {
        const Example& e = ex[idx[static_cast<std::size_t>(i)]];
        fused->predict(expand(e.geo_current), expand(e.geo_goal), e.current.data(), e.goal.data(),
                       rows.data());
        for (int m = 0; m < M; ++m) std::copy_n(rows.data() + m * O, O, po + (m * nb + i) * O);
      }
    } else {
      b = make_batch(ex, idx, 1, p.arch, dev);
      out = forward(p, b, 0.0, false);
    }
    Tensor t = out.narrow(2, 0, 3);
    Tensor perr = (t - b.translation_mm).norm(2, 2).sum(1).to(torch::kCPU);
    Tensor R = detail::gram_schmidt(out.narrow(2, 3, 6));  // [M, B, 3, 3]
    Tensor rerr = detail::geodesic(R, b.rotation.expand_as(R)).sum(1).to(torch::kCPU);
    if (keep) {
      const Tensor tc = t.to(torch::kCPU).to(torch::kDouble).contiguous();
      const Tensor rc = R.to(torch::kCPU).to(torch::kDouble).contiguous();
      const double* pt = tc.data_ptr<double>();
      const double* pr = rc.data_ptr<double>();
      const long nb = static_cast<long>(idx.size());
      for (long i = 0; i < nb; ++i) {
        const Example& e = ex[idx[static_cast<std::size_t>(i)]];
        SamplePredictions sp_i;
        sp_i.index = idx[static_cast<std::size_t>(i)];
        for (int c = 0; c < 3; ++c) sp_i.label_translation_mm[c] = e.translation_mm[c];
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 3; ++c) sp_i.label_rotation(r, c) = e.rotation[r * 3 + c];
        for (int m = 0; m < M; ++m) {
          MemberPrediction mp;
          for (int c = 0; c < 3; ++c) mp.translation_mm[c] = pt[(m * nb + i) * 3 + c];
          for (int r = 0; r < 3; ++r)
            for (int c = 0; c < 3; ++c) mp.rotation(r, c) = pr[(m * nb + i) * 9 + r * 3 + c];
          sp_i.members.push_back(mp);
        }
        keep->push_back(std::move(sp_i));
      }
    }
    for (int m = 0; m < M; ++m) {
      sp[static_cast<std::size_t>(m)] += perr[m].item<double>();
      sr[static_cast<std::size_t>(m)] += rerr[m].item<double>() * kRadToDeg;
    }
    // Ensemble: the mean translation and the projection of the mean rotation onto SO(3).
    Tensor label_t = b.translation_mm[0], label_R = b.rotation[0];          // [B, 3], [B, 3, 3]
    const Tensor e_pos = (t.mean(0) - label_t).norm(2, 1).to(torch::kCPU);  // [B]
    ep += e_pos.sum().item<double>();
    auto [U, S, Vh] = torch::linalg::svd(R.to(torch::kDouble).mean(0), false, c10::nullopt);
    Tensor d = torch::det(torch::matmul(U, Vh));
    Tensor D = torch::ones({d.size(0), 3}, torch::kDouble);
    D.select(1, 2).copy_(d.sign());
    Tensor Rm = torch::matmul(U * D.unsqueeze(1), Vh).to(torch::kFloat);
    const Tensor e_rot = detail::geodesic(Rm, label_R).to(torch::kCPU) * kRadToDeg;  // [B]
    const Tensor t_pos = label_t.norm(2, 1).to(torch::kCPU);
    const Tensor t_rot =
        detail::geodesic(torch::eye(3).expand_as(label_R).to(label_R.device()), label_R)
            .to(torch::kCPU) *
        kRadToDeg;
    er += e_rot.sum().item<double>();
    tp += t_pos.sum().item<double>();
    tr += t_rot.sum().item<double>();
    for (int64_t i = 0; i < t_pos.size(0); ++i) {
      const double mag = t_pos[i].item<double>();
      for (std::size_t k = 0; k < bins.size(); ++k)
        if (mag >= bins[k].lo_mm && mag < bins[k].hi_mm) {
          ++bins[k].samples;
          bin_sum[k][0] += e_pos[i].item<double>();
          bin_sum[k][1] += e_rot[i].item<double>();
          bin_sum[k][2] += mag;
          bin_sum[k][3] += t_rot[i].item<double>();
        }
    }
  }
  for (std::size_t k = 0; k < bins.size(); ++k) {
    if (bins[k].samples == 0) continue;
    const double c = static_cast<double>(bins[k].samples);
    bins[k].ensemble_position_mm = bin_sum[k][0] / c;
    bins[k].ensemble_rotation_deg = bin_sum[k][1] / c;
    bins[k].trivial_position_mm = bin_sum[k][2] / c;
    bins[k].trivial_rotation_deg = bin_sum[k][3] / c;
  }
  Validation v;
  const double n = static_cast<double>(val.size());
  for (int m = 0; m < M; ++m) {
    v.pos.push_back(sp[static_cast<std::size_t>(m)] / n);
    v.rot.push_back(sr[static_cast<std::size_t>(m)] / n);
  }
  v.whole.present = true;
  v.whole.samples = static_cast<long>(val.size());
  v.whole.ensemble_position_mm = ep / n;
  v.whole.ensemble_rotation_deg = er / n;
  v.whole.trivial_position_mm = tp / n;
  v.whole.trivial_rotation_deg = tr / n;
  v.whole.bins = bins;
  return v;
}

ModelMetadata member_meta(const TrainOptions& o, int m, const std::string& identity, int epochs,
                          const std::vector<double>& pos, const std::vector<double>& rot) {
  ModelMetadata meta;
  meta.architecture = o.arch;
  meta.seed = o.seed + m;
  meta.member_index = m;
  meta.dropout_rate = o.hp.dropout_rate;
  meta.data_identity = identity;
  meta.epochs = epochs;
  meta.val_position_mm = pos.empty() ? -1 : pos[static_cast<std::size_t>(m)];
  meta.val_rotation_deg = rot.empty() ? -1 : rot[static_cast<std::size_t>(m)];
  meta.created = utc_now_iso8601();
  return meta;
}

void write_members(const std::string& dir, const TrainOptions& o, const detail::StackedParams& p,
                   const std::string& identity, int epochs, const Validation& v) {
  const std::vector<double>& pos = v.pos;
  const std::vector<double>& rot = v.rot;
  fs::create_directories(dir);
  Manifest man;
  man.architecture = o.arch;
  man.data_identity = identity;
  man.created = utc_now_iso8601();
  man.dropout_rate = o.hp.dropout_rate;
  man.validation = v.whole;
  for (int m = 0; m < p.members; ++m) {
    const std::string file = "member-" + std::to_string(m) + ".tgm";
    const std::string path = (fs::path(dir) / file).string();
    write_member_file(path, member_meta(o, m, identity, epochs, pos, rot),
                      detail::unstack_params(p, m));
    man.members.push_back({file, o.seed + m, member_file_crc32(path),
                           pos.empty() ? -1 : pos[static_cast<std::size_t>(m)],
                           rot.empty() ? -1 : rot[static_cast<std::size_t>(m)],
                           static_cast<std::uint64_t>(fs::file_size(path))});
  }
  write_manifest(dir, man);
  if (p.members > 1) {
    // State half the members' measured disagreement on the probe input as the least the
    // loader accepts: a member later swapped for a copy of another is refused by name.
    // On the run's own threads: the loader configures the runtime, and its default (every
    // core) would stay for the rest of the run.
    EnsembleOptions eo;
    eo.threads = o.threads;
    auto policy = load_ensemble(dir, eo);
    const double least = probe_min_pairwise_mm(*policy, o.arch);
    man.probe_min_pairwise_mm = std::max(kProbeFloorMm, std::floor(least * 500.0) / 1000.0);
    write_manifest(dir, man);
  }
}

struct Split {
  std::vector<std::size_t> train, val;
};

// A fixed 95/5 split (seeded), the same for every member so their errors compare.
Split split_examples(std::size_t n, long seed, double validation_fraction) {
  std::vector<std::size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), std::mt19937_64(static_cast<std::uint64_t>(seed)));
  std::size_t n_val =
      std::max<std::size_t>(1, static_cast<std::size_t>(std::lround(validation_fraction * n)));
  n_val = std::min(n_val, n - 1);
  Split s;
  s.val.assign(order.begin(), order.begin() + static_cast<long>(n_val));
  s.train.assign(order.begin() + static_cast<long>(n_val), order.end());
  return s;
}

// Histories written before the member_samples column: read, with the count unknown.
constexpr const char* kHistoryHeaderWithoutCount =
    "epoch,learning_rate,train_loss,val_position_mm,val_rotation_deg,ensemble_position_mm,"
    "ensemble_rotation_deg,near_goal_position_mm,trivial_position_mm,member_samples_per_s";
const std::string kHistoryHeader = std::string(kHistoryHeaderWithoutCount) + ",member_samples";

}  // namespace

void write_history(const std::string& path, const std::vector<EpochRecord>& rows) {
  std::ostringstream out;
  out << kHistoryHeader << "\n";
  out.precision(9);
  for (const EpochRecord& r : rows)
    out << r.epoch << "," << r.learning_rate << "," << r.train_loss << "," << r.val_position_mm
        << "," << r.val_rotation_deg << "," << r.ensemble_position_mm << ","
        << r.ensemble_rotation_deg << "," << r.near_goal_position_mm << "," << r.trivial_position_mm
        << "," << r.member_samples_per_s << "," << r.member_samples << "\n";
  try {
    io::write_file(path, out.str());
  } catch (const std::exception& e) {
    throw ModelError(e.what());
  }
}

std::vector<EpochRecord> read_history(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw FormatError(path + ": cannot be read");
  std::string line;
  if (!std::getline(in, line) || (line != kHistoryHeader && line != kHistoryHeaderWithoutCount))
    throw FormatError(path + ":1: not a training history (expected the header '" + kHistoryHeader +
                      "')");
  const std::size_t columns = line == kHistoryHeader ? 11 : 10;
  std::vector<EpochRecord> rows;
  for (int n = 2; std::getline(in, line); ++n) {
    if (line.empty()) continue;
    std::vector<double> v;
    std::stringstream cells(line);
    std::string cell;
    while (std::getline(cells, cell, ',')) {
      char* end = nullptr;
      const double x = std::strtod(cell.c_str(), &end);
      if (cell.empty() || end != cell.c_str() + cell.size())
        throw FormatError(path + ":" + std::to_string(n) + ": '" + cell + "' is not a number");
      v.push_back(x);
    }
    if (v.size() != columns)
      throw FormatError(path + ":" + std::to_string(n) + ": " + std::to_string(v.size()) +
                        " values, expected " + std::to_string(columns));
    EpochRecord r;
    r.epoch = static_cast<int>(v[0]);
    if (r.epoch != v[0] || r.epoch < 1 || (!rows.empty() && r.epoch != rows.back().epoch + 1))
      throw FormatError(path + ":" + std::to_string(n) + ": epoch " + std::to_string(v[0]) +
                        " does not follow the row before");
    r.learning_rate = v[1];
    r.train_loss = v[2];
    r.val_position_mm = v[3];
    r.val_rotation_deg = v[4];
    r.ensemble_position_mm = v[5];
    r.ensemble_rotation_deg = v[6];
    r.near_goal_position_mm = v[7];
    r.trivial_position_mm = v[8];
    r.member_samples_per_s = v[9];
    r.member_samples = columns == 11 ? v[10] : std::numeric_limits<double>::quiet_NaN();
    rows.push_back(r);
  }
  return rows;
}

ValidateReport validate_ensemble(const ValidateOptions& o) {
  configure_runtime({o.threads, true});
  torch::Device dev(o.device);
  Manifest man = read_manifest(o.ensemble);
  TrainOptions t;
  t.data = o.data;
  t.arch = man.architecture;
  t.max_samples = o.max_samples;
  std::string identity;
  const std::vector<Example> ex = load_examples(t, identity);
  ValidateReport r;
  if (!o.test_set && identity != man.data_identity) {
    // Ensembles trained before the content identity name their data by path, count and a
    // CRC of dataset.yaml, which a regenerated dataset never reproduces: for them only the
    // count can be checked, and the report says so.
    const std::string legacy_tail =
        ", " + std::to_string(ex.size()) + " samples, dataset.yaml crc32 ";
    const std::size_t at = man.data_identity.rfind(legacy_tail);
    const bool legacy =
        at != std::string::npos && man.data_identity.size() == at + legacy_tail.size() + 8;
    if (!legacy)
      throw ModelError(o.ensemble + "/manifest.yaml: trained on '" + man.data_identity +
                       "', not on '" + identity +
                       "': the held-out split would not be the training's");
    r.identity_note = "the manifest names its data by path and dataset.yaml ('" +
                      man.data_identity + "'): only the sample count (" +
                      std::to_string(ex.size()) + ") was checked; this dataset is '" + identity +
                      "'";
  }
  std::vector<std::size_t> measured;
  if (o.test_set) {
    measured.resize(ex.size());
    std::iota(measured.begin(), measured.end(), std::size_t{0});
  } else {
    measured = split_examples(ex.size(), o.seed, o.validation_fraction).val;
  }
  std::vector<TensorMap> maps(man.members.size());
  std::vector<const TensorMap*> ptrs;
  for (std::size_t m = 0; m < man.members.size(); ++m) {
    ModelMetadata meta;
    read_member_file((fs::path(o.ensemble) / man.members[m].file).string(), meta, maps[m]);
    if (m == 0 && !o.test_set && meta.seed != o.seed)
      throw ModelError(o.ensemble + ": member 0 was seeded " + std::to_string(meta.seed) +
                       ", not --seed " + std::to_string(o.seed) +
                       ": the held-out split would not be the training's");
    ptrs.push_back(&maps[m]);
  }
  const detail::StackedParams p = detail::stack_params(man.architecture, ptrs, dev);
  const Validation v =
      validate(p, ex, measured, 32, dev, o.keep_predictions ? &r.samples : nullptr);
  if (o.write && !o.test_set) {
    man.validation = v.whole;
    write_manifest(o.ensemble, man);
  }
  r.val_position_mm = v.pos;
  r.val_rotation_deg = v.rot;
  r.validation = v.whole;
  return r;
}

double translation_loss_mm2(const std::vector<Eigen::Vector3d>& predicted_mm,
                            const std::vector<Eigen::Vector3d>& true_mm,
                            double near_goal_scale_mm) {
  if (predicted_mm.empty() || predicted_mm.size() != true_mm.size())
    throw ModelError("translation loss: " + std::to_string(predicted_mm.size()) +
                     " predictions for " + std::to_string(true_mm.size()) + " labels");
  const auto b = static_cast<long>(predicted_mm.size());
  Tensor pred = torch::empty({1, b, 3}, torch::kFloat64),
         label = torch::empty({1, b, 3}, torch::kFloat64);
  for (long i = 0; i < b; ++i)
    for (long c = 0; c < 3; ++c) {
      pred[0][i][c] = predicted_mm[static_cast<std::size_t>(i)][c];
      label[0][i][c] = true_mm[static_cast<std::size_t>(i)][c];
    }
  return detail::translation_loss(pred, label, near_goal_scale_mm).item<double>();
}

std::vector<std::vector<std::size_t>> member_training_samples(const std::vector<std::size_t>& train,
                                                              const std::vector<long>& seeds,
                                                              bool bootstrap) {
  std::vector<std::vector<std::size_t>> out(seeds.size(), train);
  if (!bootstrap || train.empty()) return out;
  for (std::size_t m = 0; m < seeds.size(); ++m) {
    // Its own stream (not the epochs' shuffle seeds), so the resample is fixed for the run.
    std::mt19937_64 rng(static_cast<std::uint64_t>(seeds[m]) * 104729u + 17u);
    std::uniform_int_distribution<std::size_t> pick(0, train.size() - 1);
    for (std::size_t& i : out[m]) i = train[pick(rng)];
  }
  return out;
}

TrainReport train_ensemble(const TrainOptions& o) {
  const auto t_start = std::chrono::steady_clock::now();
  o.arch.validate();
  if (o.members < 1) throw ModelError("train: members must be at least 1");
  const Hyperparameters& hp = o.hp;
  configure_runtime({o.threads, true});
  torch::Device dev(o.device);
  struct KernelChoice {
    bool before = detail::fused_training_kernels();
    explicit KernelChoice(bool fused) { detail::set_fused_training_kernels(fused); }
    ~KernelChoice() { detail::set_fused_training_kernels(before); }
  } kernel_choice(o.fused_kernels);

  std::string identity;
  const std::vector<Example> ex = load_examples(o, identity);
  const Split split = split_examples(ex.size(), o.seed, hp.validation_fraction);
  const std::vector<std::size_t>& val = split.val;
  const std::vector<std::size_t>& train = split.train;

  std::vector<long> seeds;
  for (int m = 0; m < o.members; ++m) seeds.push_back(o.seed + m);
  detail::StackedParams p = detail::init_params(o.arch, seeds, dev);
  const std::vector<std::vector<std::size_t>> member_samples =
      member_training_samples(train, seeds, o.bootstrap);
  const fs::path ckpt = fs::path(o.out) / "checkpoint";
  int start_epoch = 0;
  if (o.resume) {
    Manifest man = read_manifest(ckpt.string());
    if (man.architecture != o.arch)
      throw ModelError((ckpt / "manifest.yaml").string() +
                       ": checkpoint architecture differs from --arch");
    if (static_cast<int>(man.members.size()) != o.members)
      throw ModelError((ckpt / "manifest.yaml").string() + ": checkpoint has " +
                       std::to_string(man.members.size()) + " members, asked for " +
                       std::to_string(o.members));
    std::vector<TensorMap> maps(man.members.size());
    std::vector<const TensorMap*> ptrs;
    for (std::size_t m = 0; m < man.members.size(); ++m) {
      ModelMetadata meta;
      read_member_file((ckpt / man.members[m].file).string(), meta, maps[m]);
      start_epoch = meta.epochs;
      ptrs.push_back(&maps[m]);
    }
    p = detail::stack_params(o.arch, ptrs, dev);
  }
  std::vector<EpochRecord> history;
  if (o.resume && fs::exists(ckpt / "history.csv")) {
    history = read_history((ckpt / "history.csv").string());
    while (!history.empty() && history.back().epoch > start_epoch) history.pop_back();
  }
  for (auto& kv : p.p) kv.second.set_requires_grad(true);
  torch::optim::Adam opt(p.list(), torch::optim::AdamOptions(hp.learning_rate));
  if (o.resume && fs::exists(ckpt / "optimizer.pt"))
    torch::load(opt, (ckpt / "optimizer.pt").string());

  const int B = std::max(1, std::min<int>(hp.batch, static_cast<int>(train.size())));
  const std::size_t steps =
      (train.size() + static_cast<std::size_t>(B) - 1) / static_cast<std::size_t>(B);
  TrainReport report;
  report.train_samples = train.size();
  report.val_samples = val.size();
  Validation v;
  std::vector<double>& pos = v.pos;
  std::vector<double>& rot = v.rot;
  const auto t_train = std::chrono::steady_clock::now();
  auto throughput = [&](double steps_done) {
    const double s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_train).count();
    return s > 0 ? steps_done * B * o.members / s : 0.0;
  };
  double batch_s = 0, forward_s = 0, backward_s = 0, optimizer_s = 0;  // TrainProgress
  for (int epoch = start_epoch; epoch < hp.epochs; ++epoch) {
    const double lr =
        hp.learning_rate * std::pow(hp.lr_decay, epoch / std::max(1, hp.lr_step_epochs));
    for (auto& g : opt.param_groups()) static_cast<torch::optim::AdamOptions&>(g.options()).lr(lr);
    torch::manual_seed(static_cast<std::uint64_t>(o.seed * 1000 + epoch));  // dropout masks
    // Each member its own order (of its own resample with bootstrap); the last short batch
    // wraps around so all members step together with equal batch sizes.
    std::vector<std::vector<std::size_t>> perm = member_samples;
    for (int m = 0; m < o.members; ++m)
      std::shuffle(perm[static_cast<std::size_t>(m)].begin(),
                   perm[static_cast<std::size_t>(m)].end(),
                   std::mt19937_64(static_cast<std::uint64_t>((o.seed + m) * 7919 + epoch)));
    double running = 0;
    const auto t_epoch = std::chrono::steady_clock::now();
    // TG_TORCH_PROFILE=FILE: a Chrome trace of the first epoch's operators (speed work).
    std::unique_ptr<torch::autograd::profiler::RecordProfile> profile;
    if (const char* prof = std::getenv("TG_TORCH_PROFILE"); prof && epoch == start_epoch)
      profile = std::make_unique<torch::autograd::profiler::RecordProfile>(std::string(prof));
    for (std::size_t s = 0; s < steps; ++s) {
      std::vector<std::size_t> idx;
      for (int m = 0; m < o.members; ++m)
        for (int k = 0; k < B; ++k)
          idx.push_back(perm[static_cast<std::size_t>(
              m)][(s * static_cast<std::size_t>(B) + static_cast<std::size_t>(k)) % train.size()]);
      const auto t0 = std::chrono::steady_clock::now();
      Batch b = make_batch(ex, idx, o.members, o.arch, dev);
      const auto t1 = std::chrono::steady_clock::now();
      Tensor out = forward(p, b, hp.dropout_rate, true);  // [M, B, 9]
      const Tensor loss = detail::pose_loss(out, b.translation_mm, b.rotation,
                                            hp.near_goal_scale_mm, hp.rotation_weight);  // [M]
      const auto t2 = std::chrono::steady_clock::now();
      opt.zero_grad();
      loss.sum().backward();
      const auto t3 = std::chrono::steady_clock::now();
      if (o.fused_kernels)
        detail::adam_step(opt);
      else
        opt.step();
      running += loss.mean().item<double>();
      const auto t4 = std::chrono::steady_clock::now();
      batch_s += std::chrono::duration<double>(t1 - t0).count();
      forward_s += std::chrono::duration<double>(t2 - t1).count();
      backward_s += std::chrono::duration<double>(t3 - t2).count();
      optimizer_s += std::chrono::duration<double>(t4 - t3).count();
      if (o.progress) {
        TrainProgress pr;
        pr.epoch = epoch + 1;
        pr.epochs = hp.epochs;
        pr.step = s + 1;
        pr.steps = steps;
        pr.loss = running / static_cast<double>(s + 1);
        pr.val_position_mm = pos;
        pr.val_rotation_deg = rot;
        pr.elapsed_s =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
        const double done =
            (epoch - start_epoch) + static_cast<double>(s + 1) / static_cast<double>(steps);
        pr.eta_s = pr.elapsed_s / done * (hp.epochs - start_epoch - done);
        pr.member_samples_per_s = throughput(done * static_cast<double>(steps));
        pr.batch_s = batch_s;
        pr.forward_s = forward_s;
        pr.backward_s = backward_s;
        pr.optimizer_s = optimizer_s;
        o.progress(pr);
      }
    }
    profile.reset();
    const double epoch_s =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t_epoch).count();
    v = validate(p, ex, val, B, dev);
    write_members(ckpt.string(), o, p, identity, epoch + 1, v);
    torch::save(opt, (ckpt / "optimizer.pt").string());
    {
      EpochRecord r;
      r.epoch = epoch + 1;
      r.learning_rate = lr;
      r.train_loss = running / static_cast<double>(steps);
      r.val_position_mm = std::accumulate(pos.begin(), pos.end(), 0.0) / pos.size();
      r.val_rotation_deg = std::accumulate(rot.begin(), rot.end(), 0.0) / rot.size();
      r.ensemble_position_mm = v.whole.ensemble_position_mm;
      r.ensemble_rotation_deg = v.whole.ensemble_rotation_deg;
      r.near_goal_position_mm = std::numeric_limits<double>::quiet_NaN();
      for (const auto& bin : v.whole.bins)
        if (bin.lo_mm == 0.0 && bin.samples > 0) r.near_goal_position_mm = bin.ensemble_position_mm;
      r.trivial_position_mm = v.whole.trivial_position_mm;
      r.member_samples_per_s =
          epoch_s > 0 ? static_cast<double>(steps) * B * o.members / epoch_s : 0.0;
      r.member_samples =
          (history.empty() ? 0.0 : history.back().member_samples) + static_cast<double>(steps) * B;
      history.push_back(r);
      write_history((ckpt / "history.csv").string(), history);
    }
    if (o.progress) {
      TrainProgress pr;
      pr.epoch = epoch + 1;
      pr.epochs = hp.epochs;
      pr.step = pr.steps = steps;
      pr.loss = running / static_cast<double>(steps);
      pr.epoch_done = true;
      pr.val_position_mm = pos;
      pr.val_rotation_deg = rot;
      pr.elapsed_s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
      const double done = epoch + 1 - start_epoch;
      pr.eta_s = pr.elapsed_s / done * (hp.epochs - epoch - 1);
      pr.member_samples_per_s = throughput(done * static_cast<double>(steps));
      o.progress(pr);
    }
  }
  if (pos.empty()) v = validate(p, ex, val, B, dev);
  write_members(o.out, o, p, identity, hp.epochs, v);
  write_history((fs::path(o.out) / "history.csv").string(), history);
  report.history = history;
  report.validation = v.whole;
  report.val_position_mm = pos;
  report.val_rotation_deg = rot;
  report.epochs = hp.epochs;
  report.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t_start).count();
  return report;
}

}  // namespace tissueguard::train
