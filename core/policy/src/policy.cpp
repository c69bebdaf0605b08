// The ensemble and MC-dropout policies over the batched network (network.cpp), TorchScript
// members, and reference state-dict import.
#include <torch/script.h>
#include <torch/torch.h>

#include <chrono>
#include <cmath>
#include <exception>
#include <filesystem>
#include <limits>
#include <sstream>

#include "fused.h"
#include "state_dict.h"
#include "tissueguard/core/error.h"
#include "tissueguard/core/utc_time.h"
#include "tissueguard/policy/ensemble.h"
#include "tissueguard/policy/runtime.h"
#include "tissueguard/policy/torch_network.h"

namespace tissueguard::policy {

namespace fs = std::filesystem;
using detail::StackedParams;
using torch::Tensor;

namespace {

using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

torch::Device parse_device(const std::string& s) {
  if (const std::string why = device_problem(s); !why.empty()) throw ModelError(why);
  return torch::Device(s);
}

void check_input(const NetworkInput& in, int points, int channels) {
  if (in.current.rows() != channels || in.current.cols() != points)
    throw CloudError("network input: current is " + std::to_string(in.current.rows()) + "x" +
                     std::to_string(in.current.cols()) + ", expected " + std::to_string(channels) +
                     "x" + std::to_string(points));
  if (in.goal.rows() != 3 || in.goal.cols() != points)
    throw CloudError("network input: goal is " + std::to_string(in.goal.rows()) + "x" +
                     std::to_string(in.goal.cols()) + ", expected 3x" + std::to_string(points));
  if (!in.current.allFinite() || !in.goal.allFinite())
    throw CloudError("network input is not finite");
}

// Output rows [R, 9*arms] -> member predictions of the first arm.
MemberPredictions to_predictions(const Tensor& out_in) {
  Tensor out = out_in.to(torch::kCPU).to(torch::kFloat64).contiguous();
  Tensor rot = detail::gram_schmidt(out.narrow(1, 3, 6)).contiguous();
  const long n = out.size(0);
  MemberPredictions preds(static_cast<std::size_t>(n));
  const double* o = out.data_ptr<double>();
  const double* r = rot.data_ptr<double>();
  const long stride = out.size(1);
  for (long i = 0; i < n; ++i) {
    auto& p = preds[static_cast<std::size_t>(i)];
    p.translation_mm = Eigen::Vector3d(o[i * stride], o[i * stride + 1], o[i * stride + 2]);
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) p.rotation(a, b) = r[i * 9 + a * 3 + b];
    if (!p.translation_mm.allFinite() || !p.rotation.allFinite())
      throw ModelError("member " + std::to_string(i) + " produced a non-finite prediction");
  }
  return preds;
}

class NativePolicy : public Policy {
 public:
  NativePolicy(StackedParams params, const EnsembleOptions& o, std::string source,
               int mc_samples = 0, double mc_rate = 0.0)
      : params_(std::move(params)),
        device_(parse_device(o.device)),
        batched_(o.batched),
        source_(std::move(source)),
        mc_samples_(mc_samples),
        mc_rate_(mc_rate),
        gen_(at::detail::createCPUGenerator(static_cast<std::uint64_t>(o.seed))) {
    configure_runtime({o.threads, true});
    for (auto& kv : params_.p) kv.second = kv.second.to(device_);
    for (int i = 0; i < params_.members; ++i) singles_.push_back(params_.member(i));
    if (o.fused && device_.is_cpu() && detail::FusedEncoders::supports(params_.arch)) {
      std::vector<TensorMap> members;
      for (int i = 0; i < params_.members; ++i)
        members.push_back(detail::unstack_params(params_, i));
      fused_ = std::make_unique<detail::FusedEncoders>(params_.arch, members);
      head_ = std::make_unique<detail::FusedHead>(params_.arch, members);
    }
  }

  int points() const override { return params_.arch.points; }
  int current_channels() const override { return params_.arch.current_channels; }
  int members() const override { return mc_samples_ > 0 ? mc_samples_ : params_.members; }
  std::string identity() const override { return identity_; }
  void set_identity(std::string identity) { identity_ = std::move(identity); }

