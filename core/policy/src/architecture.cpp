#include "tissueguard/policy/architecture.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "tissueguard/core/error.h"

namespace tissueguard::policy {

bool SetAbstractionSpec::operator==(const SetAbstractionSpec& o) const {
  return centres == o.centres && neighbours == o.neighbours && mlp == o.mlp &&
         bandwidth_m == o.bandwidth_m && group_all == o.group_all;
}

bool Architecture::operator==(const Architecture& o) const {
  return name == o.name && points == o.points && current_channels == o.current_channels &&
         arms == o.arms && levels == o.levels && weightnet_hidden == o.weightnet_hidden &&
         weight_channels == o.weight_channels && densitynet_hidden == o.densitynet_hidden &&
         head_hidden == o.head_hidden && cross_offsets == o.cross_offsets &&
         grasp_centred == o.grasp_centred;
}

void Architecture::validate() const {
  auto bad = [&](const std::string& field, const std::string& why) {
    throw ModelError("architecture '" + name + "': " + field + " " + why);
  };
  if (points < 8) bad("points", "must be at least 8");
  if (arms < 1 || arms > 2) bad("arms", "must be 1 or 2");
  if (current_channels != 3 + arms) bad("current_channels", "must be 3 + arms");
  if (levels.size() != 3) bad("levels", "must have 3 set-abstraction layers");
  int n = points;
  for (std::size_t i = 0; i < levels.size(); ++i) {
    const auto& l = levels[i];
    const std::string f = "levels[" + std::to_string(i) + "]";
    if (l.mlp.empty()) bad(f + ".mlp", "must not be empty");
    for (int c : l.mlp)
      if (c < 1) bad(f + ".mlp", "channels must be positive");
    if (!(l.bandwidth_m > 0)) bad(f + ".bandwidth_m", "must be positive");
    if (l.group_all != (i + 1 == levels.size()))
      bad(f + ".group_all", "only the last layer groups all");
    if (!l.group_all) {
      if (l.centres < 1 || l.centres > n) bad(f + ".centres", "must be in 1..points of its input");
      if (l.neighbours < 1 || l.neighbours > n)
        bad(f + ".neighbours", "must be in 1..points of its input");
      n = l.centres;
    }
  }
  if (weightnet_hidden.empty() || densitynet_hidden.empty())
    bad("weightnet/densitynet", "need hidden layers");
  if (weight_channels < 1) bad("weight_channels", "must be positive");
  if (head_hidden.size() != 3) bad("head_hidden", "must have 3 layers (fc1, fc3, fc4)");
}

std::string Architecture::summary() const {
  std::ostringstream s;
  s << name << ": points " << points << ", channels " << current_channels << ", outputs "
    << outputs();
  for (std::size_t i = 0; i < levels.size(); ++i) {
    const auto& l = levels[i];
    s << ", sa" << i + 1 << " ";
    if (l.group_all)
      s << "all";
    else
      s << l.centres << "/" << l.neighbours;
    s << "/[";
    for (std::size_t j = 0; j < l.mlp.size(); ++j) s << (j ? "," : "") << l.mlp[j];
    s << "]/" << l.bandwidth_m;
  }
  s << ", weights " << weight_channels << ", head";
  for (int h : head_hidden) s << " " << h;
  if (cross_offsets) s << ", cross offsets";
  if (grasp_centred) s << ", grasp-centred";
  return s.str();
}

Architecture reference_architecture() {
  Architecture a;
  a.name = "reference";
  a.points = 1024;
  a.current_channels = 4;
  a.arms = 1;
  a.levels = {{512, 32, {64}, 0.1, false}, {128, 64, {128}, 0.2, false}, {1, 0, {256}, 0.4, true}};
  return a;
}

Architecture reference_bimanual_architecture() {
  Architecture a = reference_architecture();
  a.name = "reference_bimanual";
  a.current_channels = 5;
  a.arms = 2;
  return a;
}

Architecture lite_architecture() {
  // Sized so that five members train on 2 CPU cores in well under 45 minutes on ~5-10k
  // samples (docs/policy.md has the measurement): a quarter of the points, half the
  // channels, half the WeightNet outputs; bandwidths as the reference (same metric scale).
  Architecture a;
  a.name = "lite";
  a.points = 256;
  a.current_channels = 4;
  a.arms = 1;
  a.levels = {{64, 16, {32}, 0.1, false}, {16, 16, {64}, 0.2, false}, {1, 0, {128}, 0.4, true}};
  a.weight_channels = 8;
  a.head_hidden = {128, 64, 32};
  return a;
}

Architecture architecture_by_name(const std::string& name) {
  if (name == "reference") return reference_architecture();
  if (name == "reference_bimanual") return reference_bimanual_architecture();
  if (name == "lite") return lite_architecture();
  throw ModelError("unknown architecture '" + name + "' (reference, reference_bimanual, lite)");
}

Architecture resized(Architecture a, int points, double width) {
  if (!(width > 0)) throw ModelError("architecture width must be positive");
  auto scale = [width](int c) { return std::max(1, static_cast<int>(std::lround(c * width))); };
  // The centres follow the points, so that each level's neighbourhoods keep their extent
  // (with the centres fixed, more points only shrink every kNN group).
  const double more = static_cast<double>(points) / a.points;
  a.points = points;
  for (auto& level : a.levels) {
    if (!level.group_all)
      level.centres = std::max(1, static_cast<int>(std::lround(level.centres * more)));
    for (int& c : level.mlp) c = scale(c);
  }
  for (int& c : a.head_hidden) c = scale(c);
  a.validate();
  return a;
}

Architecture with_cross_offsets(Architecture a) {
  a.cross_offsets = true;
  a.validate();
  return a;
}

Architecture with_grasp_centring(Architecture a) {
  a.grasp_centred = true;
  a.validate();
  return a;
}

long ParameterSpec::numel() const {
  long n = 1;
  for (long d : shape) n *= d;
  return n;
}

namespace {

using K = ParameterSpec::Kind;

// A stack of 1x1 convolutions with GroupNorm, named as the reference's ModuleLists.
void conv_stack(std::vector<ParameterSpec>& out, const std::string& prefix, int in,
                const std::vector<int>& channels) {
  int c = in;
  for (std::size_t i = 0; i < channels.size(); ++i) {
    const std::string p = prefix + "mlp_convs." + std::to_string(i) + ".";
    out.push_back({p + "weight", {channels[i], c, 1, 1}, K::kWeight});
    out.push_back({p + "bias", {channels[i]}, K::kBias});
    c = channels[i];
  }
  for (std::size_t i = 0; i < channels.size(); ++i) {
    const std::string p = prefix + "mlp_bns." + std::to_string(i) + ".";
    out.push_back({p + "weight", {channels[i]}, K::kNormWeight});
    out.push_back({p + "bias", {channels[i]}, K::kNormBias});
  }
}

void tower(std::vector<ParameterSpec>& out, const Architecture& a, const std::string& suffix,
           int in_channels) {
  int features = in_channels;
  for (std::size_t i = 0; i < a.levels.size(); ++i) {
    const auto& l = a.levels[i];
    const std::string p = "sa" + std::to_string(i + 1) + suffix + ".";
    conv_stack(out, p, 3 + features, l.mlp);
    std::vector<int> wn = a.weightnet_hidden;
    wn.push_back(a.weight_channels);
    conv_stack(out, p + "weightnet.", 3, wn);
    const int c = l.mlp.back();
    out.push_back({p + "linear.weight", {c, static_cast<long>(a.weight_channels) * c}, K::kWeight});
    out.push_back({p + "linear.bias", {c}, K::kBias});
    out.push_back({p + "bn_linear.weight", {c}, K::kNormWeight});
    out.push_back({p + "bn_linear.bias", {c}, K::kNormBias});
    std::vector<int> dn = a.densitynet_hidden;
    dn.push_back(1);
    conv_stack(out, p + "densitynet.", 1, dn);
    features = c;
  }
}

}  // namespace

std::vector<ParameterSpec> parameter_specs(const Architecture& a) {
  std::vector<ParameterSpec> out;
  tower(out, a, "", a.current_features());
  tower(out, a, "_g", a.goal_features());
  const char* fc[] = {"fc1", "fc3", "fc4"};
  const char* bn[] = {"bn1", "bn3", "bn4"};
  long in = 2L * a.feature_channels();
  for (int i = 0; i < 3; ++i) {
    const long h = a.head_hidden[i];
    out.push_back({std::string(fc[i]) + ".weight", {h, in}, K::kWeight});
    out.push_back({std::string(fc[i]) + ".bias", {h}, K::kBias});
    out.push_back({std::string(bn[i]) + ".weight", {h}, K::kNormWeight});
    out.push_back({std::string(bn[i]) + ".bias", {h}, K::kNormBias});
    in = h;
  }
  out.push_back({"fc5.weight", {a.outputs(), in}, K::kWeight});
  out.push_back({"fc5.bias", {a.outputs()}, K::kBias});
  return out;
}

long parameter_count(const Architecture& a) {
  long n = 0;
  for (const auto& p : parameter_specs(a)) n += p.numel();
  return n;
}

}  // namespace tissueguard::policy
