#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>

#include "fused.h"
#include "fused_backward.h"
#include "parallel_tasks.h"
#include "tissueguard/core/error.h"
#include "tissueguard/policy/torch_network.h"

namespace tissueguard::policy::detail {

using torch::Tensor;

const Tensor& StackedParams::at(const std::string& name) const {
  auto it = p.find(name);
  if (it == p.end()) throw ModelError("internal: no parameter '" + name + "'");
  return it->second;
}

std::vector<Tensor> StackedParams::list() const {
  std::vector<Tensor> out;
  for (const auto& kv : p) out.push_back(kv.second);
  return out;
}

StackedParams StackedParams::member(int i) const {
  StackedParams s;
  s.arch = arch;
  s.members = 1;
  for (const auto& [name, t] : p) s.p[name] = t.narrow(0, i, 1);
  return s;
}

StackedParams init_params(const Architecture& arch, const std::vector<long>& seeds,
                          const torch::Device& device) {
  StackedParams s;
  s.arch = arch;
  s.members = static_cast<int>(seeds.size());
  const auto specs = parameter_specs(arch);
  std::map<std::string, std::vector<Tensor>> parts;
  for (long seed : seeds) {
    auto gen = at::detail::createCPUGenerator(static_cast<std::uint64_t>(seed));
    for (const auto& spec : specs) {
      Tensor t;
      using K = ParameterSpec::Kind;
      if (spec.kind == K::kWeight) {
        // Xavier normal: std = sqrt(2 / (fan_in + fan_out)), 1x1 kernels have no receptive field.
        const double fan_out = static_cast<double>(spec.shape[0]);
        const double fan_in = static_cast<double>(spec.shape[1]);
        t = at::normal(0.0, std::sqrt(2.0 / (fan_in + fan_out)), spec.shape, gen);
      } else if (spec.kind == K::kNormWeight) {
        t = torch::ones(spec.shape);
      } else {
        t = torch::zeros(spec.shape);
      }
      parts[spec.name].push_back(t);
    }
  }
  for (auto& [name, v] : parts) s.p[name] = torch::stack(v).to(device);
  return s;
}

StackedParams stack_params(const Architecture& arch, const std::vector<const TensorMap*>& members,
                           const torch::Device& device) {
  StackedParams s;
  s.arch = arch;
  s.members = static_cast<int>(members.size());
  for (const auto& spec : parameter_specs(arch)) {
    std::vector<Tensor> v;
    for (const TensorMap* m : members) {
      const StoredTensor& st = m->at(spec.name);
      v.push_back(torch::from_blob(const_cast<float*>(st.data.data()), spec.shape, torch::kFloat32)
                      .clone());
    }
    s.p[spec.name] = torch::stack(v).to(device);
  }
  return s;
}

TensorMap unstack_params(const StackedParams& p, int i) {
  TensorMap out;
  for (const auto& [name, t] : p.p) {
    Tensor m = t[i].detach().to(torch::kCPU).contiguous();
    StoredTensor st;
    st.shape.assign(m.sizes().begin(), m.sizes().end());
    st.data.assign(m.data_ptr<float>(), m.data_ptr<float>() + m.numel());
    out[name] = std::move(st);
  }
  return out;
}

struct FusedInference::Impl {
  int members{0};
  FusedEncoders encoders;
  FusedHead head;
  std::vector<float> encodings, hidden;
  Impl(const Architecture& a, const std::vector<TensorMap>& m)
      : members(static_cast<int>(m.size())), encoders(a, m), head(a, m) {}
};

bool FusedInference::supports(const StackedParams& p) {
  for (const auto& kv : p.p)
    if (!kv.second.device().is_cpu() || kv.second.scalar_type() != torch::kFloat32) return false;
  return FusedEncoders::supports(p.arch);
}

FusedInference::FusedInference(const StackedParams& p) {
  if (!supports(p))
    throw ModelError("fused inference: " + p.arch.name +
                     " is not covered by the fused kernel (or not CPU float32)");
  std::vector<TensorMap> members;
  for (int i = 0; i < p.members; ++i) members.push_back(unstack_params(p, i));
  impl_ = std::make_unique<Impl>(p.arch, members);
}

FusedInference::~FusedInference() = default;

int FusedInference::outputs() const { return impl_->head.outputs(); }

void FusedInference::predict(const TowerGeometry& current, const TowerGeometry& goal,
                             const float* current_inputs, const float* goal_inputs, float* out) {
  Impl& f = *impl_;
  const int M = f.members, F2 = f.head.inputs(), H = f.head.hidden(), O = f.head.outputs();
  f.encodings.resize(static_cast<std::size_t>(M) * F2);
  f.hidden.resize(static_cast<std::size_t>(M) * H);
  const auto parallel = [](long n, const std::function<void(long, long)>& body) {
    at::parallel_for(0, n, 1, body);
  };
  f.encoders.encode(current, goal, current_inputs, goal_inputs, 0, M, f.encodings.data(), parallel);
  for (int m = 0; m < M; ++m) {
    float* h = f.hidden.data() + static_cast<std::size_t>(m) * H;
    f.head.hidden_layers(m, f.encodings.data() + static_cast<std::size_t>(m) * F2, h);
    f.head.output_layer(m, h, out + static_cast<std::size_t>(m) * O);
  }
}

Tensor channels_last(const float* data, int channels, int points) {
  return torch::from_blob(const_cast<float*>(data), {channels, points}, torch::kFloat32)
      .t()
      .contiguous();
}

BatchGeometry batch_geometry(const std::vector<const TowerGeometry*>& current,
                             const std::vector<const TowerGeometry*>& goal, int groups,
                             const torch::Device& device) {
  BatchGeometry g;
  g.groups = groups;
  g.batch = static_cast<int>(current.size()) / groups;
  const long G = groups, B = g.batch;
  auto tower = [&](const std::vector<const TowerGeometry*>& clouds,
                   std::vector<LevelTensors>& out) {
    const std::size_t levels = clouds.front()->levels.size();
    for (std::size_t l = 0; l < levels; ++l) {
      const LevelGeometry& first = clouds.front()->levels[l];
      LevelTensors t;
      t.centres = first.centres;
      t.neighbours = first.neighbours;
      t.inputs = first.inputs;
      const long sk = static_cast<long>(first.centres) * first.neighbours;
      t.index = torch::empty({G, B * sk}, torch::kInt64);
      t.offsets = torch::empty({G, B * sk, 3}, torch::kFloat32);
      t.density_scale = torch::empty({G, B * sk, 1}, torch::kFloat32);
      auto* idx = t.index.data_ptr<std::int64_t>();
      auto* off = t.offsets.data_ptr<float>();
      auto* ds = t.density_scale.data_ptr<float>();
      at::parallel_for(0, G * B, 1, [&](long begin, long end) {
        for (long gb = begin; gb < end; ++gb) {
          const long b = gb % B;
          const LevelGeometry& lg = clouds[static_cast<std::size_t>(gb)]->levels[l];
          for (long i = 0; i < sk; ++i)
            idx[gb * sk + i] = lg.group_idx[static_cast<std::size_t>(i)] + b * first.inputs;
          std::copy(lg.offsets.begin(), lg.offsets.end(), off + gb * sk * 3);
          std::copy(lg.density_scale.begin(), lg.density_scale.end(), ds + gb * sk);
        }
      });
      if (device != torch::kCPU) {
        t.index = t.index.to(device);
        t.offsets = t.offsets.to(device);
        t.density_scale = t.density_scale.to(device);
      }
      out.push_back(std::move(t));
    }
  };
  tower(current, g.current);
  tower(goal, g.goal);
  return g;
}

namespace {
std::atomic<bool> g_fused_training_kernels{true};
}  // namespace

void set_fused_training_kernels(bool fused) { g_fused_training_kernels = fused; }
bool fused_training_kernels() { return g_fused_training_kernels.load(); }

namespace {

// The PointConv aggregation out[n, c, w] = sum_k f[n, k, c] * wt[n, k, w] over many tiny
// matrices (n = members x clouds x centres). LibTorch 1.13's CPU bmm without MKL loops over
// the batch with a select() per matrix, which dominated training (profiled); the vector
// loops of fused.cpp run the whole batch at once, and give the gradients for training.
class Aggregate : public torch::autograd::Function<Aggregate> {
 public:
  static Tensor forward(torch::autograd::AutogradContext* ctx, const Tensor& f_in,
                        const Tensor& wt_in) {
    Tensor f = f_in.contiguous(), wt = wt_in.contiguous();
    ctx->save_for_backward({f, wt});
    const long N = f.size(0), K = f.size(1), C = f.size(2), W = wt.size(2);
    Tensor out = torch::empty({N, C, W}, f.options());
    const float* pf = f.data_ptr<float>();
    const float* pw = wt.data_ptr<float>();
    float* po = out.data_ptr<float>();
    at::parallel_for(0, N, 16, [&](long b, long e) {
      aggregate_forward(pf, pw, po, b, e, static_cast<int>(K), static_cast<int>(C),
                        static_cast<int>(W));
    });
    return out;
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const Tensor& f = saved[0];
    const Tensor& wt = saved[1];
    Tensor g = grads[0].contiguous();
    const long N = f.size(0), K = f.size(1), C = f.size(2), W = wt.size(2);
    Tensor gf = torch::empty_like(f), gw = torch::empty_like(wt);
    const float *pf = f.data_ptr<float>(), *pw = wt.data_ptr<float>(), *pg = g.data_ptr<float>();
    float *pgf = gf.data_ptr<float>(), *pgw = gw.data_ptr<float>();
    at::parallel_for(0, N, 16, [&](long b, long e) {
      aggregate_backward(pf, pw, pg, pgf, pgw, b, e, static_cast<int>(K), static_cast<int>(C),
                         static_cast<int>(W));
    });
    return {gf, gw};
  }
};

}  // namespace

Tensor aggregate(const Tensor& f, const Tensor& wt) {
  if (f.device().is_cpu() && f.scalar_type() == torch::kFloat32 && g_fused_training_kernels.load())
    return Aggregate::apply(f, wt);
  return torch::bmm(f.transpose(1, 2), wt);
}

namespace {

// GroupNorm(1, C) per (member, cloud) over everything it holds, then the per-channel affine
// of each member, then ReLU. x: [M, B, L, C]. Composed of LibTorch operators, this chain and
// its backward were most of a training step (about ten element-wise passes over the largest
// tensors, profiled); on CPU float32 it runs as fused.cpp's two-pass kernels.
class NormRelu : public torch::autograd::Function<NormRelu> {
 public:
  // Items per thread: the head's rows (one GroupNorm of a hundred values each) run on one
  // thread, as a parallel region costs more than they do.
  static long grain(long values_per_item) { return std::max(1L, 8192 / values_per_item); }
  static Tensor forward(torch::autograd::AutogradContext* ctx, const Tensor& x_in,
                        const Tensor& gamma_in, const Tensor& beta_in, bool relu) {
    Tensor x = x_in.contiguous(), gamma = gamma_in.contiguous(), beta = beta_in.contiguous();
    const long M = x.size(0), B = x.size(1), L = x.size(2), C = x.size(3);
    Tensor y = torch::empty_like(x);
    Tensor mean = torch::empty({M * B}, x.options()), rstd = torch::empty({M * B}, x.options());
    const float *px = x.data_ptr<float>(), *pg = gamma.data_ptr<float>(),
                *pb = beta.data_ptr<float>();
    float *py = y.data_ptr<float>(), *pm = mean.data_ptr<float>(), *pr = rstd.data_ptr<float>();
    at::parallel_for(0, M * B, grain(L * C), [&](long b, long e) {
      norm_relu_forward(px, pg, pb, py, pm, pr, b, e, L, static_cast<int>(C), B, relu);
    });
    ctx->save_for_backward({x, gamma, beta, mean, rstd});
    ctx->saved_data["relu"] = relu;
    return y;
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const Tensor &x = saved[0], &gamma = saved[1], &beta = saved[2], &mean = saved[3],
                 &rstd = saved[4];
    const bool relu = ctx->saved_data["relu"].toBool();
    Tensor go = grads[0].contiguous();
    const long M = x.size(0), B = x.size(1), L = x.size(2), C = x.size(3);
    Tensor gx = torch::empty_like(x);
    Tensor dg = torch::empty({M * B, C}, x.options()), db = torch::empty({M * B, C}, x.options());
    const float *px = x.data_ptr<float>(), *pgo = go.data_ptr<float>(),
                *pg = gamma.data_ptr<float>(), *pb = beta.data_ptr<float>(),
                *pm = mean.data_ptr<float>(), *pr = rstd.data_ptr<float>();
    float *pgx = gx.data_ptr<float>(), *pdg = dg.data_ptr<float>(), *pdb = db.data_ptr<float>();
    at::parallel_for(0, M * B, grain(L * C), [&](long b, long e) {
      norm_relu_backward(px, pgo, pg, pb, pm, pr, pgx, pdg, pdb, b, e, L, static_cast<int>(C), B,
                         relu);
    });
    return {gx, dg.view({M, B, C}).sum(1), db.view({M, B, C}).sum(1), Tensor()};
  }
};

}  // namespace

Tensor group_norm_relu(const Tensor& x, const Tensor& gamma, const Tensor& beta, bool relu) {
  const long M = x.size(0), C = x.size(3);
  // Inference keeps LibTorch's operators: they are the reference the fused inference
  // kernel is tested against.
  if (x.device().is_cpu() && x.scalar_type() == torch::kFloat32 && x.requires_grad() &&
      g_fused_training_kernels.load())
    return NormRelu::apply(x, gamma.reshape({M, C}), beta.reshape({M, C}), relu);
  auto vm = torch::var_mean(x, {2, 3}, /*unbiased=*/false, /*keepdim=*/true);
  Tensor rstd = (std::get<0>(vm) + 1e-5).rsqrt();
  Tensor scale = rstd * gamma.view({M, 1, 1, C});
  Tensor shift = beta.view({M, 1, 1, C}) - std::get<1>(vm) * scale;
  Tensor y = torch::addcmul(shift, x, scale);
  if (!relu) return y;
  return y.requires_grad() ? torch::relu(y) : y.relu_();
}

namespace {

// One set-abstraction level ([M, B*S, C]: up to the linear layer after the aggregation, its
// GroupNorm and ReLU) as fused_backward.h's loops, one task per (member, cloud) up to the
// aggregation: the LibTorch chain it replaces (a gather, a dozen small batched products, seven
// GroupNorm-ReLUs and their backward) wrote and re-read tensors of [M, B*S*K, C] and cost more in
// dispatch than in arithmetic on `lite`'s sizes (profiled, docs/training.md). params: the first
// convolution (weight, bias, GroupNorm weight and bias), then DensityNet's layers, then
// WeightNet's, then the linear layer and its GroupNorm, four tensors each.
class FusedLevel : public torch::autograd::Function<FusedLevel> {
 public:
  static Tensor forward(torch::autograd::AutogradContext* ctx, const Tensor& x_in,
                        const Tensor& index, const Tensor& offsets, const Tensor& density,
                        at::TensorList params_in, std::int64_t members, std::int64_t density_layers,
                        std::int64_t S, std::int64_t K, std::int64_t N) {
    Tensor x = x_in.contiguous();
    std::vector<Tensor> params;
    for (const Tensor& t : params_in) params.push_back(t.contiguous());
    const long M = members, B = x.size(1) / N, C = params[0].size(1);
    const long CW = C * weight_channels(params);
    Tensor agg = torch::empty({M, B * S, CW}, x.options());
    Tensor pp = torch::empty({M, B * N, C}, x.options());
    float* pa = agg.data_ptr<float>();
    float* pp_data = pp.data_ptr<float>();
    // Per piece of a few clouds of a member (for_each_piece): each cloud's level up to the
    // aggregation, then the linear layer over the piece's rows (one product) and its
    // GroupNorm-ReLU per cloud, in one parallel region (the rows still in cache, no barrier
    // between the two).
    Tensor lin = torch::empty({M, B * S, C}, x.options()), y = torch::empty_like(lin);
    Tensor mean = torch::empty({M * B}, x.options()), rstd = torch::empty({M * B}, x.options());
    const long saved_size = fused_level_saved_size(static_cast<int>(N));
    Tensor level_saved = torch::empty({M * B, saved_size}, x.options().dtype(torch::kFloat64));
    double* pst = level_saved.data_ptr<double>();
    const Linear L(params);
    float *pl = lin.data_ptr<float>(), *py = y.data_ptr<float>();
    float *pm = mean.data_ptr<float>(), *pr = rstd.data_ptr<float>();
    // Each member's linear weight transposed once, where its rows are many.
    std::vector<float> wt;
    if (B * S >= kTransposedWeightRows) {
      wt.resize(static_cast<std::size_t>(M * CW * C));
      for (long m = 0; m < M; ++m)
        transpose_weight(L.w + m * C * CW, static_cast<int>(C), static_cast<int>(CW),
                         wt.data() + m * CW * C);
    }
    auto linear_piece = [&](long m, long g0, long g1) {
      linear_forward(pa + g0 * S * CW, (g1 - g0) * S, static_cast<int>(CW), static_cast<int>(C),
                     L.w + m * C * CW, wt.empty() ? nullptr : wt.data() + m * CW * C, L.b + m * C,
                     pl + g0 * S * C);
      norm_relu_forward(pl, L.gamma, L.beta, py, pm, pr, g0, g1, S, static_cast<int>(C), B, true);
    };
    for_each_piece(M, B, S, [&](long m, long g0, long g1) {
      for (long task = g0; task < g1; ++task) {
        const FusedLevelTask t = level_task(x, index, offsets, density, params, density_layers, m,
                                            task - m * B, S, K, N);
        fused_level_forward(t, pa + task * S * CW, pp_data + task * N * C, pst + saved_size * task);
      }
      linear_piece(m, g0, g1);
    });
    std::vector<Tensor> saved = {x, index, offsets, density, pp, agg, lin, mean, rstd, level_saved};
    saved.insert(saved.end(), params.begin(), params.end());
    ctx->save_for_backward(saved);
    ctx->saved_data["members"] = members;
    ctx->saved_data["density_layers"] = density_layers;
    ctx->saved_data["S"] = S;
    ctx->saved_data["K"] = K;
    ctx->saved_data["N"] = N;
    ctx->saved_data["x_grad"] = x_in.requires_grad();
    return y;
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const Tensor &x = saved[0], &index = saved[1], &offsets = saved[2], &density = saved[3],
                 &pp = saved[4], &agg = saved[5], &lin = saved[6], &mean = saved[7],
                 &rstd = saved[8], &level_saved = saved[9];
    const std::vector<Tensor> params(saved.begin() + 10, saved.end());
    const long M = ctx->saved_data["members"].toInt();
    const long density_layers = ctx->saved_data["density_layers"].toInt();
    const long S = ctx->saved_data["S"].toInt(), K = ctx->saved_data["K"].toInt(),
               N = ctx->saved_data["N"].toInt();
    const bool x_grad = ctx->saved_data["x_grad"].toBool();
    const long B = x.size(1) / N, C = params[0].size(1), CW = C * weight_channels(params);
    const Linear L(params);
    // Back through the GroupNorm-ReLU and the linear layer to the aggregation's gradient.
    Tensor gy = grads[0].contiguous();
    Tensor glin = torch::empty({M, B * S, C}, x.options());
    Tensor gagg = torch::empty({M, B * S, CW}, x.options());
    Tensor dgamma = torch::empty({M * B, C}, x.options()), dbeta = torch::empty_like(dgamma);
    const float *pl = lin.data_ptr<float>(), *pgy = gy.data_ptr<float>(),
                *pm = mean.data_ptr<float>(), *pr = rstd.data_ptr<float>(),
                *pa = agg.data_ptr<float>();
    float *pgl = glin.data_ptr<float>(), *pga = gagg.data_ptr<float>();
    float *pdg = dgamma.data_ptr<float>(), *pdb = dbeta.data_ptr<float>();
    // Each task's share of every level parameter's gradient, in one buffer [M * B][total]
    // (parameter i at offset[i]), summed over the clouds below.
    const std::size_t level_params = params.size() - 4;
    std::vector<long> share_size, offset;
    long total = 0;
    for (std::size_t i = 0; i < level_params; ++i) {
      share_size.push_back(params[i].numel() / M);
      offset.push_back(total);
      total += share_size.back();
    }
    Tensor shares = torch::empty({M * B, total}, x.options());
    float* psh = shares.data_ptr<float>();
    Tensor gx = x_grad ? torch::empty({M, B * N, x.size(2)}, x.options()) : Tensor();
    const float* ppp = pp.data_ptr<float>();
    // Per piece, as the forward: the aggregation's gradient over the piece's rows, then each
    // of its clouds back through the level, in one parallel region.
    for_each_piece(M, B, S, [&](long m, long g0, long g1) {
      norm_relu_backward(pl, pgy, L.gamma, L.beta, pm, pr, pgl, pdg, pdb, g0, g1, S,
                         static_cast<int>(C), B, true);
      linear_input_grad(pgl + g0 * S * C, (g1 - g0) * S, static_cast<int>(CW), static_cast<int>(C),
                        L.w + m * C * CW, pga + g0 * S * CW);
      for (long task = g0; task < g1; ++task) {
        const FusedLevelTask t = level_task(x, index, offsets, density, params, density_layers, m,
                                            task - m * B, S, K, N);
        auto share = [&](std::size_t i) { return psh + task * total + offset[i]; };
        FusedLevelGrads lg;
        lg.w0 = share(0);
        lg.b0 = share(1);
        lg.gamma0 = share(2);
        lg.beta0 = share(3);
        for (std::size_t i = 4; i < level_params; ++i)
          (i < 4 + 4 * static_cast<std::size_t>(density_layers) ? lg.densitynet : lg.weightnet)
              .push_back(share(i));
        lg.x = x_grad ? gx.data_ptr<float>() + task * N * x.size(2) : nullptr;
        fused_level_backward(t, pga + task * S * CW, ppp + task * N * C,
                             level_saved.data_ptr<double>() + level_saved.size(1) * task, lg);
      }
    });
    // The parameters' gradients in one buffer, each [M, ...] contiguous: the level's (the
    // tasks' shares summed over the clouds), then the linear layer's weight, bias and its
    // GroupNorm's two. One parallel region: piece (m, k) takes block k of the linear weight's
    // inputs (one product over the member's rows; blocks so that both threads have work
    // whatever the members) and every blocks-th of the member's sums. The outputs are views
    // of the buffer (a LibTorch sum and view per tensor cost more than the sums, about 30 a
    // level).
    const long lin_w = M * total, lin_b = lin_w + M * C * CW, lin_g = lin_b + M * C,
               lin_be = lin_g + M * C;
    Tensor summed = torch::empty({lin_be + M * C}, x.options());
    float* psum = summed.data_ptr<float>();
    const long blocks =
        std::clamp<long>((4L * at::get_num_threads() + M - 1) / M, 1, std::max<long>(1, CW / 64));
    auto sum_clouds = [&](const float* src, long stride, long n, float* dst) {
      std::copy(src, src + n, dst);
      for (long b = 1; b < B; ++b)
        for (long e = 0; e < n; ++e) dst[e] += src[b * stride + e];
    };
    parallel_tasks(M * blocks, [&](long piece) {
      const long m = piece / blocks, k = piece % blocks;
      linear_weight_grad(pgl + m * B * S * C, pa + m * B * S * CW, B * S, static_cast<int>(CW),
                         static_cast<int>(C), static_cast<int>(CW * k / blocks),
                         static_cast<int>(CW * (k + 1) / blocks), psum + lin_w + m * C * CW,
                         k == 0 ? psum + lin_b + m * C : nullptr);
      for (std::size_t i = static_cast<std::size_t>(k); i < level_params;
           i += static_cast<std::size_t>(blocks))
        sum_clouds(psh + m * B * total + offset[i], total, share_size[i],
                   psum + M * offset[i] + m * share_size[i]);
      if (k == blocks - 1) {
        sum_clouds(pdg + m * B * C, C, C, psum + lin_g + m * C);
        sum_clouds(pdb + m * B * C, C, C, psum + lin_be + m * C);
      }
    });
    torch::autograd::tensor_list out;
    // x shared by the members (one group): their gradients add up.
    out.push_back(!x_grad ? Tensor() : x.size(0) == M ? gx : gx.sum(0, true));
    out.insert(out.end(), {Tensor(), Tensor(), Tensor()});
    auto view = [&](const Tensor& param, long at) {
      return summed.as_strided(param.sizes(), param.strides(), at);
    };
    for (std::size_t i = 0; i < level_params; ++i) out.push_back(view(params[i], M * offset[i]));
    out.push_back(view(params[level_params], lin_w));
    out.push_back(view(params[level_params + 1], lin_b));
    out.push_back(view(params[level_params + 2], lin_g));
    out.push_back(view(params[level_params + 3], lin_be));
    out.insert(out.end(), {Tensor(), Tensor(), Tensor(), Tensor(), Tensor()});
    return out;
  }

