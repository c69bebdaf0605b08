#include "fused_backward.h"

#include <cblas.h>

#include <algorithm>
#include <cmath>

#include "fused.h"
#include "gemm.h"
#include "simd.h"

namespace tissueguard::policy::detail {

namespace {

template <typename T>
T* sized(std::vector<T>& v, std::size_t n) {
  if (v.size() < n) v.resize(n);
  return v.data();
}

// Rows are summed in float and flushed to double every this many rows (as fused.cpp).
constexpr long kFlushRows = 64;

// out[c] = sum_r x[r][c], float partial sums flushed to double.
TG_VECTOR_CLONES void column_sums(const float* x, long rows, int C, float* out) {
  thread_local std::vector<double> acc;
  thread_local std::vector<float> part;
  acc.assign(static_cast<std::size_t>(C), 0.0);
  part.assign(static_cast<std::size_t>(C), 0.0f);
  float* p = part.data();
  for (long r = 0; r < rows; ++r) {
    const float* xr = x + r * C;
    for (int c = 0; c < C; ++c) p[c] += xr[c];
    if ((r + 1) % kFlushRows == 0 || r + 1 == rows)
      for (int c = 0; c < C; ++c) {
        acc[static_cast<std::size_t>(c)] += p[c];
        p[c] = 0.0f;
      }
  }
  for (int c = 0; c < C; ++c) out[c] = static_cast<float>(acc[static_cast<std::size_t>(c)]);
}

// The grouped rows z[r] = pp[index[r]] + offsets[r] . w0[:, 0:3].
TG_VECTOR_CLONES void grouped_rows(const FusedLevelTask& t, const float* pp, float* z) {
  const int C = t.C, ld = 3 + t.cin;
  thread_local std::vector<float> wo;
  float* w = sized(wo, static_cast<std::size_t>(3) * C);
  for (int j = 0; j < 3; ++j)
    for (int c = 0; c < C; ++c) w[j * C + c] = t.w0[c * ld + j];
  const long R = static_cast<long>(t.S) * t.K;
  for (long r = 0; r < R; ++r) {
    const float* src = pp + (t.index[r] - t.index_base) * C;
    const float o0 = t.offsets[3 * r], o1 = t.offsets[3 * r + 1], o2 = t.offsets[3 * r + 2];
    float* zr = z + r * C;
    for (int c = 0; c < C; ++c) zr[c] = src[c] + o0 * w[c] + o1 * w[C + c] + o2 * w[2 * C + c];
  }
}

// The backward of grouped_rows given gf = d loss / d z [R][C]: gpp[index[r]] += gf[r] and
// w0[c][j] = sum_r gf[r][c] offsets[r][j] for j < 3 (w0 as stored, [C][3 + cin]), one pass
// over gf (the second was a BLAS product of 3 columns over R rows, 4 % of a `reference`
// step). The sums run in registers, flushed to double every kFlushRows rows.
template <int C>
[[gnu::always_inline]] inline void grouped_rows_backward_fixed(const FusedLevelTask& t,
                                                               const float* gf, float* gpp,
                                                               float* w0) {
  constexpr int kV = C / 16;
  const long R = static_cast<long>(t.S) * t.K;
  simd::v16 part[3][kV] = {};
  double total[3][C] = {};
  for (long r = 0; r < R; ++r) {
    float* dst = gpp + (t.index[r] - t.index_base) * C;
    const float* src = gf + r * C;
    const float o0 = t.offsets[3 * r], o1 = t.offsets[3 * r + 1], o2 = t.offsets[3 * r + 2];
    for (int v = 0; v < kV; ++v) {
      const simd::v16 x = simd::load<simd::v16>(src + 16 * v);
      simd::store(dst + 16 * v, simd::load<simd::v16>(dst + 16 * v) + x);
      part[0][v] += x * o0;
      part[1][v] += x * o1;
      part[2][v] += x * o2;
    }
    if ((r + 1) % kFlushRows == 0 || r + 1 == R)
      for (int j = 0; j < 3; ++j)
        for (int v = 0; v < kV; ++v) {
          for (int l = 0; l < 16; ++l) total[j][16 * v + l] += part[j][v][l];
          part[j][v] = simd::v16{};
        }
  }
  const int ld = 3 + t.cin;
  for (int c = 0; c < C; ++c)
    for (int j = 0; j < 3; ++j) w0[c * ld + j] = static_cast<float>(total[j][c]);
}

TG_VECTOR_CLONES void grouped_rows_backward(const FusedLevelTask& t, const float* gf, float* gpp,
                                            float* w0) {
  switch (t.C) {
    case 32:
      return grouped_rows_backward_fixed<32>(t, gf, gpp, w0);
    case 64:
      return grouped_rows_backward_fixed<64>(t, gf, gpp, w0);
    case 128:
      return grouped_rows_backward_fixed<128>(t, gf, gpp, w0);
    default:
      break;
  }
  const int C = t.C;
  const long R = static_cast<long>(t.S) * t.K;
  cblas_sgemm(CblasRowMajor, CblasTrans, CblasNoTrans, C, 3, static_cast<int>(R), 1.0f, gf, C,
              t.offsets, 3, 0.0f, w0, 3 + t.cin);
  for (long r = 0; r < R; ++r) {
    float* dst = gpp + (t.index[r] - t.index_base) * C;
    const float* src = gf + r * C;
    for (int c = 0; c < C; ++c) dst[c] += src[c];
  }
}

// WeightNet and DensityNet run channel-major, as in the inference kernel: [channels][RP]
// with the rows padded to RP, a multiple of 16, so that one vector holds 16 rows whatever the
// widths (row by row, 8 channels fill half a vector and DensityNet's last layer one lane).
// The padded rows are computed but left out of every statistic and every sum: their
// gradients are kept at zero.
//
// Each layer is one sweep over the rows each way. Forward, a layer reads the previous
// layer's rows before their GroupNorm-ReLU (applied as they are loaded), writes its own and
// sums their statistics on the way. Backward, a layer reads its rows, their gradient and
// its input's rows, and writes its input's gradient, with its parameters' gradients and the
// next layer down's GroupNorm sums summed on the way. (Layer by layer over separate passes,
// the stacks were a quarter of a `reference` step.)

using simd::v16;

// Float sums are flushed to double every this many vectors of rows.
constexpr long kFlushVectors = 64;

// The widest stack layer the sweeps take (network.cpp's fused_level_applies admits no wider).
constexpr int kMaxStackChannels = 64;

// The lanes of the 16 rows from r that are real rows (r + lane < R): all ones or zeros.
[[gnu::always_inline]] inline v16 real_rows(long r, long R) {
  v16 m;
  for (int l = 0; l < 16; ++l) m[l] = r + l < R ? 1.0f : 0.0f;
  return m;
}

// The rows go in blocks of this many vectors (128 rows): a block's inputs and gradients stay
// in the first-level cache, so that each product runs over them with its operands in
// registers or as memory operands, not as a load and a store of a running sum per row.
constexpr int kBlockVectors = 8;
constexpr long kBlockRows = 16 * kBlockVectors;

// Channel rows [channels][rp] from p: the rows r .. r + kBlockRows of each requested ahead of
// use. A sweep reads or writes 20-50 such rows at once, more streams than the hardware's
// prefetchers follow, and a task's rows (a few MB) are past the second-level cache.
[[gnu::always_inline]] inline void prefetch_rows(const float* p, int channels, long rp, long r,
                                                 bool write) {
  if (!p || r >= rp) return;
  for (int c = 0; c < channels; ++c)
    for (long i = 0; i < kBlockRows && r + i < rp; i += 16) {
      if (write)
        __builtin_prefetch(p + c * rp + r + i, 1, 3);
      else
        __builtin_prefetch(p + c * rp + r + i, 0, 3);
    }
}

// One layer's GroupNorm, folded as fold_norm does: a = relu(h * scale + shift).
struct LayerNorm {
  float mean{0}, rstd{0};
  std::vector<float> scale, shift;
};

// A layer's rows before their GroupNorm [out][rp], stored, or formed again where they are
// loaded: h[c] = b[c] + sum_j w[c][j] in[j] for a stack's first layer, whose one or three
// input channels (the density, the offsets) are cheaper to read than its 16 or 8 outputs.
struct Rows {
  const float* h{nullptr};  ///< stored [out][rp], or null: formed from in, w and b
  const float* in{nullptr};
  int n_in{0};
  const float *w{nullptr}, *b{nullptr};
  static Rows stored(const float* rows) { return {rows, nullptr, 0, nullptr, nullptr}; }
  [[gnu::always_inline]] v16 load(int c, long r, long rp) const {
    if (h) return simd::load<v16>(h + c * rp + r);
    v16 acc = v16{} + b[c];
    for (int j = 0; j < n_in; ++j) acc += w[c * n_in + j] * simd::load<v16>(in + j * rp + r);
    return acc;
  }
  /// The rows r .. r + kBlockRows of what load reads, ahead of use (prefetch_rows).
  [[gnu::always_inline]] void prefetch(int channels, long r, long rp) const {
    if (h)
      prefetch_rows(h, channels, rp, r, false);
    else
      prefetch_rows(in, n_in, rp, r, false);
  }
  [[gnu::always_inline]] float at(int c, long r, long rp) const {
    if (h) return h[c * rp + r];
    float acc = b[c];
    for (int j = 0; j < n_in; ++j) acc += w[c * n_in + j] * in[j * rp + r];
    return acc;
  }
};

// h[o][r] = b[o] + sum_i w[o][i] x[i][r] (w as stored [out][in]), the input x given before
// its GroupNorm-ReLU where `in_norm` is given (then applied as it is loaded); and per channel
// the sums of (h - shift) and of its squares over the R real rows (shift: the channel's first
// row, so that a mean large against the spread costs no precision), in double.
template <int IN>
[[gnu::always_inline]] inline void conv_sweep_fixed(const Rows& x, const LayerNorm* in_norm,
                                                    long rp, long R, int in, int out,
                                                    const float* w, const float* b, float* h,
                                                    double* s1, double* s2, float* first) {
  const int n_in = IN > 0 ? IN : in;
  for (int o = 0; o < out; ++o) {
    // The first row's value: the channel's shift.
    float acc = b[o];
    for (int i = 0; i < n_in; ++i) {
      const float v =
          in_norm ? std::max(0.0f, x.at(i, 0, rp) * in_norm->scale[static_cast<std::size_t>(i)] +
                                       in_norm->shift[static_cast<std::size_t>(i)])
                  : x.at(i, 0, rp);
      acc += w[o * n_in + i] * v;
    }
    first[o] = acc;
  }
  // Per-lane float sums [out][2][16], added to once a block and flushed to double every
  // kFlushVectors (a sum across the lanes is 16 dependent additions).
  thread_local std::vector<float> block, lanes;
  float* xb = sized(block, static_cast<std::size_t>(n_in) * kBlockRows);
  lanes.assign(static_cast<std::size_t>(out) * 32, 0.0f);
  float* part = lanes.data();
  long since = 0;
  for (long r0 = 0; r0 < rp; r0 += kBlockRows) {
    const int nv = static_cast<int>(std::min<long>(kBlockVectors, (rp - r0) / 16));
    const bool full = r0 + 16 * nv <= R;
    x.prefetch(n_in, r0 + kBlockRows, rp);
    prefetch_rows(h, out, rp, r0 + kBlockRows, true);
    // Rows formed again are a layer's output, so they always come with its GroupNorm.
    const float* src = x.h + r0;
    long stride = rp;
    if (in_norm) {
      for (int i = 0; i < n_in; ++i)
        for (int v = 0; v < nv; ++v)
          simd::store(
              xb + i * kBlockRows + 16 * v,
              simd::relu(x.load(i, r0 + 16 * v, rp) * in_norm->scale[i] + in_norm->shift[i]));
      src = xb;
      stride = kBlockRows;
    }
    for (int o = 0; o < out; ++o) {
      v16 q1 = {}, q2 = {};
      for (int v = 0; v < nv; ++v) {
        v16 acc = v16{} + b[o];
        for (int i = 0; i < n_in; ++i)
          acc += w[o * n_in + i] * simd::load<v16>(src + i * stride + 16 * v);
        if (h) simd::store(h + o * rp + r0 + 16 * v, acc);
        v16 d = acc - first[o];
        if (!full) d *= real_rows(r0 + 16 * v, R);
        q1 += d;
        q2 += d * d;
      }
      float* po = part + 32 * o;
      simd::store(po, simd::load<v16>(po) + q1);
      simd::store(po + 16, simd::load<v16>(po + 16) + q2);
    }
    since += nv;
    if (since >= kFlushVectors || r0 + kBlockRows >= rp) {
      for (int o = 0; o < out; ++o) {
        float* po = part + 32 * o;
        s1[o] += simd::hsum(simd::load<v16>(po));
        s2[o] += simd::hsum(simd::load<v16>(po + 16));
        std::fill(po, po + 32, 0.0f);
      }
      since = 0;
    }
  }
}

TG_VECTOR_CLONES void conv_sweep(const Rows& x, const LayerNorm* in_norm, long rp, long R, int in,
                                 int out, const float* w, const float* b, float* h, double* s1,
                                 double* s2, float* first) {
  switch (in) {
    case 1:
      return conv_sweep_fixed<1>(x, in_norm, rp, R, in, out, w, b, h, s1, s2, first);
    case 3:
      return conv_sweep_fixed<3>(x, in_norm, rp, R, in, out, w, b, h, s1, s2, first);
    case 8:
      return conv_sweep_fixed<8>(x, in_norm, rp, R, in, out, w, b, h, s1, s2, first);
    case 16:
      return conv_sweep_fixed<16>(x, in_norm, rp, R, in, out, w, b, h, s1, s2, first);
    default:
      return conv_sweep_fixed<0>(x, in_norm, rp, R, in, out, w, b, h, s1, s2, first);
  }
}

// The GroupNorm sums of a layer given g = d loss / d a [out][rp] (padded rows zero): per
// channel dgamma = sum gz xh and dbeta = sum gz, gz the gradient past the ReLU.
TG_VECTOR_CLONES void norm_sums_sweep(const float* h, const float* g, long rp, int out,
                                      const LayerNorm& n, const float* gamma, const float* beta,
                                      double* dgamma, double* dbeta) {
  for (int c = 0; c < out; ++c) {
    const float* hr = h + c * rp;
    const float* gr = g + c * rp;
    v16 sg = {}, sb = {};
    double dsg = 0, dsb = 0;
    long since = 0;
    for (long r = 0; r < rp; r += 16) {
      const v16 xh = (simd::load<v16>(hr + r) - n.mean) * n.rstd;
      const v16 gz = xh * gamma[c] + beta[c] > v16{} ? simd::load<v16>(gr + r) : v16{};
      sg += gz * xh;
      sb += gz;
      if (++since == kFlushVectors) {
        dsg += simd::hsum(sg);
        dsb += simd::hsum(sb);
        sg = sb = v16{};
        since = 0;
      }
    }
    dgamma[c] = dsg + simd::hsum(sg);
    dbeta[c] = dsb + simd::hsum(sb);
  }
}

// One layer's backward in one sweep, given g = d loss / d a [out][rp] (padded rows zero) and
// the layer's dgamma/dbeta sums: gh = d loss / d h = rstd (gamma gz - m1 - xh m2) per row;
// dw[o][i] = sum gh[o] x[i] and db[o] = sum gh[o] (x the layer's input after its previous
// layer's GroupNorm-ReLU, recomputed); where gin is given, gin = w^T gh [in][rp] (padded rows
// zero) and the previous layer's sums from it (prev_dgamma, prev_dbeta). dw runs per block as
// four inputs at a time against one output's row of gh, in registers.
template <int IN>
[[gnu::always_inline]] inline void layer_backward_sweep_fixed(
    const Rows& h, const float* g, const Rows& x, const LayerNorm* in_norm, const float* in_gamma,
    const float* in_beta, long rp, long R, int in, int out, const float* w, const float* gamma,
    const float* beta, const LayerNorm& n, float m1, float m2, double* dw, double* db, float* gin,
    double* prev_dgamma, double* prev_dbeta) {
  const int n_in = IN > 0 ? IN : in;
  // Per-lane partial sums of dw [out][in] and then db [out], 16 floats each, flushed to double
  // every kFlushVectors; the block's inputs [in][128] and gradients gh [out][128].
  thread_local std::vector<float> part, block_x, block_g;
  part.assign(static_cast<std::size_t>(out) * (n_in + 1) * 16, 0.0f);
  float* xb = sized(block_x, static_cast<std::size_t>(n_in) * kBlockRows);
  float* gb = sized(block_g, static_cast<std::size_t>(out) * kBlockRows);
  v16 pg[kMaxStackChannels], pb[kMaxStackChannels];  // the previous layer's sums
  for (int i = 0; i < n_in; ++i) pg[i] = pb[i] = v16{};
  long since = 0;
  for (long r0 = 0; r0 < rp; r0 += kBlockRows) {
    const int nv = static_cast<int>(std::min<long>(kBlockVectors, (rp - r0) / 16));
    const bool full = r0 + 16 * nv <= R;
    x.prefetch(n_in, r0 + kBlockRows, rp);
    h.prefetch(out, r0 + kBlockRows, rp);
    prefetch_rows(g, out, rp, r0 + kBlockRows, false);
    prefetch_rows(gin, n_in, rp, r0 + kBlockRows, true);
    for (int v = 0; v < nv; ++v) {
      const long r = r0 + 16 * v;
      v16 gi[IN > 0 ? IN : kMaxStackChannels];
      v16 xs[IN > 0 ? IN : kMaxStackChannels];  // the input rows before their GroupNorm
      for (int i = 0; i < n_in; ++i) {
        v16 xv = x.load(i, r, rp);
        xs[i] = xv;
        if (in_norm) xv = simd::relu(xv * in_norm->scale[i] + in_norm->shift[i]);
        simd::store(xb + i * kBlockRows + 16 * v, xv);
        gi[i] = v16{};
      }
      for (int o = 0; o < out; ++o) {
        const v16 xh = (h.load(o, r, rp) - n.mean) * n.rstd;
        const v16 gz = xh * gamma[o] + beta[o] > v16{} ? simd::load<v16>(g + o * rp + r) : v16{};
        v16 gh = n.rstd * (gz * gamma[o] - m1 - xh * m2);
        if (!full) gh *= real_rows(r, R);
        simd::store(gb + o * kBlockRows + 16 * v, gh);
        for (int i = 0; i < n_in; ++i) gi[i] += w[o * n_in + i] * gh;
      }
      if (gin)
        for (int i = 0; i < n_in; ++i) {
          simd::store(gin + i * rp + r, gi[i]);
          const v16 xh = (xs[i] - in_norm->mean) * in_norm->rstd;
          const v16 gz = xh * in_gamma[i] + in_beta[i] > v16{} ? gi[i] : v16{};
          pg[i] += gz * xh;
          pb[i] += gz;
        }
    }
    for (int o = 0; o < out; ++o) {
      const float* go = gb + o * kBlockRows;
      float* po = part.data() + static_cast<std::size_t>(o) * (n_in + 1) * 16;
      int i = 0;
      for (; i + 4 <= n_in; i += 4) {
        v16 acc[4] = {};
        for (int v = 0; v < nv; ++v) {
          const v16 gv = simd::load<v16>(go + 16 * v);
          for (int j = 0; j < 4; ++j)
            acc[j] += gv * simd::load<v16>(xb + (i + j) * kBlockRows + 16 * v);
        }
        for (int j = 0; j < 4; ++j)
          simd::store(po + 16 * (i + j), simd::load<v16>(po + 16 * (i + j)) + acc[j]);
      }
      for (; i < n_in; ++i) {
        v16 acc = {};
        for (int v = 0; v < nv; ++v)
          acc += simd::load<v16>(go + 16 * v) * simd::load<v16>(xb + i * kBlockRows + 16 * v);
        simd::store(po + 16 * i, simd::load<v16>(po + 16 * i) + acc);
      }
      v16 acc = {};
      for (int v = 0; v < nv; ++v) acc += simd::load<v16>(go + 16 * v);
      simd::store(po + 16 * n_in, simd::load<v16>(po + 16 * n_in) + acc);
    }
    since += nv;
    if (since >= kFlushVectors || r0 + kBlockRows >= rp) {
      for (int o = 0; o < out; ++o) {
        float* po = part.data() + static_cast<std::size_t>(o) * (n_in + 1) * 16;
        for (int i = 0; i < n_in; ++i) dw[o * n_in + i] += simd::hsum(simd::load<v16>(po + 16 * i));
        db[o] += simd::hsum(simd::load<v16>(po + 16 * n_in));
        std::fill(po, po + (n_in + 1) * 16, 0.0f);
      }
      if (gin)
        for (int i = 0; i < n_in; ++i) {
          prev_dgamma[i] += simd::hsum(pg[i]);
          prev_dbeta[i] += simd::hsum(pb[i]);
          pg[i] = pb[i] = v16{};
        }
      since = 0;
    }
  }
}

TG_VECTOR_CLONES void layer_backward_sweep(const Rows& h, const float* g, const Rows& x,
                                           const LayerNorm* in_norm, const float* in_gamma,
                                           const float* in_beta, long rp, long R, int in, int out,
                                           const float* w, const float* gamma, const float* beta,
                                           const LayerNorm& n, float m1, float m2, double* dw,
                                           double* db, float* gin, double* prev_dgamma,
                                           double* prev_dbeta) {
#define TG_LAYER_BACKWARD(IN)                                                                   \
  layer_backward_sweep_fixed<IN>(h, g, x, in_norm, in_gamma, in_beta, rp, R, in, out, w, gamma, \
                                 beta, n, m1, m2, dw, db, gin, prev_dgamma, prev_dbeta)
  switch (in) {
    case 1:
      return TG_LAYER_BACKWARD(1);
    case 3:
      return TG_LAYER_BACKWARD(3);
    case 8:
      return TG_LAYER_BACKWARD(8);
    case 16:
      return TG_LAYER_BACKWARD(16);
    default:
      return TG_LAYER_BACKWARD(0);
  }
#undef TG_LAYER_BACKWARD
}

// One stack's state as the backward needs it: per layer the rows before their GroupNorm h
// [out][rp] (not the first layer's where it is formed again: first_formed) and the GroupNorm.
struct StackState {
  std::vector<std::vector<float>> h;
  std::vector<LayerNorm> norm;
};

// A stack's output a = relu(GroupNorm(h)) of its last layer, applied where it is loaded (it
// was a stored [out][rp] copy, written and read once each way).
struct StackOutput {
  const float *h, *scale, *shift;
  explicit StackOutput(const StackState& st)
      : h(st.h.back().data()),
        scale(st.norm.back().scale.data()),
        shift(st.norm.back().shift.data()) {}
  [[gnu::always_inline]] v16 load(int c, long r, long rp) const {
    return simd::relu(simd::load<v16>(h + c * rp + r) * scale[c] + shift[c]);
  }
  [[gnu::always_inline]] float at(int c, long r, long rp) const {
    return std::max(0.0f, h[c * rp + r] * scale[c] + shift[c]);
  }
};

// Whether a stack's first layer's rows are formed again where they are loaded, not stored:
// where its input is at most three channels and a later layer reads them (the last layer's
// rows are read by every sweep of the output, so they stay stored).
bool first_formed(const std::vector<FusedStackLayer>& layers) {
  return layers.size() >= 2 && layers[0].in <= 3;
}

// Layer l's rows before their GroupNorm, x the stack's input [in][rp].
Rows layer_rows(const std::vector<FusedStackLayer>& layers, const StackState& st, const float* x,
                std::size_t l) {
  if (l == 0 && first_formed(layers))
    return {nullptr, x, layers[0].in, layers[0].weight, layers[0].bias};
  return Rows::stored(st.h[l].data());
}

// Runs `layers` over x [layers[0].in][rp]; the result is StackOutput(st).
void stack_forward(const std::vector<FusedStackLayer>& layers, const float* x, long R, long rp,
                   StackState& st) {
  st.h.resize(layers.size());
  st.norm.resize(layers.size());
  for (std::size_t l = 0; l < layers.size(); ++l) {
    const FusedStackLayer& L = layers[l];
    // The first layer's rows only summed where they are formed again (first_formed).
    float* h = l == 0 && first_formed(layers)
                   ? nullptr
                   : sized(st.h[l], static_cast<std::size_t>(rp) * L.out);
    double s1[kMaxStackChannels] = {}, s2[kMaxStackChannels] = {};
    float first[kMaxStackChannels];
    const Rows in = l == 0 ? Rows::stored(x) : layer_rows(layers, st, x, l - 1);
    conv_sweep(in, l == 0 ? nullptr : &st.norm[l - 1], rp, R, L.in, L.out, L.weight, L.bias, h, s1,
               s2, first);
    // GroupNorm(1): the channels' means and variances combined (equal counts: the total
    // variance is the mean of theirs plus the variance of their means).
    double means[kMaxStackChannels], sum_mean = 0, sum_var = 0;
    for (int c = 0; c < L.out; ++c) {
      const double d = s1[c] / static_cast<double>(R);
      means[c] = first[c] + d;
      sum_mean += means[c];
      sum_var += std::max(0.0, s2[c] / static_cast<double>(R) - d * d);
    }
    const double mean = sum_mean / L.out;
    double between = 0;
    for (int c = 0; c < L.out; ++c) between += (means[c] - mean) * (means[c] - mean);
    const double var = (sum_var + between) / L.out;
    LayerNorm& n = st.norm[l];
    n.mean = static_cast<float>(mean);
    n.rstd = static_cast<float>(1.0 / std::sqrt(var + kNormEpsilon));
    n.scale.resize(static_cast<std::size_t>(L.out));
    n.shift.resize(static_cast<std::size_t>(L.out));
    fold_norm(mean, var, L.gamma, L.beta, L.out, n.scale.data(), n.shift.data());
  }
}

// Given g = d loss / d (the stack's output) [out][rp] with zero padded rows (overwritten),
// writes each layer's parameter gradients (4 pointers per layer: weight, bias, gamma, beta).
void stack_backward(const std::vector<FusedStackLayer>& layers, const float* x, long R, long rp,
                    const StackState& st, std::vector<float>& ga, std::vector<float>& gb,
                    const std::vector<float*>& grads) {
  std::size_t l = layers.size() - 1;
  double dgamma[kMaxStackChannels], dbeta[kMaxStackChannels];
  norm_sums_sweep(st.h[l].data(), ga.data(), rp, layers[l].out, st.norm[l], layers[l].gamma,
                  layers[l].beta, dgamma, dbeta);
  for (;; --l) {
    const FusedStackLayer& L = layers[l];
    float* const* gp = grads.data() + 4 * l;
    const double n = static_cast<double>(R) * L.out;
    double s1 = 0, s2 = 0;
    for (int c = 0; c < L.out; ++c) {
      gp[2][c] = static_cast<float>(dgamma[c]);
      gp[3][c] = static_cast<float>(dbeta[c]);
      s1 += L.gamma[c] * dbeta[c];
      s2 += L.gamma[c] * dgamma[c];
    }
    double dw[kMaxStackChannels * kMaxStackChannels] = {}, db[kMaxStackChannels] = {},
                                  prev_dgamma[kMaxStackChannels] = {},
                                  prev_dbeta[kMaxStackChannels] = {};
    const bool below = l > 0;
    float* gin = below ? sized(gb, static_cast<std::size_t>(rp) * L.in) : nullptr;
    layer_backward_sweep(layer_rows(layers, st, x, l), ga.data(),
                         below ? layer_rows(layers, st, x, l - 1) : Rows::stored(x),
                         below ? &st.norm[l - 1] : nullptr, below ? layers[l - 1].gamma : nullptr,
                         below ? layers[l - 1].beta : nullptr, rp, R, L.in, L.out, L.weight,
                         L.gamma, L.beta, st.norm[l], static_cast<float>(s1 / n),
                         static_cast<float>(s2 / n), dw, db, gin, prev_dgamma, prev_dbeta);
    for (int i = 0; i < L.out * L.in; ++i) gp[0][i] = static_cast<float>(dw[i]);
    for (int o = 0; o < L.out; ++o) gp[1][o] = static_cast<float>(db[o]);
    if (!below) break;
    std::swap(ga, gb);
    std::copy(prev_dgamma, prev_dgamma + layers[l - 1].out, dgamma);
    std::copy(prev_dbeta, prev_dbeta + layers[l - 1].out, dbeta);
  }
}

// One centre's weights' gradient gw[k][:] = sum_c f[k][c] g[c][:] (f [K][C], g [C][W], gw
// [K][W]): eight rows at a time, eight independent chains over the channels.
template <typename V, int W>
[[gnu::always_inline]] inline void centre_weights_grad(const float* f, const float* g, int K, int C,
                                                       float* gw) {
  int k = 0;
  for (; k + 8 <= K; k += 8) {
    V acc[8] = {};
    for (int c = 0; c < C; ++c) {
      const V gc = simd::load<V>(g + c * W);
      for (int j = 0; j < 8; ++j) acc[j] += f[(k + j) * C + c] * gc;
    }
    for (int j = 0; j < 8; ++j) simd::store(gw + (k + j) * W, acc[j]);
  }
  for (; k < K; ++k) {
    V acc = {};
    for (int c = 0; c < C; ++c) acc += f[k * C + c] * simd::load<V>(g + c * W);
    simd::store(gw + k * W, acc);
  }
}

// The aggregation's gradients for one task's S centres (fused.cpp's aggregate_backward, the
// same sums in the same order, with the accumulators in registers): gf[k][c] = sum_w wt[k][w]
// g[c][w] and gw[k][w] = sum_c f[k][c] g[c][w] per centre, f [K][C], wt [K][W], g [C][W].
// The loop it replaces stored gf's row once per weight and ran gw's sum as one dependent chain
// of C multiply-adds.
template <typename V, int WV>
[[gnu::always_inline]] inline void centre_backward(const float* f, const float* wt, const float* g,
                                                   const float* gt, float* gf, float* gw, int K,
                                                   int C) {
  constexpr int kW = WV;
  // gf: two rows of 32 channels at a time (8 accumulators), the W weights inside.
  int k = 0;
  for (; k + 2 <= K; k += 2) {
    const float* w0 = wt + k * kW;
    const float* w1 = w0 + kW;
    int c = 0;
    for (; c + 32 <= C; c += 32) {
      v16 a0 = {}, a1 = {}, b0 = {}, b1 = {};
      for (int w = 0; w < kW; ++w) {
        const v16 r0 = simd::load<v16>(gt + w * C + c), r1 = simd::load<v16>(gt + w * C + c + 16);
        a0 += w0[w] * r0;
        a1 += w0[w] * r1;
        b0 += w1[w] * r0;
        b1 += w1[w] * r1;
      }
      simd::store(gf + k * C + c, a0);
      simd::store(gf + k * C + c + 16, a1);
      simd::store(gf + (k + 1) * C + c, b0);
      simd::store(gf + (k + 1) * C + c + 16, b1);
    }
    for (; c < C; ++c) {
      float a = 0, b = 0;
      for (int w = 0; w < kW; ++w) {
        a += w0[w] * gt[w * C + c];
        b += w1[w] * gt[w * C + c];
      }
      gf[k * C + c] = a;
      gf[(k + 1) * C + c] = b;
    }
  }
  for (; k < K; ++k)
    for (int c = 0; c < C; ++c) {
      float a = 0;
      for (int w = 0; w < kW; ++w) a += wt[k * kW + w] * gt[w * C + c];
      gf[k * C + c] = a;
    }
  centre_weights_grad<V, kW>(f, g, K, C, gw);
}

TG_VECTOR_CLONES void level_aggregate_backward(const float* f, const float* wt, const float* g,
                                               float* gf, float* gw, int S, int K, int C, int W) {
  if (W != 8 && W != 16) return aggregate_backward(f, wt, g, gf, gw, 0, S, K, C, W);
  thread_local std::vector<float> gtv;  // g[n] transposed: [W][C]
  float* gt = sized(gtv, static_cast<std::size_t>(C) * W);
  for (long n = 0; n < S; ++n) {
    const float* gn = g + n * C * W;
    for (int c = 0; c < C; ++c)
      for (int w = 0; w < W; ++w) gt[w * C + c] = gn[c * W + w];
    const long fo = n * K * C, wo = n * K * W;
    if (W == 16)
      centre_backward<v16, 16>(f + fo, wt + wo, gn, gt, gf + fo, gw + wo, K, C);
    else
      centre_backward<simd::v8, 8>(f + fo, wt + wo, gn, gt, gf + fo, gw + wo, K, C);
  }
}

// wt[r][w] = wn[w][r] * d[r]: given gwt = d loss / d wt [R][W], WeightNet's output gradient
// ga [W][RP] and DensityNet's gd [RP] (rows < R written). Blocks of rows go channel-major
// first, so that both run as unit-stride vector loops (row by row, wn and ga were read and
// written a channel apart: 8 % of a `reference` step as scalar code). gd sums over w in
// the same order as before.
TG_VECTOR_CLONES void weights_backward(const float* gwt, const StackOutput& wn,
                                       const StackOutput& d, long R, long RP, int W, float* ga,
                                       float* gd) {
  long r = 0;
  // W = 16: 16 rows at a time through a register transpose (as density_scaled_weights).
  if (W == 16)
    for (; r + 16 <= R; r += 16) {
      v16 x[16];
      for (int i = 0; i < 16; ++i) x[i] = simd::load<v16>(gwt + (r + i) * 16);
      simd::transpose16(x);
      const v16 dv = d.load(0, r, RP);
      v16 acc = {};
      for (int w = 0; w < 16; ++w) {
        simd::store(ga + w * RP + r, x[w] * dv);
        acc += x[w] * wn.load(w, r, RP);
      }
      simd::store(gd + r, acc);
    }
  constexpr long kBlock = 256;
  thread_local std::vector<float> tv;
  float* t = sized(tv, static_cast<std::size_t>(W + 1) * kBlock);
  float* db = t + static_cast<long>(W) * kBlock;  // the block's density scale
  for (long r0 = r; r0 < R; r0 += kBlock) {
    const long n = std::min(kBlock, R - r0);
    for (long i = 0; i < n; ++i)
      for (int w = 0; w < W; ++w) t[w * kBlock + i] = gwt[(r0 + i) * W + w];
    for (long i = 0; i < n; ++i) db[i] = d.at(0, r0 + i, RP);
    float* gdb = gd + r0;
    for (long i = 0; i < n; ++i) gdb[i] = 0.0f;
    for (int w = 0; w < W; ++w) {
      const float* tw = t + w * kBlock;
      float* gaw = ga + w * RP + r0;
      for (long i = 0; i < n; ++i) {
        gaw[i] = tw[i] * db[i];
        gdb[i] += tw[i] * wn.at(w, r0 + i, RP);
      }
    }
  }
}

// The per-centre kernels: the grouped rows z[r] = pp[index[r]] + offsets[r] . w0[:, 0:3] and
// their GroupNorm-ReLU f are formed in registers, centre by centre, as the inference kernel
// does, forward and backward; neither [S*K, C] tensor, nor their gradients, is written (in
// the row-by-row path those passes were two fifths of a `reference` step). They take whole
// vectors of channels and W of 8 or 16; other widths run the row-by-row path.
bool per_centre(const FusedLevelTask& t) { return t.C % 16 == 0 && (t.W == 16 || t.W == 8); }

// The offsets' columns of w0, input-major: wo[j][c] = w0[c][j], j < 3.
void offset_weights(const FusedLevelTask& t, float* wo) {
  const int ld = 3 + t.cin;
  for (int j = 0; j < 3; ++j)
    for (int c = 0; c < t.C; ++c) wo[j * t.C + c] = t.w0[c * ld + j];
}

// 16 channels of one grouped row, from its point's row `src` and its offset `o`.
[[gnu::always_inline]] inline v16 grouped_row(const float* src, const float* o, const float* wo,
                                              int C, int c) {
  return simd::load<v16>(src + c) + o[0] * simd::load<v16>(wo + c) +
         o[1] * simd::load<v16>(wo + C + c) + o[2] * simd::load<v16>(wo + 2 * C + c);
}

// What a task's grouping gives both directions' GroupNorm of the grouped rows (in double),
// summed once in the forward and kept for the backward (after the mean and the variance in
// the task's saved doubles): over all rows, the offsets' sum and second moments; per input
// point, how often it is gathered and the sum of its rows' offsets [N][4].
constexpr long kSavedTotal = 2, kSavedMoment = 5, kSavedPoint = 14;

struct GroupGeometry {
  const double *total, *moment, *point;  ///< [3], [3][3], [N][4]
  explicit GroupGeometry(const double* saved)
      : total(saved + kSavedTotal), moment(saved + kSavedMoment), point(saved + kSavedPoint) {}
};

void group_geometry(const FusedLevelTask& t, double* saved) {
  const long R = static_cast<long>(t.S) * t.K;
  double* point = saved + kSavedPoint;
  std::fill(point, point + 4L * t.N, 0.0);
  double total[3] = {}, moment[6] = {};
  for (long r = 0; r < R; ++r) {
    double* p = point + 4 * (t.index[r] - t.index_base);
    const double o0 = t.offsets[3 * r], o1 = t.offsets[3 * r + 1], o2 = t.offsets[3 * r + 2];
    p[0] += 1.0;
    p[1] += o0;
    p[2] += o1;
    p[3] += o2;
    total[0] += o0;
    total[1] += o1;
    total[2] += o2;
    moment[0] += o0 * o0;
    moment[1] += o0 * o1;
    moment[2] += o0 * o2;
    moment[3] += o1 * o1;
    moment[4] += o1 * o2;
    moment[5] += o2 * o2;
  }
  const int at[3][3] = {{0, 1, 2}, {1, 3, 4}, {2, 4, 5}};
  for (int i = 0; i < 3; ++i) {
    saved[kSavedTotal + i] = total[i];
    for (int j = 0; j < 3; ++j) saved[kSavedMoment + 3 * i + j] = moment[at[i][j]];
  }
}

// GroupNorm(1, C)'s mean and variance of the grouped rows z[r] = pp[n] + o[r] . wo, without
// forming them (O(N C), as the inference kernel's): with p = pp - mean,
// sum_r |z[r] - mean|^2 = sum_n uses[n] |p[n]|^2 + 2 sum_n p[n] . (offsets[n] wo)
//                       + sum_ij moment[i][j] (wo_i . wo_j), in double.
TG_VECTOR_CLONES void grouped_mean_var(const FusedLevelTask& t, const float* pp, const float* wo,
                                       const GroupGeometry& geo, double& mean, double& var) {
  using simd::v8d;
  const int N = t.N, C = t.C;  // C: whole vectors (per_centre)
  const double n = static_cast<double>(t.S) * t.K * C;
  double total = 0;
  for (int j = 0; j < 3; ++j) total += geo.total[j] * simd::sum_widened(wo + j * C, C);
  for (int p = 0; p < N; ++p) {
    const double u = geo.point[4 * p];
    if (u != 0.0) total += u * simd::sum_widened(pp + static_cast<long>(p) * C, C);
  }
  mean = total / n;
  v8d q = {};
  for (int p = 0; p < N; ++p) {
    const double* g = geo.point + 4 * p;
    if (g[0] == 0.0) continue;
    const float* row = pp + static_cast<long>(p) * C;
    v8d s2 = {}, d0 = {}, d1 = {}, d2 = {};
    for (int c = 0; c < C; c += 8) {
      const v8d d = simd::load_widened(row + c) - mean;
      s2 += d * d;
      d0 += d * simd::load_widened(wo + c);
      d1 += d * simd::load_widened(wo + C + c);
      d2 += d * simd::load_widened(wo + 2 * C + c);
    }
    q += g[0] * s2 + 2.0 * (g[1] * d0 + g[2] * d1 + g[3] * d2);
  }
  double qs = simd::hsum_d(q);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      v8d gram = {};
      for (int c = 0; c < C; c += 8)
        gram += simd::load_widened(wo + i * C + c) * simd::load_widened(wo + j * C + c);
      qs += geo.moment[3 * i + j] * simd::hsum_d(gram);
    }
  var = std::max(0.0, qs) / n;
}

// One centre's f rows [K][C] into `f`.
[[gnu::always_inline]] inline void centre_rows(const float* pp, const std::int64_t* idx,
                                               std::int64_t base, const float* off, const float* wo,
                                               const float* scale, const float* shift, int K, int C,
                                               float* f) {
  for (int k = 0; k < K; ++k) {
    const float* src = pp + (idx[k] - base) * C;
    for (int c = 0; c < C; c += 16)
      simd::store(f + k * C + c,
                  simd::relu(grouped_row(src, off + 3 * k, wo, C, c) * simd::load<v16>(scale + c) +
                             simd::load<v16>(shift + c)));
  }
}

// The backward's next centre: its gathered point rows and their gradient rows, requested
// ahead of use. The gather's addresses follow the neighbour indices, so the hardware cannot
// predict them, and its first load of each row was the centre backward's costliest stall.
// (In the forward, whose centre loop has less work per row, it made sa1 and sa2 2-3 % slower.)
[[gnu::always_inline]] inline void prefetch_gathered(const float* pp, const float* G,
                                                     const std::int64_t* idx, std::int64_t base,
                                                     int K, int C) {
  for (int k = 0; k < K; ++k) {
    const long n = (idx[k] - base) * C;
    for (int c = 0; c < C; c += 16) {
      __builtin_prefetch(pp + n + c, 0, 3);
      __builtin_prefetch(G + n + c, 1, 3);
    }
  }
}

// One centre's aggregation out[c][w] = sum_k f[k][c] wt[k][w] (c-major, as the reference's
// view): 16 channels' accumulators of W lanes at a time, each f a broadcast operand.
template <typename V, int W>
[[gnu::always_inline]] inline void centre_aggregate(const float* f, const float* wt, int K, int C,
                                                    float* out) {
  for (int c0 = 0; c0 < C; c0 += 16) {
    V acc[16] = {};
    for (int k = 0; k < K; ++k) {
      const V wv = simd::load<V>(wt + k * W);
      const float* fr = f + k * C + c0;
#pragma GCC unroll 16
      for (int j = 0; j < 16; ++j) acc[j] += fr[j] * wv;
    }
    for (int j = 0; j < 16; ++j) simd::store(out + (c0 + j) * W, acc[j]);
  }
}

template <typename V, int W>
[[gnu::always_inline]] inline void centres_forward(const FusedLevelTask& t, const float* pp,
                                                   const float* wo, const float* scale,
                                                   const float* shift, const float* wt, float* f,
                                                   float* agg) {
  const int K = t.K, C = t.C;
  for (int s = 0; s < t.S; ++s) {
    const long base = static_cast<long>(s) * K;
    centre_rows(pp, t.index + base, t.index_base, t.offsets + 3 * base, wo, scale, shift, K, C, f);
    centre_aggregate<V, W>(f, wt + base * W, K, C, agg + static_cast<long>(s) * C * W);
  }
}

TG_VECTOR_CLONES void level_centres_forward(const FusedLevelTask& t, const float* pp,
                                            const float* wo, const float* scale, const float* shift,
                                            const float* wt, float* f, float* agg) {
  if (t.W == 16) return centres_forward<v16, 16>(t, pp, wo, scale, shift, wt, f, agg);
  centres_forward<simd::v8, 8>(t, pp, wo, scale, shift, wt, f, agg);
}

// The sums the backward's GroupNorm correction needs, per channel: dgamma = sum gz xh, dbeta
// = sum gz, and go[j] = sum gz offsets[j] (gz the gradient past the ReLU), in double.
struct RowSums {
  std::vector<double> dgamma, dbeta, go[3];
};

// The backward of one task's centres, given g = d loss / d agg [S][C][W]: gw = d loss / d wt
// [R][W] (written), and per point G[n] = sum of gz over the rows gathering n (added), and the
// RowSums. Per centre: g transposed [W][C], then per 16 channels the rows' gf = wt g^T (W
// broadcast multiply-adds), the ReLU's mask and the sums, with f kept for gw = f g.
template <typename V, int W>
[[gnu::always_inline]] inline void centres_backward(const FusedLevelTask& t, const float* pp,
                                                    const float* wo, const float* scale,
                                                    const float* shift, float mean, float rstd,
                                                    const float* wt, const float* g, float* gt,
                                                    float* f, float* part, float* gw, float* G,
                                                    RowSums& sums) {
  const int K = t.K, C = t.C;
  // Float sums per channel (part [5][C]), flushed to double every 64 rows or more.
  const int flush = std::max(1, 64 / K);
  std::fill(part, part + 5 * C, 0.0f);
  double* dst[5] = {sums.dgamma.data(), sums.dbeta.data(), sums.go[0].data(), sums.go[1].data(),
                    sums.go[2].data()};
  for (int s = 0; s < t.S; ++s) {
    const long base = static_cast<long>(s) * K;
    const std::int64_t* idx = t.index + base;
    const float* off = t.offsets + 3 * base;
    const float* wk = wt + base * W;
    const float* gs = g + static_cast<long>(s) * C * W;
    if (s + 1 < t.S) prefetch_gathered(pp, G, idx + K, t.index_base, K, C);
    if constexpr (W == 16) {
      for (int cb = 0; cb < C; cb += 16) {
        v16 r[16];
        for (int i = 0; i < 16; ++i) r[i] = simd::load<v16>(gs + (cb + i) * 16);
        simd::transpose16(r);
        for (int w = 0; w < 16; ++w) simd::store(gt + w * C + cb, r[w]);
      }
    } else {
      for (int c = 0; c < C; ++c)
        for (int w = 0; w < W; ++w) gt[w * C + c] = gs[c * W + w];
    }
    for (int cb = 0; cb < C; cb += 16) {
      v16 gtv[W];
      for (int w = 0; w < W; ++w) gtv[w] = simd::load<v16>(gt + w * C + cb);
      const v16 ga = simd::load<v16>(t.gamma0 + cb), be = simd::load<v16>(t.beta0 + cb);
      const v16 sc = simd::load<v16>(scale + cb), sh = simd::load<v16>(shift + cb);
      v16 dg = {}, db = {}, s0 = {}, s1 = {}, s2 = {};
      for (int k = 0; k < K; ++k) {
        const std::int64_t n = idx[k] - t.index_base;
        const float* o = off + 3 * k;
        const v16 z = grouped_row(pp + n * C, o, wo, C, cb);
        simd::store(f + k * C + cb, simd::relu(z * sc + sh));
        const v16 xh = (z - mean) * rstd;
        const v16 y = xh * ga + be;
        // Four independent chains of W / 4 (one chain of W multiply-adds waited on each).
        v16 gq[4] = {};
#pragma GCC unroll 16
        for (int w = 0; w < W; ++w) gq[w % 4] += wk[k * W + w] * gtv[w];
        const v16 gf = (gq[0] + gq[1]) + (gq[2] + gq[3]);
        const v16 gz = y > v16{} ? gf : v16{};
        dg += gz * xh;
        db += gz;
        s0 += gz * o[0];
        s1 += gz * o[1];
        s2 += gz * o[2];
        float* gn = G + n * C + cb;
        simd::store(gn, simd::load<v16>(gn) + gz);
      }
      const v16 acc[5] = {dg, db, s0, s1, s2};
      for (int j = 0; j < 5; ++j)
        simd::store(part + j * C + cb, simd::load<v16>(part + j * C + cb) + acc[j]);
    }
    if ((s + 1) % flush == 0 || s + 1 == t.S)
      for (int j = 0; j < 5; ++j)
        for (int c = 0; c < C; ++c) {
          dst[j][c] += part[j * C + c];
          part[j * C + c] = 0.0f;
        }
    centre_weights_grad<V, W>(f, gs, K, C, gw + base * W);
  }
}

TG_VECTOR_CLONES void level_centres_backward(const FusedLevelTask& t, const float* pp,
                                             const float* wo, const float* scale,
                                             const float* shift, float mean, float rstd,
                                             const float* wt, const float* g, float* gt, float* f,
                                             float* part, float* gw, float* G, RowSums& sums) {
  if (t.W == 16)
    return centres_backward<v16, 16>(t, pp, wo, scale, shift, mean, rstd, wt, g, gt, f, part, gw, G,
                                     sums);
  centres_backward<simd::v8, 8>(t, pp, wo, scale, shift, mean, rstd, wt, g, gt, f, part, gw, G,
                                sums);
}

struct Scratch {
  std::vector<float> z, f, weights, weights_grad, gweights, gf, ga, gb, gpp, stack_in;
  std::vector<float> wo, scale, shift, gt, part, G;
  std::vector<double> offsets_moment;
  RowSums sums;
  StackState density, weight;
};

// pp = x w0[:, 3:]^T + b0, one GEMM over the input points.
void point_rows(const FusedLevelTask& t, float* pp) {
  for (int n = 0; n < t.N; ++n) std::copy(t.b0, t.b0 + t.C, pp + static_cast<long>(n) * t.C);
  // B = w0[:, 3:]^T [cin][C]: the product runs along the channels.
  thread_local std::vector<float> wt;
  float* w = sized(wt, static_cast<std::size_t>(t.cin) * t.C);
  for (int c = 0; c < t.C; ++c)
    for (int j = 0; j < t.cin; ++j) w[j * t.C + c] = t.w0[c * (3 + t.cin) + 3 + j];
  gemm(t.N, t.C, t.cin, t.x, t.cin, 1, w, t.C, pp, t.C, true);
}

// The row stride of the channel-major stacks: R rounded up to whole vectors, and one vector
// more, as in the inference kernel: the sweeps touch every channel's row at once, and at a
// stride of a multiple of 4 KB (16,384 rows in `reference`) all of them would fall in one set
// of the first-level cache.
long padded_rows(long R) { return (R + 15) / 16 * 16 + 16; }

// wt[r][w] = wn[w][r] d[r]: WeightNet's output (channel-major, from its last rows) scaled by
// DensityNet's, row-major for the aggregation; W = 16 in 16 x 16 register transposes.
TG_VECTOR_CLONES void density_scaled_weights(const StackOutput& wn, const StackOutput& d, long R,
                                             long RP, int W, float* wt) {
  long r = 0;
  if (W == 16)
    for (; r + 16 <= R; r += 16) {
      const v16 dv = d.load(0, r, RP);
      v16 x[16];
      for (int w = 0; w < 16; ++w) x[w] = wn.load(w, r, RP) * dv;
      simd::transpose16(x);
      for (int i = 0; i < 16; ++i) simd::store(wt + (r + i) * 16, x[i]);
    }
  for (; r < R; ++r) {
    const float dr = d.at(0, r, RP);
    for (int w = 0; w < W; ++w) wt[r * W + w] = wn.at(w, r, RP) * dr;
  }
}

// Both stacks (channel-major) and the density-scaled weights [R][W] they give.
void stack_operands(const FusedLevelTask& t, Scratch& sc) {
  const long R = static_cast<long>(t.S) * t.K, RP = padded_rows(R);
  // Channel-major inputs: the density scale [1][RP], then the offsets [3][RP].
  float* in = sized(sc.stack_in, static_cast<std::size_t>(4) * RP);
  std::fill(in, in + 4 * RP, 0.0f);
  std::copy(t.density_scale, t.density_scale + R, in);
  for (long r = 0; r < R; ++r)
    for (int j = 0; j < 3; ++j) in[(1 + j) * RP + r] = t.offsets[3 * r + j];
  stack_forward(t.densitynet, in, R, RP, sc.density);
  stack_forward(t.weightnet, in + RP, R, RP, sc.weight);
  density_scaled_weights(StackOutput(sc.weight), StackOutput(sc.density), R, RP, t.W,
                         sized(sc.weights, static_cast<std::size_t>(R) * t.W));
}

// The row-by-row path's operands: the grouped rows z and f = relu(GroupNorm(z)), both [R][C];
// returns the level's GroupNorm stats.
void grouped_operands(const FusedLevelTask& t, const float* pp, Scratch& sc, float& mean,
                      float& rstd) {
  const long R = static_cast<long>(t.S) * t.K;
  float* z = sized(sc.z, static_cast<std::size_t>(R) * t.C);
  float* f = sized(sc.f, static_cast<std::size_t>(R) * t.C);
  grouped_rows(t, pp, z);
  norm_relu_forward(z, t.gamma0, t.beta0, f, &mean, &rstd, 0, 1, R, t.C, 1, true);
}

// The GroupNorm backward's correction, gz = rstd (gamma gz' - a1 - xh a2) per grouped row,
// summed without the rows: its sum over the rows gathering point n, gpp[n], and its products
// with the offsets (w0's offset columns) are affine in what centres_backward summed and in
// per-point sums of the geometry (uses, offsets, their second moments), since
// xh = rstd (pp[n] - mean + offsets . w0[:, 0:3]). In double.
TG_VECTOR_CLONES void grouped_correction(const FusedLevelTask& t, const float* pp, const float* wo,
                                         float mean, float rstd, const float* G,
                                         const RowSums& sums, const GroupGeometry& geo_sums,
                                         Scratch& sc, float* gpp, const FusedLevelGrads& g) {
  const int N = t.N, C = t.C, ld = 3 + t.cin;
  const long R = static_cast<long>(t.S) * t.K;
  const double* geo = geo_sums.point;
  const double* total = geo_sums.total;
  const double* moment = geo_sums.moment;
  const double n = static_cast<double>(R) * C;
  double s1 = 0, s2 = 0;
  for (int c = 0; c < C; ++c) {
    s1 += t.gamma0[c] * sums.dbeta[static_cast<std::size_t>(c)];
    s2 += t.gamma0[c] * sums.dgamma[static_cast<std::size_t>(c)];
    g.gamma0[c] = static_cast<float>(sums.dgamma[static_cast<std::size_t>(c)]);
    g.beta0[c] = static_cast<float>(sums.dbeta[static_cast<std::size_t>(c)]);
  }
  const double a1 = s1 / n, a2 = s2 / n, rs = rstd;
  // centred_offsets[j][c] = sum_n (pp[n][c] - mean) offsets[n][j]: with the moments, the
  // sum over the rows of xh[r][c] offsets[r][j]. Eight channels at a time in double (C is
  // whole vectors: per_centre).
  using simd::v8d;
  double* centred_offsets = sized(sc.offsets_moment, static_cast<std::size_t>(3) * C);
  std::fill(centred_offsets, centred_offsets + 3 * C, 0.0);
  for (int p = 0; p < N; ++p) {
    const double* q = geo + 4 * p;
    float* out = gpp + static_cast<long>(p) * C;
    if (q[0] == 0.0) {
      std::fill(out, out + C, 0.0f);
      continue;
    }
    const float* row = pp + static_cast<long>(p) * C;
    const float* gr = G + static_cast<long>(p) * C;
    for (int c = 0; c < C; c += 8) {
      const v8d centred = simd::load_widened(row + c) - static_cast<double>(mean);
      // The sum of xh over the rows that gather point p.
      const v8d xh_sum =
          rs * (q[0] * centred + q[1] * simd::load_widened(wo + c) +
                q[2] * simd::load_widened(wo + C + c) + q[3] * simd::load_widened(wo + 2 * C + c));
      simd::store_narrowed(
          out + c, rs * (simd::load_widened(t.gamma0 + c) * simd::load_widened(gr + c) - a1 * q[0] -
                         a2 * xh_sum));
      for (int j = 0; j < 3; ++j) {
        double* co = centred_offsets + j * C + c;
        simd::store_d(co, simd::load_d(co) + centred * q[1 + j]);
      }
    }
  }
  for (int c = 0; c < C; ++c)
    for (int j = 0; j < 3; ++j) {
      double m = centred_offsets[j * C + c];
      for (int i = 0; i < 3; ++i) m += wo[i * C + c] * moment[3 * i + j];
      const double xh_offsets = rs * m;  // sum_r xh[r][c] offsets[r][j]
      g.w0[c * ld + j] =
          static_cast<float>(rs * (t.gamma0[c] * sums.go[j][static_cast<std::size_t>(c)] -
                                   a1 * total[j] - a2 * xh_offsets));
    }
}

}  // namespace

