#include "fused.h"

#include <cblas.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <string>

#include "simd.h"
#include "tissueguard/core/error.h"

namespace tissueguard::policy::detail {

namespace {

using namespace simd;

const StoredTensor& tensor(const TensorMap& m, const std::string& name, std::size_t numel) {
  auto it = m.find(name);
  if (it == m.end()) throw ModelError("fused kernel: no parameter '" + name + "'");
  if (it->second.data.size() != numel)
    throw ModelError("fused kernel: parameter '" + name + "' has " +
                     std::to_string(it->second.data.size()) + " values, expected " +
                     std::to_string(numel));
  return it->second;
}

std::vector<float> copy(const TensorMap& m, const std::string& name, std::size_t numel) {
  return tensor(m, name, numel).data;
}

std::vector<FusedEncoders::Conv> conv_stack(const TensorMap& m, const std::string& prefix, int in,
                                            std::vector<int> channels) {
  std::vector<FusedEncoders::Conv> out;
  int c = in;
  for (std::size_t i = 0; i < channels.size(); ++i) {
    FusedEncoders::Conv conv;
    conv.in = c;
    conv.out = channels[i];
    const auto n = static_cast<std::size_t>(conv.out);
    const std::string idx = std::to_string(i);
    // Stored [out][in]; the kernel runs input-major [in][out] (one vector per input).
    const StoredTensor& w =
        tensor(m, prefix + "mlp_convs." + idx + ".weight", n * static_cast<std::size_t>(c));
    conv.weight.resize(w.data.size());
    for (std::size_t o = 0; o < n; ++o)
      for (std::size_t j = 0; j < static_cast<std::size_t>(c); ++j)
        conv.weight[j * n + o] = w.data[o * c + j];
    conv.bias = copy(m, prefix + "mlp_convs." + idx + ".bias", n);
    conv.gamma = copy(m, prefix + "mlp_bns." + idx + ".weight", n);
    conv.beta = copy(m, prefix + "mlp_bns." + idx + ".bias", n);
    out.push_back(std::move(conv));
    c = channels[i];
  }
  return out;
}

// Rows are summed in float vectors and flushed to double every this many rows.
constexpr long kFlushRows = 64;

// In place: y = relu(y * scale + shift) over rows of C.
// y = relu(x * scale + shift) per channel; x may be y.
TG_VECTOR_CLONES void scale_shift_relu(const float* x, float* y, long rows, int channels,
                                       const float* scale, const float* shift) {
  for (long r = 0; r < rows; ++r) {
    const float* in = x + r * channels;
    float* row = y + r * channels;
    for (int c = 0; c < channels; ++c) row[c] = std::max(0.0f, in[c] * scale[c] + shift[c]);
  }
}
void scale_shift_relu(float* y, long rows, int channels, const float* scale, const float* shift) {
  scale_shift_relu(y, y, rows, channels, scale, shift);
}

// Mean and (population) variance of n floats in two passes: the second sums squares of the
// centred values, so a mean large against the spread costs no precision (float vectors,
// flushed to double every few rows).
TG_VECTOR_CLONES void mean_var(const float* y, long n, double& mean, double& var) {
  double s = 0;
  long i = 0;
  v16 vs = {};
  long since_flush = 0;
  for (; i + 16 <= n; i += 16) {
    vs += load<v16>(y + i);
    if (++since_flush == kFlushRows) {
      s += hsum(vs);
      vs = v16{};
      since_flush = 0;
    }
  }
  s += hsum(vs);
  for (long j = i; j < n; ++j) s += y[j];
  mean = n > 0 ? s / static_cast<double>(n) : 0.0;
  const float m = static_cast<float>(mean);
  double q = 0;
  v16 vq = {};
  since_flush = 0;
  i = 0;
  for (; i + 16 <= n; i += 16) {
    const v16 d = load<v16>(y + i) - m;
    vq += d * d;
    if (++since_flush == kFlushRows) {
      q += hsum(vq);
      vq = v16{};
      since_flush = 0;
    }
  }
  q += hsum(vq);
  for (long j = i; j < n; ++j) q += static_cast<double>(y[j] - m) * (y[j] - m);
  // The float mean's rounding adds (mean - m)^2, far below float resolution of the variance.
  var = n > 0 ? q / static_cast<double>(n) : 0.0;
}

// The WeightNet/DensityNet stacks run channel-major: a buffer [channels][Rp] with the rows
// padded to Rp, a multiple of 16, so that one vector holds 16 rows whatever the widths (row by
// row, 8 channels fill half a vector under AVX-512 and DensityNet's last layer one lane).
// The padded rows are computed and never read.

// y[o][r] = b[o] + sum_i W[i][o] x[i][r] (W input-major [in][out]), IN inputs in registers.
// With xs/xh, the input is the previous layer's before its GroupNorm and ReLU, applied here
// as it is loaded: relu(x * xs[i] + xh[i]) (one pass over the rows fewer than in place).
template <int IN>
[[gnu::always_inline]] inline void stack_conv_fixed(const float* x, long rp, int out,
                                                    const float* wt, const float* b,
                                                    const float* xs, const float* xh, float* y) {
  for (long r = 0; r < rp; r += 16) {
    v16 xv[IN];
    for (int i = 0; i < IN; ++i) xv[i] = load<v16>(x + i * rp + r);
    if (xs)
      for (int i = 0; i < IN; ++i) xv[i] = relu(xv[i] * xs[i] + xh[i]);
    for (int o = 0; o < out; ++o) {
      v16 acc = v16{} + b[o];
      for (int i = 0; i < IN; ++i) acc += wt[i * out + o] * xv[i];
      store(y + o * rp + r, acc);
    }
  }
}

TG_VECTOR_CLONES void stack_conv(const float* x, long rp, int in, int out, const float* wt,
                                 const float* b, const float* xs, const float* xh, float* y) {
  switch (in) {
    case 1:
      return stack_conv_fixed<1>(x, rp, out, wt, b, xs, xh, y);
    case 3:
      return stack_conv_fixed<3>(x, rp, out, wt, b, xs, xh, y);
    case 8:
      return stack_conv_fixed<8>(x, rp, out, wt, b, xs, xh, y);
    case 16:
      return stack_conv_fixed<16>(x, rp, out, wt, b, xs, xh, y);
    default:
      break;
  }
  for (long r = 0; r < rp; r += 16)
    for (int o = 0; o < out; ++o) {
      v16 acc = v16{} + b[o];
      for (int i = 0; i < in; ++i) {
        v16 xi = load<v16>(x + i * rp + r);
        if (xs) xi = relu(xi * xs[i] + xh[i]);
        acc += wt[i * out + o] * xi;
      }
      store(y + o * rp + r, acc);
    }
}

// In place over [channels][rp]: y = relu(y * scale[c] + shift[c]).
TG_VECTOR_CLONES void stack_scale_shift_relu(float* y, long rp, int channels, const float* scale,
                                             const float* shift) {
  for (int c = 0; c < channels; ++c) {
    float* row = y + c * rp;
    for (long r = 0; r < rp; r += 16)
      store(row + r, relu(load<v16>(row + r) * scale[c] + shift[c]));
  }
}

// The widest WeightNet/DensityNet layer the channel-major stacks take (the constructor checks).
constexpr int kMaxStackWidth = 64;

// A stack over R rows given channel-major in x [in][rp]; returns the buffer (a or b) that holds
// the result [out][rp]. GroupNorm's statistics cover the R real rows of every channel: each
// channel's mean and variance (two passes), combined exactly in double.
// The mean and covariance of a stack's input channels over its rows (the density scale, or the
// offsets), in double: the first layer is linear in them, so its statistics need no pass.
struct InputMoments {
  int channels{0};
  double mean[3]{};
  double cov[3][3]{};
};

float* run_stack(const std::vector<FusedEncoders::Conv>& stack, const float* x, long rows, long rp,
                 float* a, float* b, std::vector<float>& scale, std::vector<float>& shift,
                 const InputMoments& input) {
  float* y = a;
  bool first = true;
  // The previous layer's folded GroupNorm, applied with its ReLU as the next layer loads it.
  float xs[kMaxStackWidth], xh[kMaxStackWidth];
  for (std::size_t l = 0; l < stack.size(); ++l) {
    const FusedEncoders::Conv& conv = stack[l];
    stack_conv(x, rp, conv.in, conv.out, conv.weight.data(), conv.bias.data(), first ? nullptr : xs,
               xh, y);
    double means[kMaxStackWidth];
    double sum_mean = 0, sum_var = 0;
    for (int c = 0; c < conv.out; ++c) {
      double v = 0;
      if (first && input.channels == conv.in) {
        // z_c = b_c + sum_i W[i][c] x_i: mean b_c + W_c . mean(x), variance W_c^T cov(x) W_c.
        const float* w = conv.weight.data();
        means[c] = conv.bias[static_cast<std::size_t>(c)];
        for (int i = 0; i < conv.in; ++i) {
          means[c] += static_cast<double>(w[i * conv.out + c]) * input.mean[i];
          for (int j = 0; j < conv.in; ++j)
            v += static_cast<double>(w[i * conv.out + c]) * w[j * conv.out + c] * input.cov[i][j];
        }
      } else {
        mean_var(y + c * rp, rows, means[c], v);
      }
      sum_mean += means[c];
      sum_var += v;
    }
    first = false;
    const double mean = sum_mean / conv.out;
    // Equal counts per channel: the total variance is the mean of the channels' variances
    // plus the variance of their means (centred, so a large mean costs no precision).
    double between = 0;
    for (int c = 0; c < conv.out; ++c) between += (means[c] - mean) * (means[c] - mean);
    const double var = sum_var / conv.out + between / conv.out;
    scale.resize(static_cast<std::size_t>(conv.out));
    shift.resize(static_cast<std::size_t>(conv.out));
    fold_norm(mean, var, conv.gamma.data(), conv.beta.data(), conv.out, scale.data(), shift.data());
    if (l + 1 == stack.size()) {
      stack_scale_shift_relu(y, rp, conv.out, scale.data(), shift.data());
    } else {
      std::copy(scale.begin(), scale.end(), xs);
      std::copy(shift.begin(), shift.end(), xh);
    }
    x = y;
    y = (y == a) ? b : a;
  }
  return const_cast<float*>(x);
}

// What the grouping of one level gives every member alike, for the GroupNorm statistics of
// the grouped rows z[r] = pp[idx[r]] + off[r] Wo: how often each input point is gathered, the
// sum of its offsets, and the sum and the second moments of all offsets (in double).
struct GroupStats {
  std::vector<double> uses;       ///< [N]
  std::vector<double> offset;     ///< [N][3]: the sum of the offsets of the rows gathering n
  double total[3]{};              ///< sum over rows of off[r]
  double moment[3][3]{};          ///< sum over rows of off[r] off[r]^T
  InputMoments density, offsets;  ///< the stacks' inputs
};

GroupStats group_stats(const LevelGeometry& g) {
  GroupStats st;
  st.uses.assign(static_cast<std::size_t>(g.inputs), 0.0);
  st.offset.assign(static_cast<std::size_t>(g.inputs) * 3, 0.0);
  const long rows = static_cast<long>(g.centres) * g.neighbours;
  for (long r = 0; r < rows; ++r) {
    const auto n = static_cast<std::size_t>(g.group_idx[static_cast<std::size_t>(r)]);
    const float* o = g.offsets.data() + 3 * r;
    st.uses[n] += 1.0;
    for (int i = 0; i < 3; ++i) {
      st.offset[3 * n + static_cast<std::size_t>(i)] += o[i];
      st.total[i] += o[i];
      for (int j = 0; j <= i; ++j) st.moment[i][j] += static_cast<double>(o[i]) * o[j];
    }
  }
  for (int i = 0; i < 3; ++i)
    for (int j = i + 1; j < 3; ++j) st.moment[i][j] = st.moment[j][i];
  // The offsets' covariance from the sums (their mean is small against their spread: the
  // neighbours surround the centre), the density scale's in two passes.
  st.offsets.channels = 3;
  for (int i = 0; i < 3; ++i) st.offsets.mean[i] = st.total[i] / static_cast<double>(rows);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      st.offsets.cov[i][j] =
          st.moment[i][j] / static_cast<double>(rows) - st.offsets.mean[i] * st.offsets.mean[j];
  st.density.channels = 1;
  double sum = 0, sq = 0;
  for (long r = 0; r < rows; ++r) sum += g.density_scale[static_cast<std::size_t>(r)];
  st.density.mean[0] = sum / static_cast<double>(rows);
  for (long r = 0; r < rows; ++r) {
    const double d = g.density_scale[static_cast<std::size_t>(r)] - st.density.mean[0];
    sq += d * d;
  }
  st.density.cov[0][0] = sq / static_cast<double>(rows);
  return st;
}

// GroupNorm statistics of the grouped first-convolution rows z[r] = pp[idx[r]] + off[r] Wo,
// without storing z, from per-point sums (O(N C) instead of O(rows C)). The mean is linear in
// z: each input point's row sum times its uses, plus the offsets' sum against the offset
// weights' column sums. `pp` comes back centred (p = pp - mean); then with o[r] = off[r] Wo,
// sum_r |z[r] - mean|^2 = sum_n uses[n] |p[n]|^2 + 2 sum_n p[n] . (offset[n] Wo)
//                       + sum_ij moment[i][j] (Wo_i . Wo_j),
// each term summed in double over float dot products, so a large mean costs no precision.
TG_VECTOR_CLONES void grouped_mean_var(float* pp, int points, int channels, const GroupStats& st,
                                       const float* wo, long rows, double& mean, double& var) {
  const float* w[3] = {wo, wo + channels, wo + 2 * channels};
  double gram[3][3];
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      double s = 0;
      for (int c = 0; c < channels; ++c) s += static_cast<double>(w[i][c]) * w[j][c];
      gram[i][j] = s;
    }
  double total = 0;
  for (int i = 0; i < 3; ++i) total += st.total[i] * sum_widened(w[i], channels);
  for (int n = 0; n < points; ++n) {
    const double u = st.uses[static_cast<std::size_t>(n)];
    if (u != 0.0) total += u * sum_widened(pp + static_cast<long>(n) * channels, channels);
  }
  mean = total / (static_cast<double>(rows) * channels);
  const float m = static_cast<float>(mean);
  double q = 0;
  for (int n = 0; n < points; ++n) {
    float* p = pp + static_cast<long>(n) * channels;
    for (int c = 0; c < channels; ++c) p[c] -= m;
    const double u = st.uses[static_cast<std::size_t>(n)];
    if (u == 0.0) continue;
    v16 s2 = {}, d0 = {}, d1 = {}, d2 = {};
    int c = 0;
    for (; c + 16 <= channels; c += 16) {
      const v16 pv = load<v16>(p + c);
      s2 += pv * pv;
      d0 += pv * load<v16>(w[0] + c);
      d1 += pv * load<v16>(w[1] + c);
      d2 += pv * load<v16>(w[2] + c);
    }
    float t2 = hsum(s2), t0 = hsum(d0), t1 = hsum(d1), t3 = hsum(d2);
    for (; c < channels; ++c) {
      t2 += p[c] * p[c];
      t0 += p[c] * w[0][c];
      t1 += p[c] * w[1][c];
      t3 += p[c] * w[2][c];
    }
    const double* o = st.offset.data() + 3 * static_cast<std::size_t>(n);
    q += u * t2 + 2.0 * (o[0] * t0 + o[1] * t1 + o[2] * t3);
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) q += st.moment[i][j] * gram[i][j];
  var = std::max(0.0, q) / (static_cast<double>(rows) * channels);
}

// One centre: out[w*C + c] = sum_k relu(pp[idx[k], c] + off[k] Wo[:, c]) * wt[w][k], with pp
// and Wo already carrying the GroupNorm scale and shift, and wt (channel-major, row stride
// rp, at the centre's first row) the density scale. 16 channels a vector and W accumulators:
// each weight is one broadcast operand of its multiply-add (with the channels across the
// weights instead, every product needs a lane shuffle).
template <int W>
[[gnu::always_inline]] inline void aggregate_centre(const float* pp, int channels,
                                                    const std::int64_t* idx, const float* off,
                                                    const float* wo, const float* wt, long rp,
                                                    int neighbours, float* out) {
  const float* w0 = wo;
  const float* w1 = wo + channels;
  const float* w2 = wo + 2 * channels;
  int cb = 0;
  for (; cb + 16 <= channels; cb += 16) {
    v16 acc[W] = {};
    const v16 a0 = load<v16>(w0 + cb), a1 = load<v16>(w1 + cb), a2 = load<v16>(w2 + cb);
    for (int k = 0; k < neighbours; ++k) {
      const v16 f = relu(load<v16>(pp + idx[k] * channels + cb) + off[3 * k] * a0 +
                         off[3 * k + 1] * a1 + off[3 * k + 2] * a2);
#pragma GCC unroll 16
      for (int w = 0; w < W; ++w) acc[w] += wt[w * rp + k] * f;
    }
    for (int w = 0; w < W; ++w) store(out + static_cast<long>(w) * channels + cb, acc[w]);
  }
  for (; cb < channels; ++cb) {
    float acc[W] = {};
    for (int k = 0; k < neighbours; ++k) {
      const float z = pp[idx[k] * channels + cb] + off[3 * k] * w0[cb] + off[3 * k + 1] * w1[cb] +
                      off[3 * k + 2] * w2[cb];
      const float f = std::max(0.0f, z);
      for (int w = 0; w < W; ++w) acc[w] += wt[w * rp + k] * f;
    }
    for (int w = 0; w < W; ++w) out[static_cast<long>(w) * channels + cb] = acc[w];
  }
}

// Any W: the same sums, plainly.
void aggregate_centre_any(const float* pp, int channels, int weights, const std::int64_t* idx,
                          const float* off, const float* wo, const float* wt, long rp,
                          int neighbours, float* out) {
  std::fill(out, out + static_cast<long>(channels) * weights, 0.0f);
  for (int k = 0; k < neighbours; ++k)
    for (int c = 0; c < channels; ++c) {
      const float z = pp[idx[k] * channels + c] + off[3 * k] * wo[c] +
                      off[3 * k + 1] * wo[channels + c] + off[3 * k + 2] * wo[2 * channels + c];
      const float f = std::max(0.0f, z);
      for (int w = 0; w < weights; ++w)
        out[static_cast<long>(w) * channels + c] += f * wt[w * rp + k];
    }
}

// Centres [first, first + count) into agg [count][W*C] (w-major rows).
TG_VECTOR_CLONES void aggregate_centres(const float* pp, int channels, int weights,
                                        const std::int64_t* idx, const float* off, const float* wo,
                                        const float* wt, long rp, int first, int count,
                                        int neighbours, float* agg) {
  const long row = static_cast<long>(channels) * weights;
  for (int s = first; s < first + count; ++s) {
    const long base = static_cast<long>(s) * neighbours;
    const std::int64_t* i = idx + base;
    const float* o = off + 3 * base;
    const float* w = wt + base;
    float* out = agg + (s - first) * row;
    if (weights == 16)
      aggregate_centre<16>(pp, channels, i, o, wo, w, rp, neighbours, out);
    else if (weights == 8)
      aggregate_centre<8>(pp, channels, i, o, wo, w, rp, neighbours, out);
    else
      aggregate_centre_any(pp, channels, weights, i, o, wo, w, rp, neighbours, out);
  }
}

// y[r][c0 + j] = b[c0 + j] + sum_k a[r][k] bp[k][c0 + j] for MR rows and 16 NV columns: the
// linear layer on a few aggregated rows, its weights packed k-major (bp [KK][C]), MR x NV
// accumulators in registers, each a[r][k] a broadcast operand.
template <int MR, int NV>
[[gnu::always_inline]] inline void linear_tile(const float* a, int kk, const float* bp, int ldb,
                                               const float* bias, float* y, int ldy) {
  v16 acc[MR][NV];
  for (int r = 0; r < MR; ++r)
    for (int v = 0; v < NV; ++v) acc[r][v] = load<v16>(bias + 16 * v);
  for (int k = 0; k < kk; ++k) {
    const float* b = bp + static_cast<long>(k) * ldb;
    v16 bv[NV];
    for (int v = 0; v < NV; ++v) bv[v] = load<v16>(b + 16 * v);
#pragma GCC unroll 16
    for (int r = 0; r < MR; ++r) {
      const float x = a[static_cast<long>(r) * kk + k];
      for (int v = 0; v < NV; ++v) acc[r][v] += x * bv[v];
    }
  }
  for (int r = 0; r < MR; ++r)
    for (int v = 0; v < NV; ++v) store(y + static_cast<long>(r) * ldy + 16 * v, acc[r][v]);
}

// MR rows of aggregated features a [MR][KK] through the linear layer into y [MR][C]
// (C a multiple of 16 NV).
template <int MR, int NV>
TG_VECTOR_CLONES void linear_rows(const float* a, int kk, const float* bp, int channels,
                                  const float* bias, float* y) {
  for (int c0 = 0; c0 < channels; c0 += 16 * NV)
    linear_tile<MR, NV>(a, kk, bp + c0, channels, bias + c0, y + c0, channels);
}

// Buffers of one thread, grown once and reused by every later call.
struct Scratch {
  std::vector<float> points, stack_in, stack_a, stack_b, density, aggregated, tail, pad, scale,
      shift, offsets_scaled;
};

template <typename T>
T* sized(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
  return v.data();
}

// y [rows][C] = bias + a [rows][kk] bp [kk][C] through the register tiles (C a multiple of 32;
// the BLAS's AVX2 kernel, its packing and its call cost more on these small products), the
// last rows through a zero-padded copy.
void product_rows(const float* a, int rows, int kk, const float* bp, int channels,
                  const float* bias, float* y, Scratch& sc) {
  const bool wide = channels % 64 == 0;
  const int mr = wide ? 6 : 12;
  const int full = rows / mr * mr;
  for (int r = 0; r < full; r += mr) {
    const float* ar = a + static_cast<long>(r) * kk;
    float* yr = y + static_cast<long>(r) * channels;
    if (wide)
      linear_rows<6, 4>(ar, kk, bp, channels, bias, yr);
    else
      linear_rows<12, 2>(ar, kk, bp, channels, bias, yr);
  }
  if (full == rows) return;
  const int n = rows - full;
  float* pad = sized(sc.pad, static_cast<std::size_t>(mr) * kk);
  float* tail = sized(sc.tail, static_cast<std::size_t>(mr) * channels);
  std::copy(a + static_cast<long>(full) * kk, a + static_cast<long>(rows) * kk, pad);
  std::fill(pad + static_cast<long>(n) * kk, pad + static_cast<long>(mr) * kk, 0.0f);
  if (wide)
    linear_rows<6, 4>(pad, kk, bp, channels, bias, tail);
  else
    linear_rows<12, 2>(pad, kk, bp, channels, bias, tail);
  std::copy(tail, tail + static_cast<long>(n) * channels, y + static_cast<long>(full) * channels);
}

// One level of one tower for one member: x [N, cin] -> y [S, C].
void run_level(const FusedEncoders::Level& L, const LevelGeometry& g, const GroupStats& st,
               const float* x, float* y) {
  thread_local Scratch sc;
  const int N = g.inputs, S = g.centres, K = g.neighbours, C = L.channels, W = L.weight_channels;
  const int cin = L.inputs_channels;
  const long R = static_cast<long>(S) * K;
  // The first convolution's feature part, once per input point (bias included).
  float* pp = sized(sc.points, static_cast<std::size_t>(N) * C);
  if (C % 32 == 0) {
    product_rows(x, N, cin, L.w_points.data(), C, L.bias.data(), pp, sc);
  } else {
    for (int n = 0; n < N; ++n)
      std::copy(L.bias.begin(), L.bias.end(), pp + static_cast<long>(n) * C);
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, N, C, cin, 1.0f, x, cin,
                L.w_points.data(), C, 1.0f, pp, C);
  }
  double mean = 0, var = 0;
  grouped_mean_var(pp, N, C, st, L.w_offsets.data(), R, mean, var);
  float* scale = sized(sc.scale, static_cast<std::size_t>(C));
  float* shift = sized(sc.shift, static_cast<std::size_t>(C));
  // pp is centred now: normalise with the variance alone.
  fold_norm(0.0, var, L.gamma.data(), L.beta.data(), C, scale, shift);
  // Fold the normalisation into the per-point part and the offset weights.
  for (int n = 0; n < N; ++n) {
    float* row = pp + static_cast<long>(n) * C;
    for (int c = 0; c < C; ++c) row[c] = row[c] * scale[c] + shift[c];
  }
  float* wo = sized(sc.offsets_scaled, static_cast<std::size_t>(3) * C);
  for (int j = 0; j < 3; ++j)
    for (int c = 0; c < C; ++c)
      wo[j * C + c] = L.w_offsets[static_cast<std::size_t>(j * C + c)] * scale[c];

