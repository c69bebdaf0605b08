// libFuzzer target: the ensemble's files (policy::read_manifest, policy::read_member_file).
// The first byte picks the reader: even, the input is a manifest.yaml; odd, a member file.
// A bad file must end in tissueguard::Error (ModelError naming the file); any other
// exception, a crash, a sanitizer report or a large allocation is a finding.
#include <cstdint>
#include <filesystem>

#include "fuzz_input_file.h"
#include "tissueguard/core/error.h"
#include "tissueguard/policy/model_file.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string dir = [] {
    const std::string d = tg_fuzz::scratch_path(".ensemble");
    std::filesystem::create_directories(d);
    return d;
  }();
  if (size == 0) return 0;
  const bool member = (data[0] & 1) != 0;
  const std::string path = dir + (member ? "/member-0.tgm" : "/manifest.yaml");
  tg_fuzz::write_input(path, data + 1, size - 1);
  try {
    if (member) {
      tissueguard::policy::ModelMetadata meta;
      tissueguard::policy::TensorMap tensors;
      (void)tissueguard::policy::read_member_file(path, meta, tensors);
    } else {
      (void)tissueguard::policy::read_manifest(dir);
    }
  } catch (const tissueguard::Error&) {
    // the documented outcome of a bad file
  }
  return 0;
}
