// The head of the fused CPU path (fused.h): per member four GEMVs over rows of a few
// hundred floats and GroupNorm(1) over one row, in vector loops.
#include <algorithm>
#include <cmath>
#include <string>

#include "fused.h"
#include "tissueguard/core/error.h"

namespace tissueguard::policy::detail {

namespace {

std::vector<float> parameter(const TensorMap& m, const std::string& name, std::size_t numel) {
  auto it = m.find(name);
  if (it == m.end()) throw ModelError("fused head: no parameter '" + name + "'");
  if (it->second.data.size() != numel)
    throw ModelError("fused head: parameter '" + name + "' has " +
                     std::to_string(it->second.data.size()) + " values, expected " +
                     std::to_string(numel));
  return it->second.data;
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