  // DensityNet, then WeightNet; the density scale rides on the weights (it multiplies the
  // features row by row, and the aggregation is linear in both).
  std::size_t widest = 1;
  for (const auto& c : L.density) widest = std::max(widest, static_cast<std::size_t>(c.out));
  for (const auto& c : L.weight) widest = std::max(widest, static_cast<std::size_t>(c.out));
  // Channel-major rows padded to a multiple of 16, and one vector more: the aggregation reads
  // W channels at once, and a stride of a multiple of 4 KB would put them all in one set of
  // the first-level cache.
  const long RP = (R + 15) / 16 * 16 + 16;
  float* a = sized(sc.stack_a, static_cast<std::size_t>(RP) * widest);
  float* b = sized(sc.stack_b, static_cast<std::size_t>(RP) * widest);
  // Channel-major inputs: the density scale is one channel; the offsets' three are split.
  float* in = sized(sc.stack_in, static_cast<std::size_t>(3 * RP));
  std::copy(g.density_scale.begin(), g.density_scale.begin() + R, in);
  std::fill(in + R, in + RP, 0.0f);
  const float* dens = run_stack(L.density, in, R, RP, a, b, sc.scale, sc.shift, st.density);
  float* density = sized(sc.density, static_cast<std::size_t>(RP));
  std::copy(dens, dens + RP, density);
  for (int j = 0; j < 3; ++j) {
    float* row = in + j * RP;
    for (long r = 0; r < R; ++r) row[r] = g.offsets[static_cast<std::size_t>(3 * r + j)];
    std::fill(row + R, row + RP, 0.0f);
  }
  float* wt = run_stack(L.weight, in, R, RP, a, b, sc.scale, sc.shift, st.offsets);
  // The density scale on the weights, channel-major as the aggregation reads them.
  for (int w = 0; w < W; ++w) {
    float* row = wt + w * RP;
    for (long r = 0; r < RP; r += 16) store(row + r, load<v16>(row + r) * load<v16>(density + r));
  }