long fused_level_saved_size(int N) { return kSavedPoint + 4L * N; }

void fused_level_forward(const FusedLevelTask& t, float* agg, float* pp, double* saved) {
  thread_local Scratch sc;
  point_rows(t, pp);
  stack_operands(t, sc);
  if (!per_centre(t)) {
    float mean = 0, rstd = 0;
    grouped_operands(t, pp, sc, mean, rstd);
    aggregate_forward(sc.f.data(), sc.weights.data(), agg, 0, t.S, t.K, t.C, t.W);
    // The row-by-row backward takes its statistics again from the rows it forms.
    saved[0] = mean;
    saved[1] = 0.0;
    return;
  }
  float* wo = sized(sc.wo, static_cast<std::size_t>(3) * t.C);
  offset_weights(t, wo);
  group_geometry(t, saved);
  grouped_mean_var(t, pp, wo, GroupGeometry(saved), saved[0], saved[1]);
  fold_norm(saved[0], saved[1], t.gamma0, t.beta0, t.C,
            sized(sc.scale, static_cast<std::size_t>(t.C)),
            sized(sc.shift, static_cast<std::size_t>(t.C)));
  level_centres_forward(t, pp, sc.wo.data(), sc.scale.data(), sc.shift.data(), sc.weights.data(),
                        sized(sc.f, static_cast<std::size_t>(t.K) * t.C), agg);
}