  std::string describe() const override {
    std::ostringstream s;
    if (mc_samples_ > 0)
      s << "DeformerNet MC dropout (rate " << mc_rate_ << ", " << mc_samples_ << " samples)";
    else
      s << "DeformerNet ensemble of " << params_.members
        << (batched_ ? " (batched)" : " (sequential)");
    s << (fused_ ? ", fused CPU encoders" : ", LibTorch encoders");
    s << ", " << params_.arch.summary() << ", from " << source_;
    return s.str();
  }

  PolicyOutput predict(const NetworkInput& in) override {
    const Architecture& a = params_.arch;
    check_input(in, a.points, a.current_channels);
    PolicyOutput out;
    const auto t0 = Clock::now();
    // Geometry depends on the clouds only: once per input, both towers concurrently on
    // torch's own pool (a thread of our own would compete with the pool's spinning workers).
    using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const RowMajor cur_rows = in.current.topRows(3);
    const RowMajor goal_rows = in.goal;
    TowerGeometry geo[2];
    std::exception_ptr failed[2];
    at::parallel_for(0, 2, 1, [&](long begin, long end) {
      for (long t = begin; t < end; ++t) try {
          geo[t] = tower_geometry(t == 0 ? cur_rows.data() : goal_rows.data(), a.points, a);
        } catch (...) {
          failed[t] = std::current_exception();
        }
    });
    for (const auto& e : failed)
      if (e) std::rethrow_exception(e);
    const TowerGeometry& cur_geo = geo[0];
    const TowerGeometry& goal_geo = geo[1];
    detail::BatchGeometry bg;
    if (!fused_) bg = detail::batch_geometry({&cur_geo}, {&goal_geo}, 1, device_);
    // Eigen is column-major: C x P data is already point-major, i.e. channels last.
    TowerInputs inputs = tower_inputs(a, in.current.data(), in.goal.data());
    Tensor cur, goal;  // the LibTorch path's inputs (the fused path reads `inputs`)
    if (!fused_) {
      cur = torch::from_blob(inputs.current.data(), {1, a.points, a.current_features()},
                             torch::kFloat32)
                .to(device_, false, true);
      goal = torch::from_blob(inputs.goal.data(), {1, a.points, a.goal_features()}, torch::kFloat32)
                 .to(device_, false, true);
    }
    out.timings.geometry_ms = ms_since(t0);

    torch::InferenceMode guard;
    Tensor result;
    if (fused_) {
      result = fused_predict(cur_geo, goal_geo, inputs, out.timings);
    } else if (batched_ || mc_samples_ > 0) {
      const auto t1 = Clock::now();
      Tensor enc = detail::encode(params_, bg, cur, goal,
                                  device_.is_cpu() ? &out.timings.level_ms : nullptr);
      sync();
      out.timings.encoder_ms = ms_since(t1);
      const auto t2 = Clock::now();
      Tensor h = detail::head_hidden(params_, enc);  // [M, 1, H]
      if (mc_samples_ > 0) {
        // Dropout on the last hidden layer; fc1..fc4 are deterministic, so only fc5 sees
        // the K masks, as one batch.
        const long H = h.size(2);
        Tensor keep = torch::full({mc_samples_, H}, 1.0 - mc_rate_);
        Tensor mask =
            at::bernoulli(keep, gen_).div_(mc_rate_ < 1.0 ? 1.0 - mc_rate_ : 1.0).to(device_);
        Tensor hk = (h[0] * mask).unsqueeze(0);  // [1, K, H]
        result = detail::head_output(params_, hk)[0];
      } else {
        result = detail::head_output(params_, h).squeeze(1);  // [M, outputs]
      }
      sync();
      out.timings.head_ms = ms_since(t2);
    } else {
      std::vector<Tensor> rows;
      for (int i = 0; i < params_.members; ++i) {
        const StackedParams& m = singles_[static_cast<std::size_t>(i)];
        const auto t1 = Clock::now();
        Tensor enc =
            detail::encode(m, bg, cur, goal, device_.is_cpu() ? &out.timings.level_ms : nullptr);
        sync();
        out.timings.encoder_ms += ms_since(t1);
        const auto t2 = Clock::now();
        rows.push_back(detail::head_output(m, detail::head_hidden(m, enc)).squeeze(1));
        sync();
        out.timings.head_ms += ms_since(t2);
      }
      result = torch::cat(rows, 0);
    }
    out.members = to_predictions(result);
    out.timings.total_ms = ms_since(t0);
    return out;
  }