  // scale/shift were reused by the stacks: the folded values already live in pp and wo.
  const std::int64_t* idx = g.group_idx.data();
  const float* off = g.offsets.data();
  const int KK = C * W;
  if (!L.w_linear.empty()) {
    // The group-all level (one centre): dot products over W's rows; a GEMM of one row packs
    // all of W first, a copy of [C, C*W] (4 MB a member and tower in `reference`) that costs
    // more than the product.
    float* agg = sized(sc.aggregated, static_cast<std::size_t>(S) * KK);
    aggregate_centres(pp, C, W, idx, off, wo, wt, RP, 0, S, K, agg);
    for (int r = 0; r < S; ++r)
      gemv(L.w_linear.data(), L.b_linear.data(), agg + static_cast<long>(r) * KK, KK, C,
           y + static_cast<long>(r) * C);
  } else if (C % 32 == 0) {
    // A few centres at a time, aggregated and then through the linear layer while their rows
    // are in the first-level cache (all S rows, S*C*W floats, would be 2 MB in `reference`).
    const bool wide = C % 64 == 0;
    const int mr = wide ? 6 : 12;
    float* agg = sized(sc.aggregated, static_cast<std::size_t>(mr) * KK);
    float* tail = sized(sc.tail, static_cast<std::size_t>(mr) * C);
    for (int s0 = 0; s0 < S; s0 += mr) {
      const int n = std::min(mr, S - s0);
      aggregate_centres(pp, C, W, idx, off, wo, wt, RP, s0, n, K, agg);
      std::fill(agg + static_cast<long>(n) * KK, agg + static_cast<long>(mr) * KK, 0.0f);
      float* out = n == mr ? y + static_cast<long>(s0) * C : tail;
      if (wide)
        linear_rows<6, 4>(agg, KK, L.w_packed.data(), C, L.b_linear.data(), out);
      else
        linear_rows<12, 2>(agg, KK, L.w_packed.data(), C, L.b_linear.data(), out);
      if (n < mr) std::copy(tail, tail + static_cast<long>(n) * C, y + static_cast<long>(s0) * C);
    }
  } else {
    float* agg = sized(sc.aggregated, static_cast<std::size_t>(S) * KK);
    aggregate_centres(pp, C, W, idx, off, wo, wt, RP, 0, S, K, agg);
    for (int r = 0; r < S; ++r)
      std::copy(L.b_linear.begin(), L.b_linear.end(), y + static_cast<long>(r) * C);
    cblas_sgemm(CblasRowMajor, CblasNoTrans, CblasNoTrans, S, C, KK, 1.0f, agg, KK,
                L.w_packed.data(), C, 1.0f, y, C);
  }
  mean_var(y, static_cast<long>(S) * C, mean, var);
  float* ls = sized(sc.scale, static_cast<std::size_t>(C));
  float* lh = sized(sc.shift, static_cast<std::size_t>(C));
  fold_norm(mean, var, L.g_linear.data(), L.be_linear.data(), C, ls, lh);
  scale_shift_relu(y, S, C, ls, lh);
}

}  // namespace