void fused_level_backward(const FusedLevelTask& t, const float* gagg, const float* pp,
                          const double* saved, const FusedLevelGrads& g) {
  thread_local Scratch sc;
  const long R = static_cast<long>(t.S) * t.K;
  const int C = t.C, W = t.W, ld = 3 + t.cin;
  stack_operands(t, sc);
  float* gwt = sized(sc.weights_grad, static_cast<std::size_t>(R) * W);
  float* gpp = sized(sc.gpp, static_cast<std::size_t>(t.N) * C);
  if (per_centre(t)) {
    offset_weights(t, sized(sc.wo, static_cast<std::size_t>(3) * C));
    fold_norm(saved[0], saved[1], t.gamma0, t.beta0, C,
              sized(sc.scale, static_cast<std::size_t>(C)),
              sized(sc.shift, static_cast<std::size_t>(C)));
    const auto mean = static_cast<float>(saved[0]);
    const auto rstd = static_cast<float>(1.0 / std::sqrt(saved[1] + kNormEpsilon));
    float* G = sized(sc.G, static_cast<std::size_t>(t.N) * C);
    std::fill(G, G + static_cast<long>(t.N) * C, 0.0f);
    for (auto* v :
         {&sc.sums.dgamma, &sc.sums.dbeta, &sc.sums.go[0], &sc.sums.go[1], &sc.sums.go[2]})
      v->assign(static_cast<std::size_t>(C), 0.0);
    level_centres_backward(t, pp, sc.wo.data(), sc.scale.data(), sc.shift.data(), mean, rstd,
                           sc.weights.data(), gagg, sized(sc.gt, static_cast<std::size_t>(C) * W),
                           sized(sc.f, static_cast<std::size_t>(t.K) * C),
                           sized(sc.part, static_cast<std::size_t>(5) * C), gwt, G, sc.sums);
    grouped_correction(t, pp, sc.wo.data(), mean, rstd, G, sc.sums, GroupGeometry(saved), sc, gpp,
                       g);
  } else {
    float mean = 0, rstd = 0;
    grouped_operands(t, pp, sc, mean, rstd);
    // The aggregation: the features' gradient gf [R][C] and the weights' [R][W].
    float* gf = sized(sc.gf, static_cast<std::size_t>(R) * C);
    level_aggregate_backward(sc.f.data(), sc.weights.data(), gagg, gf, gwt, t.S, t.K, C, W);
    // GroupNorm + ReLU of the grouped rows, in place: gf becomes d loss / d z.
    norm_relu_backward(sc.z.data(), gf, t.gamma0, t.beta0, &mean, &rstd, gf, g.gamma0, g.beta0, 0,
                       1, R, C, 1, true);
    // z = pp[index] + offsets . w0[:, 0:3]: the per-point rows' gradient and the offsets'
    // columns of w0, in one pass over gf.
    std::fill(gpp, gpp + static_cast<long>(t.N) * C, 0.0f);
    grouped_rows_backward(t, gf, gpp, g.w0);
  }
  column_sums(gpp, t.N, C, g.b0);
  gemm(C, t.cin, t.N, gpp, 1, C, t.x, t.cin, g.w0 + 3, ld, false);
  if (g.x) gemm(t.N, t.cin, C, gpp, C, 1, t.w0 + 3, ld, g.x, t.cin, false);
  // wt = wn * d: the weights' and the density's gradients (channel-major, padded rows zero),
  // then back through both stacks.
  const long RP = padded_rows(R);
  int widest = W;
  for (const auto* st : {&t.densitynet, &t.weightnet})
    for (const FusedStackLayer& L : *st) widest = std::max({widest, L.in, L.out});
  widest = std::max(widest, W + 1);
  float* ga = sized(sc.ga, static_cast<std::size_t>(RP) * widest);
  sized(sc.gb, static_cast<std::size_t>(RP) * widest);
  std::fill(ga, ga + RP * (W + 1), 0.0f);
  float* gd = ga + RP * W;  // DensityNet's gradient, after WeightNet's W channels
  weights_backward(gwt, StackOutput(sc.weight), StackOutput(sc.density), R, RP, W, ga, gd);
  // DensityNet's gradient moves to a buffer of its own: WeightNet's backward reuses ga.
  std::vector<float>& gdv = sc.gweights;
  sized(gdv, static_cast<std::size_t>(RP) * widest);
  std::copy(gd, gd + RP, gdv.data());
  const float* in = sc.stack_in.data();
  stack_backward(t.weightnet, in + RP, R, RP, sc.weight, sc.ga, sc.gb, g.weightnet);
  std::swap(sc.ga, sc.gweights);
  stack_backward(t.densitynet, in, R, RP, sc.density, sc.ga, sc.gb, g.densitynet);
}