  void reseed(long seed) {
    gen_ = at::detail::createCPUGenerator(static_cast<std::uint64_t>(seed));
  }

 private:
  void sync() const {
    if (device_.is_cuda()) torch::cuda::synchronize();
  }
  // The whole network on the CPU without LibTorch's operators: the fused encoders, then the
  // head's vector loops. Batched: the encoders of all members as one set of tasks; sequential:
  // one member at a time (the same arithmetic per member, so the same numbers). MC dropout:
  // the K masks on member 0's last hidden layer, then fc5 K times. -> [rows, outputs].
  Tensor fused_predict(const TowerGeometry& cur, const TowerGeometry& goal, const TowerInputs& in,
                       PredictionTimings& timings) {
    const int M = params_.members, F2 = head_->inputs(), H = head_->hidden();
    const int outputs = head_->outputs();
    const auto parallel = [](long n, const std::function<void(long, long)>& body) {
      at::parallel_for(0, n, 1, body);
    };
    encodings_.resize(static_cast<std::size_t>(M) * F2);
    hidden_.resize(static_cast<std::size_t>(M) * H);
    const int rows = mc_samples_ > 0 ? mc_samples_ : M;
    Tensor result = torch::empty({rows, outputs}, torch::kFloat32);
    float* res = result.data_ptr<float>();
    const bool together = batched_ || mc_samples_ > 0;
    for (int first = 0; first < M; first += together ? M : 1) {
      const int count = together ? M : 1;
      const auto t1 = Clock::now();
      fused_->encode(cur, goal, in.current.data(), in.goal.data(), first, count,
                     encodings_.data() + static_cast<std::size_t>(first) * F2, parallel,
                     &timings.level_ms);
      timings.encoder_ms += ms_since(t1);
      const auto t2 = Clock::now();
      for (int m = first; m < first + count; ++m) {
        float* h = hidden_.data() + static_cast<std::size_t>(m) * H;
        head_->hidden_layers(m, encodings_.data() + static_cast<std::size_t>(m) * F2, h);
        if (mc_samples_ == 0) head_->output_layer(m, h, res + static_cast<long>(m) * outputs);
      }
      timings.head_ms += ms_since(t2);
    }
    if (mc_samples_ > 0) {
      const auto t2 = Clock::now();
      // Dropout on the last hidden layer; fc1..fc4 are deterministic, so only fc5 sees the K
      // masks (drawn from the seeded generator as the LibTorch path draws them).
      Tensor keep = torch::full({mc_samples_, H}, 1.0 - mc_rate_);
      Tensor mask =
          at::bernoulli(keep, gen_).div_(mc_rate_ < 1.0 ? 1.0 - mc_rate_ : 1.0).contiguous();
      const float* mk = mask.data_ptr<float>();
      std::vector<float> row(static_cast<std::size_t>(H));
      for (int k = 0; k < mc_samples_; ++k) {
        for (int j = 0; j < H; ++j)
          row[static_cast<std::size_t>(j)] =
              hidden_[static_cast<std::size_t>(j)] * mk[static_cast<long>(k) * H + j];
        head_->output_layer(0, row.data(), res + static_cast<long>(k) * outputs);
      }
      timings.head_ms += ms_since(t2);
    }
    return result;
  }
  StackedParams params_;
  std::string identity_;
  torch::Device device_;
  bool batched_;
  std::string source_;
  int mc_samples_;
  double mc_rate_;
  at::Generator gen_;
  std::vector<StackedParams> singles_;
  std::unique_ptr<detail::FusedEncoders> fused_;  ///< CPU inference; null: LibTorch encoders
  std::unique_ptr<detail::FusedHead> head_;       ///< with fused_: the head's vector loops
  std::vector<float> encodings_, hidden_;         ///< fused_predict's [M, 2F] and [M, H]
};

struct LoadedMember {
  ModelMetadata meta;
  TensorMap tensors;
};

// Loads and cross-checks every member before anything is built (no half-loaded ensemble).
std::vector<LoadedMember> load_members(const std::string& dir, Manifest& manifest) {
  manifest = read_manifest(dir);
  std::vector<LoadedMember> out;
  for (std::size_t i = 0; i < manifest.members.size(); ++i) {
    const auto& mm = manifest.members[i];
    const std::string path = (fs::path(dir) / mm.file).string();
    LoadedMember m;
    const std::uint32_t crc = read_member_file(path, m.meta, m.tensors, mm.bytes);
    if (crc != mm.crc32)
      throw ModelError(path + ": CRC " + std::to_string(crc) + " differs from the manifest's " +
                       std::to_string(mm.crc32) + " (file replaced or corrupt)");
    if (m.meta.architecture != manifest.architecture)
      throw ModelError(path + ": architecture (" + m.meta.architecture.summary() +
                       ") disagrees with the manifest (" + manifest.architecture.summary() + ")");
    if (m.meta.seed != mm.seed)
      throw ModelError(path + ": seed " + std::to_string(m.meta.seed) +
                       " disagrees with the manifest's " + std::to_string(mm.seed));
    if (m.meta.data_identity != manifest.data_identity)
      throw ModelError(path + ": data identity disagrees with the manifest");
    // A copy of another member adds nothing to the spread the detector reads: five clones
    // would load as "an ensemble of 5" whose variance is zero at every step.
    for (std::size_t j = 0; j < out.size(); ++j)
      if (out[j].tensors == m.tensors)
        throw ModelError(path + ": has the same weights as " +
                         (fs::path(dir) / manifest.members[j].file).string() +
                         " (members must differ)");
    out.push_back(std::move(m));
  }
  return out;
}

StackedParams stack_loaded(const std::vector<LoadedMember>& members, const Architecture& arch) {
  std::vector<const TensorMap*> maps;
  for (const auto& m : members) maps.push_back(&m.tensors);
  return detail::stack_params(arch, maps, torch::kCPU);
}

class ScriptedPolicy : public Policy {
 public:
  ScriptedPolicy(const std::vector<std::string>& files, int points, int channels,
                 const EnsembleOptions& o)
      : points_(points), channels_(channels), device_(parse_device(o.device)) {
    configure_runtime({o.threads, true});
    for (const auto& f : files) {
      if (!fs::exists(f)) throw ModelError(f + ": file not found");
      try {
        auto m = torch::jit::load(f, device_);
        m.eval();
        if (!m.find_method("forward"))
          throw ModelError(f + ": TorchScript module has no forward()");
        modules_.push_back(std::move(m));
      } catch (const c10::Error& e) {
        throw ModelError(
            f + ": not a loadable TorchScript module: " + std::string(e.what_without_backtrace()));
      }
      files_.push_back(f);
    }
    if (modules_.empty()) throw ModelError("TorchScript ensemble: no member files");
  }
  int points() const override { return points_; }
  int current_channels() const override { return channels_; }
  int members() const override { return static_cast<int>(modules_.size()); }
  std::string describe() const override {
    return "TorchScript ensemble of " + std::to_string(modules_.size()) + " (" + files_.front() +
           ", ...)";
  }
  PolicyOutput predict(const NetworkInput& in) override {
    check_input(in, points_, channels_);
    PolicyOutput out;
    const auto t0 = Clock::now();
    torch::InferenceMode guard;
    using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
    const RowMajor cur_rows = in.current, goal_rows = in.goal;
    Tensor cur = torch::from_blob(const_cast<float*>(cur_rows.data()), {1, channels_, points_},
                                  torch::kFloat32)
                     .to(device_, false, true);
    Tensor goal =
        torch::from_blob(const_cast<float*>(goal_rows.data()), {1, 3, points_}, torch::kFloat32)
            .to(device_, false, true);
    std::vector<Tensor> rows;
    for (std::size_t i = 0; i < modules_.size(); ++i) {
      c10::IValue v;
      try {
        v = modules_[i].forward({cur, goal});
      } catch (const c10::Error& e) {
        throw ModelError(files_[i] +
                         ": forward failed: " + std::string(e.what_without_backtrace()));
      }
      if (!v.isTensor()) throw ModelError(files_[i] + ": forward must return a tensor [B, 9]");
      Tensor t = v.toTensor();
      if (t.dim() != 2 || t.size(0) != 1 || t.size(1) < 9)
        throw ModelError(files_[i] + ": forward returned shape " + c10::str(t.sizes()) +
                         ", expected [1, 9]");
      rows.push_back(t.to(torch::kFloat32));
    }
    out.timings.encoder_ms = ms_since(t0);
    out.members = to_predictions(torch::cat(rows, 0));
    out.timings.total_ms = ms_since(t0);
    return out;
  }