 private:
  // The linear layer after the aggregation and its GroupNorm: the last four parameters.
  struct Linear {
    const float *w, *b, *gamma, *beta;
    explicit Linear(const std::vector<Tensor>& p)
        : w(p[p.size() - 4].data_ptr<float>()),
          b(p[p.size() - 3].data_ptr<float>()),
          gamma(p[p.size() - 2].data_ptr<float>()),
          beta(p[p.size() - 1].data_ptr<float>()) {}
  };

  // W: the outputs of WeightNet's last layer, whose four tensors come before the linear's.
  static long weight_channels(const std::vector<Tensor>& params) {
    return params[params.size() - 8].size(1);
  }

  // Clouds per product of the linear layer: at least 64 rows where the clouds have fewer
  // centres (one row each at the last level), so that its weight is read once per member there.
  static long clouds_per_piece(long B, long S) { return std::clamp<long>((64 + S - 1) / S, 1, B); }

  // fn(m, g0, g1) for every piece of clouds [g0, g1) of member m (clouds_per_piece at a time,
  // never across members), in parallel, the pieces handed out one at a time (parallel_tasks).
  template <class Fn>
  static void for_each_piece(long M, long B, long S, const Fn& fn) {
    const long per = clouds_per_piece(B, S), pieces = (B + per - 1) / per;
    parallel_tasks(M * pieces, [&](long piece) {
      const long m = piece / pieces, g0 = m * B + piece % pieces * per;
      fn(m, g0, std::min(m * B + B, g0 + per));
    });
  }