// y[o] = b[o] + W[o, :] . x: each output one dot product over a contiguous row, four rows at
// a time so that x is loaded once per four.
TG_VECTOR_CLONES void gemv(const float* w, const float* b, const float* x, int in, int out,
                           float* y) {
  int o = 0;
  for (; o + 4 <= out; o += 4) {
    const float* w0 = w + static_cast<long>(o) * in;
    const float* w1 = w0 + in;
    const float* w2 = w1 + in;
    const float* w3 = w2 + in;
    v16 a0 = {}, a1 = {}, a2 = {}, a3 = {};
    int i = 0;
    for (; i + 16 <= in; i += 16) {
      const v16 xv = simd::load<v16>(x + i);
      a0 += simd::load<v16>(w0 + i) * xv;
      a1 += simd::load<v16>(w1 + i) * xv;
      a2 += simd::load<v16>(w2 + i) * xv;
      a3 += simd::load<v16>(w3 + i) * xv;
    }
    float s0 = simd::hsum(a0), s1 = simd::hsum(a1), s2 = simd::hsum(a2), s3 = simd::hsum(a3);
    for (; i < in; ++i) {
      s0 += w0[i] * x[i];
      s1 += w1[i] * x[i];
      s2 += w2[i] * x[i];
      s3 += w3[i] * x[i];
    }
    y[o] = b[o] + s0;
    y[o + 1] = b[o + 1] + s1;
    y[o + 2] = b[o + 2] + s2;
    y[o + 3] = b[o + 3] + s3;
  }
  for (; o < out; ++o) {
    const float* wr = w + static_cast<long>(o) * in;
    v16 a = {};
    int i = 0;
    for (; i + 16 <= in; i += 16) a += simd::load<v16>(wr + i) * simd::load<v16>(x + i);
    float s = simd::hsum(a);
    for (; i < in; ++i) s += wr[i] * x[i];
    y[o] = b[o] + s;
  }
}

