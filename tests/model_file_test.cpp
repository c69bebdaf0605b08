// Model files, manifests and every load error path.
#include "tissueguard/policy/model_file.h"

#include <doctest/doctest.h>
#include <unistd.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

#include "policy_test_support.h"
#include "tissueguard/core/error.h"
#include "tissueguard/policy/ensemble.h"

using namespace tissueguard;
using namespace tissueguard::policy;
namespace fs = std::filesystem;

namespace {

struct TempDir {
  fs::path path;
  explicit TempDir(const std::string& name) {
    path = fs::temp_directory_path() /
           ("tg_model_file_test_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  std::string str() const { return path.string(); }
};

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void write_bytes(const fs::path& p, const std::string& b) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out << b;
}

// The ModelError message of f(), or "" when it does not throw a ModelError.
template <typename F>
std::string model_error(F f) {
  try {
    f();
  } catch (const ModelError& e) {
    return e.what();
  }
  return "";
}

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace

TEST_CASE("a member file round-trips bit for bit") {
  TempDir d("roundtrip");
  write_random_ensemble(d.str(), lite_architecture(), 2, 40);
  const fs::path file = d.path / "member-1.tgm";
  ModelMetadata meta;
  TensorMap t;
  read_member_file(file.string(), meta, t);
  CHECK(meta.seed == 41);
  CHECK(meta.member_index == 1);
  CHECK(meta.architecture == lite_architecture());
  const fs::path again = d.path / "again.tgm";
  write_member_file(again.string(), meta, t);
  CHECK(read_bytes(file) == read_bytes(again));
}

TEST_CASE("each optional input field survives a member file, and a file without it has none") {
  struct Option {
    const char* field;
    Architecture on, off;
    bool Architecture::*flag;
  };
  const Architecture cross = with_cross_offsets(lite_architecture());
  for (const Option& o :
       {Option{"cross_offsets", cross, lite_architecture(), &Architecture::cross_offsets},
        Option{"grasp_centred", with_grasp_centring(cross), cross, &Architecture::grasp_centred}}) {
    CAPTURE(o.field);
    TempDir d(o.field);
    write_random_ensemble(d.str(), o.on, 1, 40);
    ModelMetadata meta;
    TensorMap t;
    read_member_file((d.path / "member-0.tgm").string(), meta, t);
    CHECK(meta.architecture == o.on);
    CHECK(meta.architecture.*o.flag);
    CHECK(read_bytes(d.path / "member-0.tgm").find(o.field) != std::string::npos);
    // Files without the option never mention the field (they stay as they were written).
    write_random_ensemble((d.path / "plain").string(), o.off, 1, 40);
    CHECK(read_bytes(d.path / "plain" / "member-0.tgm").find(o.field) == std::string::npos);
    read_member_file((d.path / "plain" / "member-0.tgm").string(), meta, t);
    CHECK_FALSE(meta.architecture.*o.flag);
  }
}

TEST_CASE("a loaded ensemble predicts exactly what the saved one did") {
  TempDir d("predict");
  write_random_ensemble(d.str(), lite_architecture(), 3, 5);
  auto loaded = load_ensemble(d.str());
  auto fresh = random_ensemble(lite_architecture(), 3, 5);
  const auto in = test::slab_input(256, 4, 2);
  const auto a = loaded->predict(in).members, b = fresh->predict(in).members;
  REQUIRE(a.size() == 3);
  for (std::size_t i = 0; i < a.size(); ++i) {
    CHECK(a[i].translation_mm == b[i].translation_mm);  // bit-exact: same weights, same code
    CHECK(a[i].rotation == b[i].rotation);
  }
  // MC dropout from a directory uses its first member.
  auto mc = load_mc_dropout(d.str(), 0.25, 8, 3);
  CHECK(mc->members() == 8);
  CHECK(mc->predict(in).members.size() == 8);
}

TEST_CASE("the manifest carries architecture, units, seeds, data identity and errors") {
  TempDir d("manifest");
  write_random_ensemble(d.str(), reference_architecture(), 2, 100);
  const Manifest m = read_manifest(d.str());
  CHECK(m.architecture == reference_architecture());
  CHECK(m.translation_unit == "mm");
  CHECK(m.input_unit == "m");
  REQUIRE(m.members.size() == 2);
  CHECK(m.members[1].seed == 101);
  CHECK(m.members[0].crc32 == member_file_crc32((d.path / m.members[0].file).string()));
  CHECK(!m.data_identity.empty());
  CHECK(m.created.size() == 20);  // 2026-01-02T03:04:05Z
}

TEST_CASE("every broken ensemble is a ModelError naming the file and the problem") {
  TempDir d("errors");
  const fs::path good = d.path / "good";
  write_random_ensemble(good.string(), lite_architecture(), 2, 1);
  auto fresh_copy = [&](const std::string& name) {
    const fs::path p = d.path / name;
    fs::copy(good, p, fs::copy_options::recursive);
    return p;
  };

  SUBCASE("missing directory") {
    const auto e = model_error([&] { load_ensemble((d.path / "nope").string()); });
    CHECK(contains(e, "nope"));
    CHECK(contains(e, "not found"));
  }
  SUBCASE("missing manifest") {
    const fs::path p = fresh_copy("nomanifest");
    fs::remove(p / "manifest.yaml");
    CHECK(contains(model_error([&] { load_ensemble(p.string()); }),
                   "manifest.yaml: manifest not found"));
  }
  SUBCASE("missing member file") {
    const fs::path p = fresh_copy("nomember");
    fs::remove(p / "member-1.tgm");
    const auto e = model_error([&] { load_ensemble(p.string()); });
    CHECK(contains(e, "member-1.tgm"));
    CHECK(contains(e, "not found"));
  }
  SUBCASE("truncated member file") {
    const fs::path p = fresh_copy("truncated");
    const std::string b = read_bytes(p / "member-0.tgm");
    write_bytes(p / "member-0.tgm", b.substr(0, b.size() / 2));
    const auto e = model_error([&] { load_ensemble(p.string()); });
    CHECK(contains(e, "member-0.tgm"));
    CHECK(contains(e, "truncated"));
  }
  SUBCASE("corrupt member file (one flipped byte in the weights)") {
    const fs::path p = fresh_copy("corrupt");
    std::string b = read_bytes(p / "member-1.tgm");
    b[b.size() - 100] ^= 0x5a;
    write_bytes(p / "member-1.tgm", b);
    const auto e = model_error([&] { load_ensemble(p.string()); });
    CHECK(contains(e, "member-1.tgm"));
    CHECK(contains(e, "CRC"));
  }
  SUBCASE("not a model file at all") {
    const fs::path p = fresh_copy("garbage");
    write_bytes(p / "member-0.tgm", "hello, I am not a network");
    CHECK(contains(model_error([&] { load_ensemble(p.string()); }), "bad magic"));
  }
  SUBCASE("a member of another architecture than the manifest") {
    const fs::path p = fresh_copy("otherarch");
    write_random_ensemble((d.path / "ref").string(), reference_architecture(), 1, 1);
    fs::copy_file(d.path / "ref" / "member-0.tgm", p / "member-0.tgm",
                  fs::copy_options::overwrite_existing);
    // Fix the CRC in the manifest so that the architecture check is what fires.
    Manifest m = read_manifest(p.string());
    m.members[0].crc32 = member_file_crc32((p / "member-0.tgm").string());
    write_manifest(p.string(), m);
    const auto e = model_error([&] { load_ensemble(p.string()); });
    CHECK(contains(e, "member-0.tgm"));
    CHECK(contains(e, "disagrees with the manifest"));
  }
  SUBCASE("a member swapped for another member (seed and CRC disagree)") {
    const fs::path p = fresh_copy("swapped");
    fs::copy_file(p / "member-1.tgm", p / "member-0.tgm", fs::copy_options::overwrite_existing);
    const auto e = model_error([&] { load_ensemble(p.string()); });
    CHECK(contains(e, "member-0.tgm"));
    CHECK_MESSAGE(contains(e, "CRC"), e);
    Manifest m = read_manifest(p.string());
    m.members[0].crc32 = member_file_crc32((p / "member-0.tgm").string());
    write_manifest(p.string(), m);
    CHECK(contains(model_error([&] { load_ensemble(p.string()); }), "seed 2 disagrees"));
  }
  SUBCASE("a manifest with an impossible architecture") {
    const fs::path p = fresh_copy("badarch");
    std::string y = read_bytes(p / "manifest.yaml");
    const auto at = y.find("points: 256");
    REQUIRE(at != std::string::npos);
    y.replace(at, 11, "points: 2");
    write_bytes(p / "manifest.yaml", y);
    const auto e = model_error([&] { load_ensemble(p.string()); });
    CHECK(contains(e, "manifest.yaml"));
    CHECK(contains(e, "points"));
  }
  SUBCASE("a manifest that is not YAML") {
    const fs::path p = fresh_copy("badyaml");
    write_bytes(p / "manifest.yaml", "format: [unclosed\n");
    CHECK(contains(model_error([&] { load_ensemble(p.string()); }), "unreadable YAML"));
  }
  SUBCASE("a member file whose tensors do not match its architecture") {
    const fs::path p = fresh_copy("shapes");
    ModelMetadata meta;
    TensorMap t;
    read_member_file((p / "member-0.tgm").string(), meta, t);
    t["fc5.bias"].shape = {3, 3};
    write_member_file((p / "member-0.tgm").string(), meta, t);
    const auto e = model_error([&] {
      ModelMetadata m2;
      TensorMap t2;
      read_member_file((p / "member-0.tgm").string(), m2, t2);
    });
    CHECK(contains(e, "fc5.bias"));
    CHECK(contains(e, "wrong shape"));
    t.erase("fc5.bias");
    write_member_file((p / "member-0.tgm").string(), meta, t);
    CHECK(contains(model_error([&] {
                     ModelMetadata m2;
                     TensorMap t2;
                     read_member_file((p / "member-0.tgm").string(), m2, t2);
                   }),
                   "missing tensor 'fc5.bias'"));
  }
}
