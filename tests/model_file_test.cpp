// Model files, manifests and every load error path.
#include "tissueguard/policy/model_file.h"

#include <doctest/doctest.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <limits>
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
    CHECK(contains(model_error([&] { load_ensemble(p.string()); }), "the manifest states"));
    CHECK(contains(model_error([&] {
                     ModelMetadata meta;
                     TensorMap t;
                     read_member_file((p / "member-0.tgm").string(), meta, t);
                   }),
                   "bad magic"));
  }
  SUBCASE("a member of another architecture than the manifest") {
    const fs::path p = fresh_copy("otherarch");
    write_random_ensemble((d.path / "ref").string(), reference_architecture(), 1, 1);
    fs::copy_file(d.path / "ref" / "member-0.tgm", p / "member-0.tgm",
                  fs::copy_options::overwrite_existing);
    // Fix the CRC in the manifest so that the architecture check is what fires.
    Manifest m = read_manifest(p.string());
    m.members[0].crc32 = member_file_crc32((p / "member-0.tgm").string());
    m.members[0].bytes = fs::file_size(p / "member-0.tgm");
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
    CHECK(contains(model_error([&] { load_ensemble(p.string()); }), "YAML syntax error"));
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

namespace {

// Rewrites member `i` of `dir` with `edit` applied to its tensors, and the manifest to
// match (CRC and size), as a careful forger would: only the rules on the weights remain.
template <typename F>
void forge_member(const fs::path& dir, int i, F edit) {
  const fs::path file = dir / ("member-" + std::to_string(i) + ".tgm");
  ModelMetadata meta;
  TensorMap t;
  read_member_file(file.string(), meta, t);
  edit(t);
  write_member_file(file.string(), meta, t);
  Manifest m = read_manifest(dir.string());
  m.members[static_cast<std::size_t>(i)].crc32 = member_file_crc32(file.string());
  m.members[static_cast<std::size_t>(i)].bytes = fs::file_size(file);
  write_manifest(dir.string(), m);
}

}  // namespace

TEST_CASE("an ensemble whose spread could not warn is refused at load, naming the member") {
  TempDir d("integrity");
  const fs::path good = d.path / "good";
  write_random_ensemble(good.string(), lite_architecture(), 3, 7);
  auto fresh_copy = [&](const std::string& name) {
    const fs::path p = d.path / name;
    fs::copy(good, p, fs::copy_options::recursive);
    return p;
  };
  REQUIRE(model_error([&] { load_ensemble(good.string()); }).empty());

  SUBCASE("clones of one member, each with its own seed and CRC in order") {
    const fs::path p = fresh_copy("clones");
    ModelMetadata m0;
    TensorMap t0;
    read_member_file((p / "member-0.tgm").string(), m0, t0);
    for (int i = 1; i < 3; ++i) forge_member(p, i, [&](TensorMap& t) { t = t0; });
    const auto e = model_error([&] { load_ensemble(p.string()); });
    CHECK_MESSAGE(contains(e, "member-1.tgm: has the same weights as"), e);
    CHECK(contains(e, "member-0.tgm"));
  }
  SUBCASE("members that differ by one weight in the last bit agree on the probe") {
    const fs::path p = fresh_copy("nearclones");
    ModelMetadata m0;
    TensorMap t0;
    read_member_file((p / "member-0.tgm").string(), m0, t0);
    for (int i = 1; i < 3; ++i)
      forge_member(p, i, [&](TensorMap& t) {
        t = t0;
        auto& w = t.begin()->second.data[static_cast<std::size_t>(i)];
        w = std::nextafter(w, 1.0F);
      });
    const auto e = model_error([&] { load_ensemble(p.string()); });
    CHECK_MESSAGE(contains(e, "disagree by only"), e);
    CHECK(contains(e, "probe_min_pairwise_mm"));
  }
  SUBCASE("a manifest that states more disagreement than the members show") {
    const fs::path p = fresh_copy("stated");
    Manifest m = read_manifest(p.string());
    m.probe_min_pairwise_mm = 1e9;
    write_manifest(p.string(), m);
    CHECK(contains(model_error([&] { load_ensemble(p.string()); }), "disagree by only"));
  }
  SUBCASE("a weight that is not finite, or absurdly large, under a valid CRC") {
    const float bad[] = {std::nanf(""), std::numeric_limits<float>::infinity(), 1e30F, -2e4F};
    for (std::size_t k = 0; k < std::size(bad); ++k) {
      const float v = bad[k];
      const fs::path p = fresh_copy("weight" + std::to_string(k));
      forge_member(p, 2, [&](TensorMap& t) { t.rbegin()->second.data.back() = v; });
      const auto e = model_error([&] { load_ensemble(p.string()); });
      CHECK_MESSAGE(contains(e, "member-2.tgm: tensor '"), e);
      CHECK((contains(e, "not finite") || contains(e, "sane magnitude")));
    }
  }
  SUBCASE("a member or a manifest that is a link to a device is not read") {
    const fs::path p = fresh_copy("devzero");
    fs::remove(p / "member-1.tgm");
    fs::create_symlink("/dev/zero", p / "member-1.tgm");
    const auto e = model_error([&] { load_ensemble(p.string()); });
    CHECK_MESSAGE(contains(e, "member-1.tgm: not a regular file"), e);
    const fs::path q = fresh_copy("devzero-manifest");
    fs::remove(q / "manifest.yaml");
    fs::create_symlink("/dev/zero", q / "manifest.yaml");
    CHECK(contains(model_error([&] { load_ensemble(q.string()); }), "manifest.yaml"));
  }
  SUBCASE("MC dropout without dropout: every sample the same network") {
    CHECK(contains(model_error([&] { load_mc_dropout(good.string(), 0.0, 8, 1); }),
                   "identical samples"));
    CHECK(model_error([&] { load_mc_dropout(good.string(), 0.25, 8, 1); }).empty());
  }
  SUBCASE("a member whose size is not the manifest's stated size") {
    const fs::path p = fresh_copy("size");
    Manifest m = read_manifest(p.string());
    m.members[1].bytes += 4;
    write_manifest(p.string(), m);
    CHECK(contains(model_error([&] { load_ensemble(p.string()); }), "the manifest states"));
  }
  SUBCASE("a manifest with a key twice, a NaN, or a member listed twice") {
    const std::string y = read_bytes(good / "manifest.yaml");
    auto with = [&](const std::string& name, const std::string& from, const std::string& to) {
      const fs::path p = fresh_copy(name);
      std::string t = y;
      const auto at = t.find(from);
      REQUIRE(at != std::string::npos);
      t.replace(at, from.size(), to);
      write_bytes(p / "manifest.yaml", t);
      return model_error([&] { load_ensemble(p.string()); });
    };
    CHECK(contains(with("dupkey", "dropout_rate: 0\n", "dropout_rate: 0\ndropout_rate: 0.5\n"),
                   "duplicate key"));
    CHECK(contains(with("nan", "dropout_rate: 0\n", "dropout_rate: .nan\n"),
                   "'dropout_rate' must be finite"));
    CHECK(contains(with("rate", "dropout_rate: 0\n", "dropout_rate: 1.5\n"), "dropout_rate"));
    CHECK(contains(with("twice", "file: member-1.tgm", "file: member-0.tgm"), "listed twice"));
    // A scalar where a map belongs was subscripted and threw past every check (fuzzer).
    CHECK(contains(with("scalar_level", "    - {centres: 16", "    - 1.5\n    - {centres: 16"),
                   "levels[1]: expected a map"));
    CHECK(contains(with("scalar_member", "  - file: member-0.tgm", "  - 7\n  - file: member-0.tgm"),
                   "members[0]: expected a map"));
  }
}

TEST_CASE("the shipped ensemble passes its own integrity rules and names itself") {
  const std::string dir = std::string(TG_SOURCE_DIR) + "/assets/ensemble";
  const Manifest m = read_manifest(dir);
  CHECK(m.probe_min_pairwise_mm > kProbeFloorMm);
  for (const auto& mm : m.members) CHECK(mm.bytes > 0);
  auto policy = load_ensemble(dir);
  const double least = probe_min_pairwise_mm(*policy, m.architecture);
  MESSAGE("shipped ensemble: least pairwise disagreement on the probe " << least << " mm");
  CHECK(least >= m.probe_min_pairwise_mm);
  CHECK(contains(policy->describe(), "manifest crc32 "));
  CHECK(contains(m.identity, "/assets/ensemble (manifest crc32 "));
}