void linear_forward(const float* x, long rows, int in, int out, const float* w, const float* wt,
                    const float* b, float* y) {
  for (long r = 0; r < rows; ++r) std::copy(b, b + out, y + r * out);
  if (wt)
    gemm(rows, out, in, x, in, 1, wt, out, y, out, true);
  else
    gemm_nt(rows, out, in, x, in, w, in, y, out, true);
}

void transpose_weight(const float* w, int out, int in, float* wt) {
  // 16 x 16 blocks: each block's rows and columns stay in a few cache lines.
  constexpr int kB = 16;
  for (int o0 = 0; o0 < out; o0 += kB)
    for (int i0 = 0; i0 < in; i0 += kB)
      for (int o = o0; o < std::min(out, o0 + kB); ++o)
        for (int i = i0; i < std::min(in, i0 + kB); ++i)
          wt[static_cast<long>(i) * out + o] = w[static_cast<long>(o) * in + i];
}

void linear_input_grad(const float* g, long rows, int in, int out, const float* w, float* gx) {
  gemm(rows, in, out, g, out, 1, w, in, gx, in, false);
}

void linear_weight_grad(const float* g, const float* x, long rows, int in, int out, int j0, int j1,
                        float* dw, float* db) {
  gemm(out, j1 - j0, rows, g, 1, out, x + j0, in, dw + j0, in, false);
  if (db) column_sums(g, rows, out, db);
}

TG_VECTOR_CLONES void adam_update(float* w, const float* g, float* m, float* v, long n, float b1,
                                  float b2, float a1, float a2, float sqrt_bc2, float eps,
                                  float step) {
  for (long i = 0; i < n; ++i) {
    m[i] = m[i] * b1 + a1 * g[i];
    v[i] = v[i] * b2 + a2 * g[i] * g[i];
    w[i] -= step * (m[i] / (std::sqrt(v[i]) / sqrt_bc2 + eps));
  }
}

}  // namespace tissueguard::policy::detail