  // Pointers of task (member m, cloud b). x, index, offsets and density hold one group
  // (shared by the members) or one per member.
  static FusedLevelTask level_task(const Tensor& x, const Tensor& index, const Tensor& offsets,
                                   const Tensor& density, const std::vector<Tensor>& params,
                                   long density_layers, long m, long b, long S, long K, long N) {
    FusedLevelTask t;
    const long xg = x.size(0) == 1 ? 0 : m, gg = index.size(0) == 1 ? 0 : m;
    const long sk = S * K;
    t.N = static_cast<int>(N);
    t.S = static_cast<int>(S);
    t.K = static_cast<int>(K);
    t.cin = static_cast<int>(x.size(2));
    t.C = static_cast<int>(params[0].size(1));
    t.W = static_cast<int>(weight_channels(params));
    t.x = x.data_ptr<float>() + (xg * x.size(1) + b * N) * t.cin;
    t.index = index.data_ptr<std::int64_t>() + gg * index.size(1) + b * sk;
    t.index_base = b * N;
    t.offsets = offsets.data_ptr<float>() + (gg * offsets.size(1) + b * sk) * 3;
    t.density_scale = density.data_ptr<float>() + gg * density.size(1) + b * sk;
    auto member = [&](std::size_t i) {
      return params[i].data_ptr<float>() + m * (params[i].numel() / params[i].size(0));
    };
    t.w0 = member(0);
    t.b0 = member(1);
    t.gamma0 = member(2);
    t.beta0 = member(3);
    for (std::size_t i = 4; i + 4 < params.size(); i += 4) {
      FusedStackLayer L;
      L.out = static_cast<int>(params[i].size(1));
      L.in = static_cast<int>(params[i].size(2));
      L.weight = member(i);
      L.bias = member(i + 1);
      L.gamma = member(i + 2);
      L.beta = member(i + 3);
      (i < 4 + 4 * static_cast<std::size_t>(density_layers) ? t.densitynet : t.weightnet)
          .push_back(L);
    }
    return t;
  }
};

// Whether the level runs as FusedLevel: training on CPU float32 with one convolution per
// level and WeightNet/DensityNet layers the loops take (at most 64 channels).
bool fused_level_applies(const StackedParams& p, const std::string& pre,
                         const SetAbstractionSpec& spec, const Tensor& x) {
  if (!g_fused_training_kernels.load() || spec.mlp.size() != 1 || !x.device().is_cpu() ||
      x.scalar_type() != torch::kFloat32 || !torch::GradMode::is_enabled() ||
      !p.at(pre + "linear.weight").requires_grad())
    return false;
  const Architecture& a = p.arch;
  for (int c : a.weightnet_hidden)
    if (c > 64) return false;
  for (int c : a.densitynet_hidden)
    if (c > 64) return false;
  return a.weight_channels <= 64;
}

Tensor fused_level(const StackedParams& p, const std::string& pre, const LevelTensors& g,
                   const Tensor& x) {
  const Architecture& a = p.arch;
  torch::autograd::variable_list params;
  auto add = [&](const std::string& name) { params.push_back(p.at(name)); };
  add(pre + "mlp_convs.0.weight");
  add(pre + "mlp_convs.0.bias");
  add(pre + "mlp_bns.0.weight");
  add(pre + "mlp_bns.0.bias");
  auto stack = [&](const std::string& prefix, std::size_t layers) {
    for (std::size_t i = 0; i < layers; ++i) {
      const std::string n = std::to_string(i);
      add(prefix + "mlp_convs." + n + ".weight");
      add(prefix + "mlp_convs." + n + ".bias");
      add(prefix + "mlp_bns." + n + ".weight");
      add(prefix + "mlp_bns." + n + ".bias");
    }
  };
  const std::size_t density_layers = a.densitynet_hidden.size() + 1;
  stack(pre + "densitynet.", density_layers);
  stack(pre + "weightnet.", a.weightnet_hidden.size() + 1);
  add(pre + "linear.weight");
  add(pre + "linear.bias");
  add(pre + "bn_linear.weight");
  add(pre + "bn_linear.bias");
  // The convolutions' weights [M, out, in, 1, 1] read as [M, out, in].
  for (auto& t : params)
    if (t.dim() > 3) t = t.flatten(2);
  return FusedLevel::apply(
      x, g.index, g.offsets, g.density_scale, at::TensorList(params),
      static_cast<std::int64_t>(p.members), static_cast<std::int64_t>(density_layers),
      static_cast<std::int64_t>(g.centres), static_cast<std::int64_t>(g.neighbours),
      static_cast<std::int64_t>(g.inputs));
}

}  // namespace

namespace {

// y = x W^T + b per member as one product each way (gemm.h), forward and backward: through
// LibTorch's operators the head's four layers cost a transposed view, a batched product and
// a flatten per layer, and their backward (gradients copied back through the transpose and
// the flatten) was a sixth of a `lite` step's backward (timed).
class MemberLinear : public torch::autograd::Function<MemberLinear> {
 public:
  static Tensor forward(torch::autograd::AutogradContext* ctx, const Tensor& x_in,
                        const Tensor& w_in, const Tensor& b_in) {
    const long M = w_in.size(0), out = w_in.size(1), in = x_in.size(2), R = x_in.size(1);
    Tensor x = x_in.contiguous(), w = w_in.reshape({M, out, in}).contiguous(),
           b = b_in.reshape({M, out}).contiguous();
    Tensor y = torch::empty({M, R, out}, x.options());
    const long xg = x.size(0) == 1 ? 0 : 1;
    std::vector<float> wt(R >= kTransposedWeightRows ? static_cast<std::size_t>(out * in) : 0);
    for (long m = 0; m < M; ++m) {
      const float* wm = w.data_ptr<float>() + m * out * in;
      if (!wt.empty()) transpose_weight(wm, static_cast<int>(out), static_cast<int>(in), wt.data());
      linear_forward(x.data_ptr<float>() + xg * m * R * in, R, static_cast<int>(in),
                     static_cast<int>(out), wm, wt.empty() ? nullptr : wt.data(),
                     b.data_ptr<float>() + m * out, y.data_ptr<float>() + m * R * out);
    }
    ctx->save_for_backward({x, w});
    ctx->saved_data["x_grad"] = x_in.requires_grad();
    ctx->saved_data["w_sizes"] = w_in.sizes();
    ctx->saved_data["b_sizes"] = b_in.sizes();
    return y;
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const Tensor &x = saved[0], &w = saved[1];
    const Tensor g = grads[0].contiguous();
    const long M = w.size(0), out = w.size(1), in = w.size(2), R = x.size(1);
    const long xg = x.size(0) == 1 ? 0 : 1;
    Tensor gw = torch::empty({M, out, in}, w.options()), gb = torch::empty({M, out}, w.options());
    Tensor gx;
    const bool x_grad = ctx->saved_data["x_grad"].toBool();
    if (x_grad) gx = torch::empty({M, R, in}, x.options());
    for (long m = 0; m < M; ++m) {
      const float* gm = g.data_ptr<float>() + m * R * out;
      linear_weight_grad(gm, x.data_ptr<float>() + xg * m * R * in, R, static_cast<int>(in),
                         static_cast<int>(out), 0, static_cast<int>(in),
                         gw.data_ptr<float>() + m * out * in, gb.data_ptr<float>() + m * out);
      if (x_grad)
        linear_input_grad(gm, R, static_cast<int>(in), static_cast<int>(out),
                          w.data_ptr<float>() + m * out * in, gx.data_ptr<float>() + m * R * in);
    }
    // x shared by the members (one group): their gradients add up.
    if (x_grad && x.size(0) != M) gx = gx.sum(0, true);
    return {gx, gw.view(ctx->saved_data["w_sizes"].toIntVector()),
            gb.view(ctx->saved_data["b_sizes"].toIntVector())};
  }
};

// y = x W^T + b for every member: x [M or 1, R, Cin], W [M, Cout, Cin, ...] -> [M, R, Cout].
Tensor linear(const Tensor& x, const Tensor& w, const Tensor& b) {
  const long M = w.size(0);
  if (g_fused_training_kernels.load() && torch::GradMode::is_enabled() && w.requires_grad() &&
      x.device().is_cpu() && x.scalar_type() == torch::kFloat32 &&
      w.scalar_type() == torch::kFloat32 && (x.size(0) == M || x.size(0) == 1))
    return MemberLinear::apply(x, w, b);
  Tensor wt = w.flatten(2).transpose(1, 2);  // [M, Cin, Cout]
  if (x.size(0) == M) return torch::baddbmm(b.unsqueeze(1), x, wt);
  return torch::matmul(x, wt) + b.unsqueeze(1);
}

// A reference conv stack (1x1 conv, GroupNorm(1), ReLU per layer) over x [1|M, B*L, Cin].
Tensor conv_stack(const StackedParams& p, const std::string& prefix, Tensor x, std::size_t layers,
                  long B) {
  for (std::size_t i = 0; i < layers; ++i) {
    const std::string c = prefix + "mlp_convs." + std::to_string(i) + ".";
    const std::string n = prefix + "mlp_bns." + std::to_string(i) + ".";
    Tensor y = linear(x, p.at(c + "weight"), p.at(c + "bias"));
    const long M = y.size(0), C = y.size(2);
    y = group_norm_relu(y.view({M, B, -1, C}), p.at(n + "weight"), p.at(n + "bias"));
    x = y.view({M, -1, C});
  }
  return x;
}

// One level up to the aggregation through LibTorch's operators: [M*B*S, C, W].
Tensor level_aggregate(const StackedParams& p, const std::string& pre,
                       const SetAbstractionSpec& spec, const LevelTensors& g, const Tensor& x,
                       long B) {
  const Architecture& a = p.arch;
  const long M = p.members, S = g.centres, K = g.neighbours;
  const long cin = x.size(2);
  // First 1x1 convolution over [offset, feature] of every grouped point. It is linear, so
  // the feature part is applied once per input point and then gathered (K times cheaper).
  Tensor w = p.at(pre + "mlp_convs.0.weight").flatten(2);  // [M, C0, 3 + cin]
  Tensor w_off = w.narrow(2, 0, 3).transpose(1, 2);        // [M, 3, C0]
  Tensor w_pts = w.narrow(2, 3, cin).transpose(1, 2);      // [M, cin, C0]
  // The bias rides along with the per-point part (gathering copies it unchanged).
  const Tensor bias0 = p.at(pre + "mlp_convs.0.bias").unsqueeze(1);
  Tensor per_point =
      x.size(0) == M ? torch::baddbmm(bias0, x, w_pts) : torch::matmul(x, w_pts) + bias0;
  const long c0 = w.size(1);
  // Member m gathers from its clouds (its own group, or the shared one): offset the indices
  // into the flat rows and gather along dim 0, LibTorch's fast index_select path.
  Tensor base = torch::arange(M, g.index.options()).mul_(per_point.size(1)).unsqueeze(1);
  Tensor grouped = per_point.reshape({M * per_point.size(1), c0})
                       .index_select(0, (g.index + base).flatten())
                       .view({M, -1, c0});  // [M, B*S*K, C0]
  grouped = torch::baddbmm(grouped, g.offsets.expand({M, -1, 3}), w_off);
  grouped = group_norm_relu(grouped.view({M, B, S * K, c0}), p.at(pre + "mlp_bns.0.weight"),
                            p.at(pre + "mlp_bns.0.bias"));
  Tensor f = grouped.view({M, B * S * K, c0});
  for (std::size_t i = 1; i < spec.mlp.size(); ++i) {
    const std::string c = pre + "mlp_convs." + std::to_string(i) + ".";
    const std::string n = pre + "mlp_bns." + std::to_string(i) + ".";
    Tensor y = linear(f, p.at(c + "weight"), p.at(c + "bias"));
    y = group_norm_relu(y.view({M, B, S * K, y.size(2)}), p.at(n + "weight"), p.at(n + "bias"));
    f = y.view({M, B * S * K, -1});
  }
  const long C = f.size(2);
  // Inverse-density scale through DensityNet, weights from the local offsets (WeightNet).
  Tensor density =
      conv_stack(p, pre + "densitynet.", g.density_scale, a.densitynet_hidden.size() + 1, B);
  // The density scales each grouped point's features; the aggregation is linear in both
  // factors, so it scales the point's W weights instead of its C features (C / W times fewer
  // products, forward and backward).
  Tensor weights = conv_stack(p, pre + "weightnet.", g.offsets, a.weightnet_hidden.size() + 1, B);
  weights = weights * density;  // [M, B*S*K, W] * [M, B*S*K, 1]
  const long W = weights.size(2);
  // Per centre: features^T [C, K] x weights [K, W] -> [C, W], flattened c-major as the
  // reference's view(B, npoint, -1).
  Tensor agg = aggregate(f.view({M * B * S, K, C}), weights.view({M * B * S, K, W}));
  return agg;
}

// One PointConvDensitySetAbstraction layer. x: [1|M, B*N, Cin] channels-last features of the
// layer's input points; returns [M, B*S, Cout].
Tensor set_abstraction(const StackedParams& p, const std::string& pre,
                       const SetAbstractionSpec& spec, const LevelTensors& g, const Tensor& x,
                       long B) {
  const long M = p.members, S = g.centres;
  if (fused_level_applies(p, pre, spec, x)) return fused_level(p, pre, g, x);
  Tensor agg = level_aggregate(p, pre, spec, g, x, B);
  const long C = agg.size(1);
  agg = agg.view({M, B * S, -1});
  Tensor y = linear(agg, p.at(pre + "linear.weight"), p.at(pre + "linear.bias"));
  y = group_norm_relu(y.view({M, B, S, C}), p.at(pre + "bn_linear.weight"),
                      p.at(pre + "bn_linear.bias"));
  return y.view({M, B * S, C});
}

Tensor tower(const StackedParams& p, const std::string& suffix, const std::vector<LevelTensors>& g,
             Tensor x, long B, std::vector<double>* level_ms) {
  for (std::size_t l = 0; l < p.arch.levels.size(); ++l) {
    const auto t0 = std::chrono::steady_clock::now();
    x = set_abstraction(p, "sa" + std::to_string(l + 1) + suffix + ".", p.arch.levels[l], g[l], x,
                        B);
    if (level_ms) {
      level_ms->resize(p.arch.levels.size(), 0.0);
      (*level_ms)[l] +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    }
  }
  return x.view({p.members, B, -1});  // group-all: one centre per cloud
}

}  // namespace

Tensor encode(const StackedParams& p, const BatchGeometry& g, const Tensor& current,
              const Tensor& goal, std::vector<double>* level_ms) {
  const long B = g.batch;
  Tensor xc = tower(p, "", g.current, current, B, level_ms);
  Tensor xg = tower(p, "_g", g.goal, goal, B, level_ms);
  return torch::cat({xc, xg}, 2);
}

Tensor head_hidden(const StackedParams& p, const Tensor& x_in) {
  Tensor x = x_in;
  const char* fc[] = {"fc1", "fc3", "fc4"};
  const char* bn[] = {"bn1", "bn3", "bn4"};
  for (int i = 0; i < 3; ++i) {
    Tensor y = linear(x, p.at(std::string(fc[i]) + ".weight"), p.at(std::string(fc[i]) + ".bias"));
    const long M = y.size(0), B = y.size(1), C = y.size(2);
    y = group_norm_relu(y.view({M, B, 1, C}), p.at(std::string(bn[i]) + ".weight"),
                        p.at(std::string(bn[i]) + ".bias"));
    x = y.view({M, B, C});
  }
  return x;
}

Tensor head_output(const StackedParams& p, const Tensor& h) {
  return linear(h, p.at("fc5.weight"), p.at("fc5.bias"));
}

void adam_step(torch::optim::Adam& opt) {
  // The same arithmetic as torch::optim::Adam::step (LibTorch 1.13), element by element.
  auto plain = [&] {
    for (const auto& group : opt.param_groups()) {
      const auto& o = static_cast<const torch::optim::AdamOptions&>(group.options());
      if (o.weight_decay() != 0 || o.amsgrad()) return false;
      for (const Tensor& p : group.params())
        if (p.grad().defined() && (!p.device().is_cpu() || p.scalar_type() != torch::kFloat32 ||
                                   !p.is_contiguous() || !p.grad().is_contiguous()))
          return false;
    }
    return true;
  };
  if (!plain()) {
    opt.step();
    return;
  }
  torch::NoGradGuard no_grad;
  // Each tensor's coefficients first (its state's step), then every tensor's elements in one
  // parallel region, in pieces: most of a member's 206 tensors are too small for a region of
  // their own, and one by one they ran on one thread.
  struct Update {
    float *w, *m, *v;
    const float* g;
    Tensor grad;  // keeps g alive until its update has run
    float b1, b2, a1, a2, sqrt_bc2, eps, step_size;
  };
  std::vector<Update> updates;
  auto& states = opt.state();
  for (auto& group : opt.param_groups()) {
    const auto& o = static_cast<const torch::optim::AdamOptions&>(group.options());
    const double beta1 = std::get<0>(o.betas()), beta2 = std::get<1>(o.betas());
    for (Tensor& p : group.params()) {
      if (!p.grad().defined()) continue;
      const std::string key = c10::guts::to_string(p.unsafeGetTensorImpl());
      auto it = states.find(key);
      if (it == states.end()) {
        auto fresh = std::make_unique<torch::optim::AdamParamState>();
        fresh->step(0);
        fresh->exp_avg(torch::zeros_like(p, at::MemoryFormat::Preserve));
        fresh->exp_avg_sq(torch::zeros_like(p, at::MemoryFormat::Preserve));
        it = states.emplace(key, std::move(fresh)).first;
      }
      auto& st = static_cast<torch::optim::AdamParamState&>(*it->second);
      st.step(st.step() + 1);
      const double bc1 = 1 - std::pow(beta1, static_cast<double>(st.step()));
      const double bc2 = 1 - std::pow(beta2, static_cast<double>(st.step()));
      updates.push_back({p.data_ptr<float>(), st.exp_avg().data_ptr<float>(),
                         st.exp_avg_sq().data_ptr<float>(), p.grad().data_ptr<float>(), p.grad(),
                         static_cast<float>(beta1), static_cast<float>(beta2),
                         static_cast<float>(1 - beta1), static_cast<float>(1 - beta2),
                         static_cast<float>(std::sqrt(bc2)), static_cast<float>(o.eps()),
                         static_cast<float>(o.lr() / bc1)});
      // Released, as zero_grad(set_to_none) would: the next backward's gradient is then kept
      // as it comes (no zero_ and detach_ in zero_grad, no add_ into it: three operators
      // per tensor, 206 tensors a member).
      p.mutable_grad() = Tensor();
    }
  }
  // Pieces of at most kPiece elements, never across tensors.
  constexpr long kPiece = 1L << 14;
  struct Piece {
    std::size_t update;
    long begin, end;
  };
  std::vector<Piece> pieces;
  for (std::size_t u = 0; u < updates.size(); ++u)
    for (long b = 0, n = updates[u].grad.numel(); b < n; b += kPiece)
      pieces.push_back({u, b, std::min(n, b + kPiece)});
  parallel_tasks(static_cast<long>(pieces.size()), [&](long i) {
    const Piece& pc = pieces[static_cast<std::size_t>(i)];
    const Update& u = updates[pc.update];
    adam_update(u.w + pc.begin, u.g + pc.begin, u.m + pc.begin, u.v + pc.begin, pc.end - pc.begin,
                u.b1, u.b2, u.a1, u.a2, u.sqrt_bc2, u.eps, u.step_size);
  });
}

namespace {

// The loss of pose_loss and its gradient d loss_m / d out[m, b, :], per sample in float64, as
// LibTorch's composition differentiates it (clamp_min on the norms, the clamp before acos).
class PoseLoss : public torch::autograd::Function<PoseLoss> {
 public:
  static Tensor forward(torch::autograd::AutogradContext* ctx, const Tensor& out_in,
                        const Tensor& translation_in, const Tensor& rotation_in,
                        double near_goal_scale_mm, double rotation_weight) {
    const Tensor out = out_in.contiguous();
    const long M = out.size(0), B = out.size(1);
    // Labels shared by the members (one group) broadcast to each.
    const Tensor t = translation_in.expand({M, B, 3}).contiguous(),
                 rot = rotation_in.expand({M, B, 3, 3}).contiguous();
    Tensor loss = torch::empty({M}, out.options());
    Tensor grad = torch::empty({M, B, 9}, out.options());
    const float *po = out.data_ptr<float>(), *pt = t.data_ptr<float>(), *pr = rot.data_ptr<float>();
    float *pl = loss.data_ptr<float>(), *pg = grad.data_ptr<float>();
    const double s2 = near_goal_scale_mm * near_goal_scale_mm;
    for (long m = 0; m < M; ++m) {
      // Translation: each sample's weight, then their normalised sum.
      std::vector<double> w(static_cast<std::size_t>(B), 1.0);
      double wsum = 0;
      for (long b = 0; b < B; ++b) {
        const float* l = pt + (m * B + b) * 3;
        if (near_goal_scale_mm > 0)
          w[static_cast<std::size_t>(b)] =
              s2 / (double{l[0]} * l[0] + double{l[1]} * l[1] + double{l[2]} * l[2] + s2);
        wsum += w[static_cast<std::size_t>(b)];
      }
      double mse = 0, angle = 0;
      for (long b = 0; b < B; ++b) {
        const float* o = po + (m * B + b) * 9;
        const float* l = pt + (m * B + b) * 3;
        float* g = pg + (m * B + b) * 9;
        const double wb = w[static_cast<std::size_t>(b)] / wsum;
        for (int j = 0; j < 3; ++j) {
          const double d = double{o[j]} - l[j];
          mse += wb * d * d / 3.0;
          g[j] = static_cast<float>(wb * 2.0 * d / 3.0);
        }
        const double theta_grad = rotation_weight / static_cast<double>(B);
        angle += rotation_angle(o + 3, pr + (m * B + b) * 9, theta_grad, g + 3);
      }
      pl[m] = static_cast<float>(mse + rotation_weight * angle / static_cast<double>(B));
    }
    ctx->save_for_backward({grad});
    return loss;
  }
  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const Tensor g = ctx->get_saved_variables()[0];
    return {g * grads[0].view({-1, 1, 1}), Tensor(), Tensor(), Tensor(), Tensor()};
  }