 private:
  int points_, channels_;
  torch::Device device_;
  std::vector<torch::jit::Module> modules_;
  std::vector<std::string> files_;
};

std::vector<long> seeds_from(long seed, int n) {
  std::vector<long> s;
  for (int i = 0; i < n; ++i) s.push_back(seed + i);
  return s;
}

}  // namespace

NetworkInput probe_input(const Architecture& arch) {
  // A sheet of 10 cm, its goal lifted in a bump of 2 cm and shifted 1 cm, grasped near one
  // edge (and the other, bimanual): a deformation of the size the networks are trained on.
  const int n = arch.points;
  NetworkInput in;
  in.current = Eigen::MatrixXf::Zero(arch.current_channels, n);
  in.goal = Eigen::MatrixXf::Zero(3, n);
  const double golden = 0.6180339887498949;
  for (int i = 0; i < n; ++i) {
    const double x = ((i + 0.5) / n - 0.5) * 0.1;
    const double y = (std::fmod(i * golden, 1.0) - 0.5) * 0.1;
    in.current(0, i) = static_cast<float>(x);
    in.current(1, i) = static_cast<float>(y);
    const double bump = 0.02 * std::exp(-(x * x + y * y) / (0.03 * 0.03));
    in.goal(0, i) = static_cast<float>(x + 0.01);
    in.goal(1, i) = static_cast<float>(y);
    in.goal(2, i) = static_cast<float>(bump);
    if (std::hypot(x - 0.04, y) < 0.015) in.current(3, i) = 1.0F;
    if (arch.current_channels > 4 && std::hypot(x + 0.04, y) < 0.015) in.current(4, i) = 1.0F;
  }
  return in;
}