TG_VECTOR_CLONES void aggregate_forward(const float* f, const float* wt, float* out, long begin,
                                        long end, int K, int C, int W) {
  for (long n = begin; n < end; ++n) {
    const float* fn = f + n * K * C;
    const float* wn = wt + n * K * W;
    float* o = out + n * C * W;
    if (W == 16 || W == 8) {
      // One centre of the inference kernel, without the gather: the rows are given.
      for (int c = 0; c < C * W; ++c) o[c] = 0.0f;
      for (int k = 0; k < K; ++k) {
        const float* fr = fn + static_cast<long>(k) * C;
        const float* wr = wn + static_cast<long>(k) * W;
        if (W == 16) {
          const v16 w = load<v16>(wr);
          for (int c = 0; c < C; ++c) store(o + c * 16, load<v16>(o + c * 16) + fr[c] * w);
        } else {
          const v8 w = load<v8>(wr);
          for (int c = 0; c < C; ++c) store(o + c * 8, load<v8>(o + c * 8) + fr[c] * w);
        }
      }
      continue;
    }
    std::fill(o, o + static_cast<long>(C) * W, 0.0f);
    for (int k = 0; k < K; ++k)
      for (int c = 0; c < C; ++c)
        for (int w = 0; w < W; ++w) o[c * W + w] += fn[k * C + c] * wn[k * W + w];
  }
}