 private:
  using V3 = std::array<double, 3>;
  static V3 cross(const V3& a, const V3& b) {
    return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
  }
  static double dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  // v / max(|v|, 1e-8), and the gradient of that map applied to g.
  static V3 normalise(const V3& v, double& norm) {
    norm = std::max(std::sqrt(dot(v, v)), 1e-8);
    return {v[0] / norm, v[1] / norm, v[2] / norm};
  }
  static V3 normalise_grad(const V3& n, double norm, const V3& g, bool clamped) {
    const double k = clamped ? 0.0 : dot(n, g);
    return {(g[0] - n[0] * k) / norm, (g[1] - n[1] * k) / norm, (g[2] - n[2] * k) / norm};
  }

  // The geodesic angle between gram_schmidt(six) and the label rotation (row-major 3 x 3);
  // writes scale x its gradient with respect to six.
  static double rotation_angle(const float* six, const float* label, double scale, float* g6) {
    const V3 a = {six[0], six[1], six[2]}, bv = {six[3], six[4], six[5]};
    double na = 0, nu = 0;
    const V3 x = normalise(a, na);
    const V3 u = cross(x, bv);
    const V3 z = normalise(u, nu);
    const V3 y = cross(z, x);
    // R's columns are x, y, z: trace(R L^T) = sum_i sum_k R[i][k] L[i][k].
    double tr = 0;
    for (int i = 0; i < 3; ++i)
      tr += x[i] * label[i * 3] + y[i] * label[i * 3 + 1] + z[i] * label[i * 3 + 2];
    const double c = (tr - 1.0) * 0.5, lo = -1.0 + 1e-6, hi = 1.0 - 1e-6;
    const double cc = std::clamp(c, lo, hi);
    const double theta = std::acos(cc);
    // d theta / d tr (zero where the clamp holds the value), then back through R.
    const double dtr = (c >= lo && c <= hi) ? -0.5 / std::sqrt(1.0 - cc * cc) : 0.0;
    V3 gx, gy, gz;
    for (int i = 0; i < 3; ++i) {
      gx[i] = scale * dtr * label[i * 3];
      gy[i] = scale * dtr * label[i * 3 + 1];
      gz[i] = scale * dtr * label[i * 3 + 2];
    }
    // y = z x x.
    const V3 gz_y = cross(x, gy), gx_y = cross(gy, z);
    for (int i = 0; i < 3; ++i) {
      gz[i] += gz_y[i];
      gx[i] += gx_y[i];
    }
    // z = normalise(u), u = x x b.
    const V3 gu = normalise_grad(z, nu, gz, std::sqrt(dot(u, u)) < 1e-8);
    const V3 gx_u = cross(bv, gu), gb = cross(gu, x);
    for (int i = 0; i < 3; ++i) gx[i] += gx_u[i];
    // x = normalise(a).
    const V3 ga = normalise_grad(x, na, gx, std::sqrt(dot(a, a)) < 1e-8);
    for (int i = 0; i < 3; ++i) {
      g6[i] = static_cast<float>(ga[i]);
      g6[3 + i] = static_cast<float>(gb[i]);
    }
    return theta;
  }
};

}  // namespace

