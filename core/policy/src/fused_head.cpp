// The head of the fused CPU path (fused.h): per member four GEMVs over rows of a few
// hundred floats and GroupNorm(1) over one row, in vector loops.
#include <algorithm>
#include <cmath>
#include <string>

#include "fused.h"
#include "simd.h"
#include "tissueguard/core/error.h"

namespace tissueguard::policy::detail {

namespace {

using simd::v16;

std::vector<float> parameter(const TensorMap& m, const std::string& name, std::size_t numel) {
  auto it = m.find(name);
  if (it == m.end()) throw ModelError("fused head: no parameter '" + name + "'");
  if (it->second.data.size() != numel)
    throw ModelError("fused head: parameter '" + name + "' has " +
                     std::to_string(it->second.data.size()) + " values, expected " +
                     std::to_string(numel));
  return it->second.data;
}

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

// GroupNorm(1, C) of one row of C values (statistics in double, two passes), then ReLU.
void norm_relu_row(float* y, int channels, const float* gamma, const float* beta) {
  double s = 0;
  for (int c = 0; c < channels; ++c) s += y[c];
  const double mean = s / channels;
  double q = 0;
  for (int c = 0; c < channels; ++c) q += (y[c] - mean) * (y[c] - mean);
  const double rstd = 1.0 / std::sqrt(q / channels + 1e-5);  // torch's default eps
  for (int c = 0; c < channels; ++c) {
    const double scale = gamma[c] * rstd;
    y[c] = std::max(0.0f, static_cast<float>(y[c] * scale + (beta[c] - mean * scale)));
  }
}

}  // namespace

FusedHead::FusedHead(const Architecture& arch, const std::vector<TensorMap>& members) {
  inputs_ = 2 * arch.feature_channels();
  hidden_ = arch.head_hidden.back();
  outputs_ = arch.outputs();
  const char* fc[] = {"fc1", "fc3", "fc4", "fc5"};
  const char* bn[] = {"bn1", "bn3", "bn4"};
  for (const TensorMap& m : members) {
    Member mem;
    int in = inputs_;
    for (int i = 0; i < 4; ++i) {
      Layer& L = mem.fc[i];
      L.in = in;
      L.out = i < 3 ? arch.head_hidden[static_cast<std::size_t>(i)] : outputs_;
      const auto n = static_cast<std::size_t>(L.out);
      L.weight = parameter(m, std::string(fc[i]) + ".weight", n * static_cast<std::size_t>(in));
      L.bias = parameter(m, std::string(fc[i]) + ".bias", n);
      if (i < 3) {
        L.gamma = parameter(m, std::string(bn[i]) + ".weight", n);
        L.beta = parameter(m, std::string(bn[i]) + ".bias", n);
      }
      in = L.out;
    }
    members_.push_back(std::move(mem));
  }
}

void FusedHead::hidden_layers(int member, const float* x, float* h) const {
  const Member& m = members_.at(static_cast<std::size_t>(member));
  thread_local std::vector<float> a, b;
  const float* in = x;
  for (int i = 0; i < 3; ++i) {
    const Layer& L = m.fc[i];
    std::vector<float>& buf = i % 2 == 0 ? a : b;
    buf.resize(static_cast<std::size_t>(L.out));
    float* y = i == 2 ? h : buf.data();
    gemv(L.weight.data(), L.bias.data(), in, L.in, L.out, y);
    norm_relu_row(y, L.out, L.gamma.data(), L.beta.data());
    in = y;
  }
}

void FusedHead::output_layer(int member, const float* h, float* out) const {
  const Layer& L = members_.at(static_cast<std::size_t>(member)).fc[3];
  gemv(L.weight.data(), L.bias.data(), h, L.in, L.out, out);
}

}  // namespace tissueguard::policy::detail