double probe_min_pairwise_mm(Policy& policy, const Architecture& arch) {
  const PolicyOutput out = policy.predict(probe_input(arch));
  double least = std::numeric_limits<double>::infinity();
  const auto& m = out.members;
  for (std::size_t i = 0; i < m.size(); ++i)
    for (std::size_t j = i + 1; j < m.size(); ++j)
      least = std::min(least, (m[i].translation_mm - m[j].translation_mm).norm());
  return least;
}

std::unique_ptr<Policy> load_ensemble(const std::string& dir, const EnsembleOptions& o) {
  Manifest manifest;
  const auto members = load_members(dir, manifest);
  auto policy = std::make_unique<NativePolicy>(stack_loaded(members, manifest.architecture), o,
                                               manifest.identity);
  policy->set_identity(manifest.identity);
  if (members.size() > 1) {
    const double stated = std::max(manifest.probe_min_pairwise_mm, kProbeFloorMm);
    const double least = probe_min_pairwise_mm(*policy, manifest.architecture);
    if (!(least >= stated)) {
      std::ostringstream m;
      m << dir << "/manifest.yaml: two members disagree by only " << least
        << " mm on the probe input, below the least the ensemble must show (" << stated
        << " mm, probe_min_pairwise_mm): its spread cannot warn of anything";
      throw ModelError(m.str());
    }
  }
  return policy;
}

