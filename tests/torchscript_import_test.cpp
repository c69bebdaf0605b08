// TorchScript members and reference state dicts, checked against PyTorch itself.
// tests/python/deformernet_fixture.py (Debian's /usr/bin/python3 + python3-torch) writes a
// state dict of a PyTorch DeformerNet, a scripted module, and their outputs on fixed inputs.
#include <doctest/doctest.h>

#include <Eigen/Dense>
#include <unistd.h>

#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "tissueguard/core/error.h"
#include "tissueguard/policy/ensemble.h"
#include "tissueguard/policy/model_file.h"

using namespace tissueguard;
using namespace tissueguard::policy;
namespace fs = std::filesystem;

namespace {

const fs::path& fixture_dir() {
  static const fs::path dir = [] {
    const fs::path d = fs::temp_directory_path() / ("tg_torchscript_test_" + std::to_string(::getpid()));
    fs::create_directories(d);
    const std::string script = std::string(TG_SOURCE_DIR) + "/tests/python/deformernet_fixture.py";
    const std::string cmd = "/usr/bin/python3 " + script + " " + d.string();
    if (std::system(cmd.c_str()) != 0) throw std::runtime_error("fixture script failed: " + cmd);
    return d;
  }();
  return dir;
}

struct Cleanup {
  ~Cleanup() {
    std::error_code ec;
    fs::remove_all(fs::temp_directory_path() / ("tg_torchscript_test_" + std::to_string(::getpid())), ec);
  }
} cleanup;

std::vector<float> floats(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::vector<char> b((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::vector<float> f(b.size() / 4);
  std::memcpy(f.data(), b.data(), f.size() * 4);
  return f;
}

// Inputs stored channel-major (as torch [1, C, P]).
NetworkInput input_from(const std::vector<float>& f, int points) {
  NetworkInput in;
  in.current.resize(4, points);
  in.goal.resize(3, points);
  for (int c = 0; c < 4; ++c)
    for (int j = 0; j < points; ++j) in.current(c, j) = f[static_cast<std::size_t>(c * points + j)];
  for (int c = 0; c < 3; ++c)
    for (int j = 0; j < points; ++j) in.goal(c, j) = f[static_cast<std::size_t>(4 * points + c * points + j)];
  return in;
}

}  // namespace

TEST_CASE("a reference state dict imports by name and predicts what PyTorch predicts") {
  const fs::path dir = fixture_dir();
  const auto f = floats(dir / "reference.bin");
  REQUIRE(f.size() == 7 * 1024 + 9 + 9);
  ModelMetadata meta;
  meta.architecture = reference_architecture();
  meta.data_identity = "test fixture";
  const fs::path member = dir / "reference.tgm";
  import_reference_state_dict((dir / "reference.pth").string(), member.string(), meta);
  // One member, no dropout: exactly the network.
  auto p = load_mc_dropout(member.string(), 0.0, 1, 0);
  const auto out = p->predict(input_from(f, 1024)).members.at(0);
  const float* y = &f[7 * 1024];
  const float* r = &f[7 * 1024 + 9];
  // Python ran the same float32 network; the tolerance covers float32 summation order
  // through 12 GroupNorms and the density exponentials (measured: ~5e-5 on unit columns).
  for (int i = 0; i < 3; ++i) CHECK(out.translation_mm[i] == doctest::Approx(y[i]).epsilon(1e-4));
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) CHECK(std::abs(out.rotation(a, b) - r[a * 3 + b]) < 2e-4);
}

TEST_CASE("a state dict with a missing or mis-shaped tensor is refused by name") {
  const fs::path dir = fixture_dir();
  // The lite configuration has other shapes: the first mismatch is named.
  std::string e;
  try {
    read_reference_state_dict((dir / "reference.pth").string(), lite_architecture());
  } catch (const ModelError& x) {
    e = x.what();
  }
  CHECK(e.find("reference.pth") != std::string::npos);
  CHECK(e.find("sa1.mlp_convs.0.weight") != std::string::npos);
  CHECK(e.find("(64,7,1,1,)") != std::string::npos);
  // The bimanual architecture needs 8 input channels in sa1: also refused.
  CHECK_THROWS_AS(read_reference_state_dict((dir / "reference.pth").string(), reference_bimanual_architecture()),
                  ModelError);
  // A TorchScript archive is a zip too, but holds no state dict.
  CHECK_THROWS_AS(read_reference_state_dict((dir / "tiny.pt").string(), reference_architecture()), ModelError);
  CHECK_THROWS_AS(read_reference_state_dict((dir / "absent.pth").string(), reference_architecture()), ModelError);
}

TEST_CASE("a scripted module loads as a member and matches Python to 1e-5") {
  const fs::path dir = fixture_dir();
  const auto f = floats(dir / "tiny.bin");
  REQUIRE(f.size() == 7 * 64 + 9);
  auto p = load_torchscript({(dir / "tiny.pt").string(), (dir / "tiny.pt").string()}, 64, 4);
  CHECK(p->members() == 2);
  const auto out = p->predict(input_from(f, 64)).members;
  REQUIRE(out.size() == 2);
  const float* y = &f[7 * 64];
  for (int i = 0; i < 3; ++i) CHECK(std::abs(out[0].translation_mm[i] - y[i]) < 1e-5 * std::max(1.0f, std::abs(y[i])));
  CHECK(out[0].rotation.determinant() == doctest::Approx(1.0).epsilon(1e-6));
  CHECK(out[0].translation_mm == out[1].translation_mm);
}

TEST_CASE("scripted modules that are missing, not TorchScript, or return the wrong shape are refused") {
  const fs::path dir = fixture_dir();
  CHECK_THROWS_AS(load_torchscript({(dir / "nope.pt").string()}, 64, 4), ModelError);
  CHECK_THROWS_AS(load_torchscript({(dir / "reference.bin").string()}, 64, 4), ModelError);
  auto bad = load_torchscript({(dir / "bad.pt").string()}, 64, 4);
  const auto f = floats(dir / "tiny.bin");
  std::string e;
  try {
    bad->predict(input_from(f, 64));
  } catch (const ModelError& x) {
    e = x.what();
  }
  CHECK(e.find("bad.pt") != std::string::npos);
  CHECK(e.find("expected [1, 9]") != std::string::npos);
}