TG_VECTOR_CLONES void aggregate_backward(const float* f, const float* wt, const float* g, float* gf,
                                         float* gw, long begin, long end, int K, int C, int W) {
  thread_local std::vector<float> gt;  // g[n] transposed: [W][C]
  gt.resize(static_cast<std::size_t>(C) * W);
  for (long n = begin; n < end; ++n) {
    const float* fn = f + n * K * C;
    const float* wn = wt + n * K * W;
    const float* gn = g + n * C * W;
    float* gfn = gf + n * K * C;
    float* gwn = gw + n * K * W;
    for (int c = 0; c < C; ++c)
      for (int w = 0; w < W; ++w) gt[static_cast<std::size_t>(w) * C + c] = gn[c * W + w];
    for (int k = 0; k < K; ++k) {
      // gf[k, :] = sum_w wt[k, w] g[:, w]: W vector rows over the channels.
      float* gfr = gfn + static_cast<long>(k) * C;
      for (int c = 0; c < C; ++c) gfr[c] = 0.0f;
      for (int w = 0; w < W; ++w) {
        const float a = wn[k * W + w];
        const float* row = gt.data() + static_cast<long>(w) * C;
        int c = 0;
        for (; c + 16 <= C; c += 16) store(gfr + c, load<v16>(gfr + c) + a * load<v16>(row + c));
        for (; c < C; ++c) gfr[c] += a * row[c];
      }
      // gw[k, :] = sum_c f[k, c] g[c, :].
      float* gwr = gwn + static_cast<long>(k) * W;
      const float* fr = fn + static_cast<long>(k) * C;
      if (W == 16) {
        v16 acc = {};
        for (int c = 0; c < C; ++c) acc += fr[c] * load<v16>(gn + c * 16);
        store(gwr, acc);
      } else if (W == 8) {
        v8 acc = {};
        for (int c = 0; c < C; ++c) acc += fr[c] * load<v8>(gn + c * 8);
        store(gwr, acc);
      } else {
        for (int w = 0; w < W; ++w) {
          float acc = 0.0f;
          for (int c = 0; c < C; ++c) acc += fr[c] * gn[c * W + w];
          gwr[w] = acc;
        }
      }
    }
  }
}