std::unique_ptr<Policy> load_mc_dropout(const std::string& dir_or_file, double rate, int samples,
                                        long seed, const EnsembleOptions& o_in) {
  if (!(rate >= 0.0 && rate < 1.0)) throw ModelError("MC dropout rate must be in [0, 1)");
  if (samples < 1) throw ModelError("MC dropout needs at least one sample");
  // Without dropout every sample is the same network: a spread of zero, a detector off.
  if (samples > 1 && rate == 0.0)
    throw ModelError(dir_or_file + ": MC dropout at rate 0 gives " + std::to_string(samples) +
                     " identical samples (policy.mc_dropout_rate must be above 0)");
  EnsembleOptions o = o_in;
  o.seed = seed;
  std::vector<LoadedMember> members;
  Architecture arch;
  std::error_code ec;
  if (fs::is_directory(dir_or_file, ec)) {
    Manifest manifest;
    members = load_members(dir_or_file, manifest);
    members.resize(1);
    arch = manifest.architecture;
  } else {
    LoadedMember m;
    read_member_file(dir_or_file, m.meta, m.tensors);
    arch = m.meta.architecture;
    members.push_back(std::move(m));
  }
  return std::make_unique<NativePolicy>(stack_loaded(members, arch), o, dir_or_file, samples, rate);
}

std::unique_ptr<Policy> random_ensemble(const Architecture& arch, int members, long seed,
                                        const EnsembleOptions& o) {
  arch.validate();
  return std::make_unique<NativePolicy>(
      detail::init_params(arch, seeds_from(seed, members), torch::kCPU), o,
      "random initialisation");
}

std::unique_ptr<Policy> random_mc_dropout(const Architecture& arch, double rate, int samples,
                                          long seed, const EnsembleOptions& o_in) {
  EnsembleOptions o = o_in;
  o.seed = seed;
  return std::make_unique<NativePolicy>(detail::init_params(arch, {seed}, torch::kCPU), o,
                                        "random initialisation", samples, rate);
}

void write_random_ensemble(const std::string& dir, const Architecture& arch, int members,
                           long seed) {
  fs::create_directories(dir);
  const auto params = detail::init_params(arch, seeds_from(seed, members), torch::kCPU);
  Manifest man;
  man.architecture = arch;
  man.data_identity = "none (random initialisation)";
  man.created = utc_now_iso8601();
  for (int i = 0; i < members; ++i) {
    ModelMetadata meta;
    meta.architecture = arch;
    meta.seed = seed + i;
    meta.member_index = i;
    meta.data_identity = man.data_identity;
    meta.created = man.created;
    meta.source = "random initialisation";
    const std::string file = "member-" + std::to_string(i) + ".tgm";
    const std::string path = (fs::path(dir) / file).string();
    write_member_file(path, meta, detail::unstack_params(params, i));
    man.members.push_back({file, meta.seed, member_file_crc32(path), -1, -1,
                           static_cast<std::uint64_t>(fs::file_size(path))});
  }
  write_manifest(dir, man);
}

std::unique_ptr<Policy> load_torchscript(const std::vector<std::string>& files, int points,
                                         int channels, const EnsembleOptions& o) {
  return std::make_unique<ScriptedPolicy>(files, points, channels, o);
}

TensorMap read_reference_state_dict(const std::string& pth, const Architecture& arch) {
  const TensorMap loaded = detail::read_state_dict_file(pth);
  TensorMap out;
  for (const auto& spec : parameter_specs(arch)) {
    auto it = loaded.find(spec.name);
    if (it == loaded.end()) throw ModelError(pth + ": missing tensor '" + spec.name + "'");
    if (it->second.shape != spec.shape) {
      std::ostringstream s;
      s << pth << ": tensor '" << spec.name << "' has shape (";
      for (long d : it->second.shape) s << d << ",";
      s << ") but architecture " << arch.name << " needs (";
      for (long d : spec.shape) s << d << ",";
      s << ")";
      throw ModelError(s.str());
    }
    out[spec.name] = it->second;
  }
  for (const auto& [name, t] : loaded)
    if (!out.count(name))
      throw ModelError(pth + ": unexpected tensor '" + name + "' for architecture " + arch.name);
  return out;
}

void import_reference_state_dict(const std::string& pth, const std::string& out_file,
                                 ModelMetadata meta) {
  const TensorMap t = read_reference_state_dict(pth, meta.architecture);
  if (meta.created.empty()) meta.created = utc_now_iso8601();
  meta.source = "state-dict import: " + pth;
  write_member_file(out_file, meta, t);
}

}  // namespace tissueguard::policy