Tensor pose_loss(const Tensor& out, const Tensor& translation_mm, const Tensor& rotation,
                 double near_goal_scale_mm, double rotation_weight) {
  if (g_fused_training_kernels.load() && torch::GradMode::is_enabled() && out.requires_grad() &&
      out.device().is_cpu() && out.scalar_type() == torch::kFloat32 &&
      translation_mm.scalar_type() == torch::kFloat32 && rotation.scalar_type() == torch::kFloat32)
    return PoseLoss::apply(out, translation_mm, rotation, near_goal_scale_mm, rotation_weight);
  const Tensor mse = translation_loss(out.narrow(2, 0, 3), translation_mm, near_goal_scale_mm);
  const Tensor geo = geodesic(gram_schmidt(out.narrow(2, 3, 6)), rotation).mean(1);
  return mse + rotation_weight * geo;
}

Tensor translation_loss(const Tensor& pred, const Tensor& label, double near_goal_scale_mm) {
  Tensor se = (pred - label).pow(2).mean(2);  // [M, B]
  if (near_goal_scale_mm <= 0) return se.mean(1);
  const double s2 = near_goal_scale_mm * near_goal_scale_mm;
  Tensor w = s2 / (label.pow(2).sum(2) + s2);  // [M, B], in (0, 1]
  return (se * w).sum(1) / w.sum(1);
}

Tensor gram_schmidt(const Tensor& six) {
  auto normalise = [](const Tensor& v) { return v / v.norm(2, -1, true).clamp_min(1e-8); };
  Tensor x = normalise(six.narrow(-1, 0, 3));
  Tensor z = normalise(torch::cross(x, six.narrow(-1, 3, 3), -1));
  Tensor y = torch::cross(z, x, -1);
  return torch::stack({x, y, z}, -1);
}

Tensor geodesic(const Tensor& a, const Tensor& b) {
  Tensor m = torch::matmul(a, b.transpose(-1, -2));
  Tensor tr = m.diagonal(0, -2, -1).sum(-1);
  return torch::acos(((tr - 1.0) * 0.5).clamp(-1.0 + 1e-6, 1.0 - 1e-6));
}

}  // namespace tissueguard::policy::detail