TG_VECTOR_CLONES void norm_relu_forward(const float* x, const float* gamma, const float* beta,
                                        float* y, float* mean, float* rstd, long begin, long end,
                                        long rows, int C, long groups_per_member, bool relu) {
  thread_local std::vector<float> scale, shift;
  scale.resize(static_cast<std::size_t>(C));
  shift.resize(static_cast<std::size_t>(C));
  const long n = rows * C;
  for (long g = begin; g < end; ++g) {
    const long m = g / groups_per_member;
    double mu = 0, var = 0;
    mean_var(x + g * n, n, mu, var);
    fold_norm(mu, var, gamma + m * C, beta + m * C, C, scale.data(), shift.data());
    mean[g] = static_cast<float>(mu);
    rstd[g] = static_cast<float>(1.0 / std::sqrt(var + kNormEpsilon));
    const float* xg = x + g * n;
    float* yg = y + g * n;
    if (relu) {
      scale_shift_relu(xg, yg, rows, C, scale.data(), shift.data());
    } else {
      for (long r = 0; r < rows; ++r)
        for (int c = 0; c < C; ++c) yg[r * C + c] = xg[r * C + c] * scale[c] + shift[c];
    }
  }
}

// With xh = (x - mean) rstd and gz the gradient past the ReLU, per group of n values:
// dgamma = sum gz xh, dbeta = sum gz (per channel), and
// gx = rstd (gamma gz - mean(gamma gz) - xh mean(gamma gz xh)), whose two means are
// sum_c gamma dbeta / n and sum_c gamma dgamma / n: one pass for the sums, one for gx.
TG_VECTOR_CLONES void norm_relu_backward(const float* x, const float* go, const float* gamma,
                                         const float* beta, const float* mean, const float* rstd,
                                         float* gx, float* dgamma, float* dbeta, long begin,
                                         long end, long rows, int C, long groups_per_member,
                                         bool relu) {
  thread_local std::vector<double> sg, sb;
  thread_local std::vector<float> fg, fb;
  sg.resize(static_cast<std::size_t>(C));
  sb.resize(static_cast<std::size_t>(C));
  fg.resize(static_cast<std::size_t>(C));
  fb.resize(static_cast<std::size_t>(C));
  const long n = rows * C;
  for (long g = begin; g < end; ++g) {
    const long m = g / groups_per_member;
    const float* ga = gamma + m * C;
    const float* be = beta + m * C;
    const float* xg = x + g * n;
    const float* gog = go + g * n;
    float* gxg = gx + g * n;
    const float mu = mean[g], rs = rstd[g];
    std::fill(sg.begin(), sg.end(), 0.0);
    std::fill(sb.begin(), sb.end(), 0.0);
    std::fill(fg.begin(), fg.end(), 0.0f);
    std::fill(fb.begin(), fb.end(), 0.0f);
    // Float sums per channel, flushed to double every kFlushRows rows.
    for (long r = 0; r < rows; ++r) {
      const float* xr = xg + r * C;
      const float* gr = gog + r * C;
      for (int c = 0; c < C; ++c) {
        const float xh = (xr[c] - mu) * rs;
        const float z = xh * ga[c] + be[c];
        const float gz = (relu && z <= 0.0f) ? 0.0f : gr[c];
        fg[c] += gz * xh;
        fb[c] += gz;
      }
      if ((r + 1) % kFlushRows == 0 || r + 1 == rows)
        for (int c = 0; c < C; ++c) {
          sg[static_cast<std::size_t>(c)] += fg[c];
          sb[static_cast<std::size_t>(c)] += fb[c];
          fg[c] = 0.0f;
          fb[c] = 0.0f;
        }
    }
    double s1 = 0, s2 = 0;
    for (int c = 0; c < C; ++c) {
      dgamma[g * C + c] = static_cast<float>(sg[static_cast<std::size_t>(c)]);
      dbeta[g * C + c] = static_cast<float>(sb[static_cast<std::size_t>(c)]);
      s1 += ga[c] * sb[static_cast<std::size_t>(c)];
      s2 += ga[c] * sg[static_cast<std::size_t>(c)];
    }
    const float a1 = static_cast<float>(s1 / static_cast<double>(n));
    const float a2 = static_cast<float>(s2 / static_cast<double>(n));
    for (long r = 0; r < rows; ++r) {
      const float* xr = xg + r * C;
      const float* gr = gog + r * C;
      float* out = gxg + r * C;
      for (int c = 0; c < C; ++c) {
        const float xh = (xr[c] - mu) * rs;
        const float z = xh * ga[c] + be[c];
        const float gz = (relu && z <= 0.0f) ? 0.0f : gr[c];
        out[c] = rs * (gz * ga[c] - a1 - xh * a2);
      }
    }
  }
}

void fold_norm(double mean, double var, const float* gamma, const float* beta, int channels,
               float* scale, float* shift) {
  const double rstd = 1.0 / std::sqrt(var + kNormEpsilon);
  for (int c = 0; c < channels; ++c) {
    scale[c] = static_cast<float>(gamma[c] * rstd);
    shift[c] = static_cast<float>(beta[c] - mean * gamma[c] * rstd);
  }
}

bool FusedEncoders::supports(const Architecture& arch) {
  for (const auto& l : arch.levels)
    if (l.mlp.size() != 1) return false;
  return !arch.levels.empty();
}

FusedEncoders::FusedEncoders(const Architecture& arch, const std::vector<TensorMap>& members)
    : arch_(arch) {
  if (!supports(arch))
    throw ModelError("fused kernel: architecture " + arch.summary() +
                     " has a level with several convolutions");
  features_ = arch.feature_channels();
  const auto W = static_cast<std::size_t>(arch.weight_channels);
  std::vector<int> weightnet = arch.weightnet_hidden;
  weightnet.push_back(arch.weight_channels);
  std::vector<int> densitynet = arch.densitynet_hidden;
  densitynet.push_back(1);
  for (const TensorMap& m : members) {
    Member mem;
    for (int t = 0; t < 2; ++t) {
      int features = t == 0 ? arch.current_features() : arch.goal_features();
      for (std::size_t l = 0; l < arch.levels.size(); ++l) {
        const std::string pre = "sa" + std::to_string(l + 1) + (t == 0 ? "" : "_g") + ".";
        Level L;
        L.inputs_channels = features;
        L.channels = arch.levels[l].mlp.front();
        L.weight_channels = arch.weight_channels;
        const auto C = static_cast<std::size_t>(L.channels);
        const auto cin = static_cast<std::size_t>(features);
        const StoredTensor& w0 = tensor(m, pre + "mlp_convs.0.weight", C * (3 + cin));
        // Stored [C][3 + cin]: split into the offset part and the feature part, input-major.
        L.w_offsets.resize(3 * C);
        L.w_points.resize(cin * C);
        for (std::size_t c = 0; c < C; ++c) {
          for (std::size_t j = 0; j < 3; ++j) L.w_offsets[j * C + c] = w0.data[c * (3 + cin) + j];
          for (std::size_t j = 0; j < cin; ++j)
            L.w_points[j * C + c] = w0.data[c * (3 + cin) + 3 + j];
        }
        L.bias = copy(m, pre + "mlp_convs.0.bias", C);
        L.gamma = copy(m, pre + "mlp_bns.0.weight", C);
        L.beta = copy(m, pre + "mlp_bns.0.bias", C);
        L.density = conv_stack(m, pre + "densitynet.", 1, densitynet);
        L.weight = conv_stack(m, pre + "weightnet.", 3, weightnet);
        for (const auto* st : {&L.density, &L.weight})
          for (const Conv& c : *st)
            if (c.out > kMaxStackWidth)
              throw ModelError("fused kernel: a WeightNet/DensityNet layer of " +
                               std::to_string(c.out) + " channels (at most " +
                               std::to_string(kMaxStackWidth) + ")");
        // Stored [C][C*W] with the inputs c-major (c*W + w); the kernel aggregates w-major
        // (w*C + c). The group-all level reads it row by row, the others k-major, packed.
        const StoredTensor& wl = tensor(m, pre + "linear.weight", C * C * W);
        std::vector<float>& dst = arch.levels[l].group_all ? L.w_linear : L.w_packed;
        dst.resize(C * C * W);
        for (std::size_t o = 0; o < C; ++o)
          for (std::size_t c = 0; c < C; ++c)
            for (std::size_t w = 0; w < W; ++w) {
              const float v = wl.data[o * C * W + c * W + w];
              const std::size_t k = w * C + c;
              if (arch.levels[l].group_all)
                dst[o * C * W + k] = v;
              else
                dst[k * C + o] = v;
            }
        L.b_linear = copy(m, pre + "linear.bias", C);
        L.g_linear = copy(m, pre + "bn_linear.weight", C);
        L.be_linear = copy(m, pre + "bn_linear.bias", C);
        mem.towers[t].push_back(std::move(L));
        features = static_cast<int>(C);
      }
    }
    members_.push_back(std::move(mem));
  }
}

void FusedEncoders::encode(const TowerGeometry& current_geometry,
                           const TowerGeometry& goal_geometry, const float* current,
                           const float* goal, int first, int count, float* out,
                           const ParallelFor& parallel, std::vector<double>* level_ms) {
  if (first < 0 || count < 0 || first + count > members())
    throw ModelError("fused kernel: members [" + std::to_string(first) + ", " +
                     std::to_string(first + count) + ") of " + std::to_string(members()));
  const long tasks = 2L * count;  // (member, tower)
  outputs_.resize(static_cast<std::size_t>(2 * tasks));
  const TowerGeometry* geo[2] = {&current_geometry, &goal_geometry};
  const std::size_t levels = arch_.levels.size();
  if (level_ms) level_ms->resize(levels, 0.0);
  // The grouping statistics of every level and tower, in one parallel region (a region per
  // level costs a barrier each, of the order of a `lite` task); timed with the first level.
  const auto t_stats = std::chrono::steady_clock::now();
  std::vector<GroupStats> stats(2 * levels);
  parallel(static_cast<long>(stats.size()), [&](long begin, long end) {
    for (long i = begin; i < end; ++i)
      stats[static_cast<std::size_t>(i)] = group_stats(
          geo[i / static_cast<long>(levels)]->levels[static_cast<std::size_t>(i) % levels]);
  });
  const double stats_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t_stats).count();
  for (std::size_t l = 0; l < levels; ++l) {
    const auto t0 = std::chrono::steady_clock::now();
    parallel(tasks, [&](long begin, long end) {
      for (long task = begin; task < end; ++task) {
        const int t = static_cast<int>(task % 2);
        const Level& L = members_[static_cast<std::size_t>(first + task / 2)].towers[t][l];
        const LevelGeometry& g = geo[t]->levels[l];
        const float* x = l == 0 ? (t == 0 ? current : goal)
                                : outputs_[static_cast<std::size_t>(2 * task + (l - 1) % 2)].data();
        std::vector<float>& y = outputs_[static_cast<std::size_t>(2 * task + l % 2)];
        y.resize(static_cast<std::size_t>(g.centres) * L.channels);
        run_level(L, g, stats[static_cast<std::size_t>(t) * levels + l], x, y.data());
      }
    });
    if (level_ms)
      (*level_ms)[l] +=
          std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count() +
          (l == 0 ? stats_ms : 0.0);
  }
  const std::size_t last = (levels - 1) % 2;
  for (long task = 0; task < tasks; ++task) {
    const std::vector<float>& y = outputs_[static_cast<std::size_t>(2 * task) + last];
    float* row = out + (task / 2) * 2 * features_ + (task % 2) * features_;
    std::copy(y.begin(), y.begin() + features_, row);
  }
}

}  // namespace tissueguard::policy::detail
