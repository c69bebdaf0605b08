// libFuzzer target: a recorded episode as the replay backend reads it (episode.jsonl and
// frames.bin, hw::replay::ReplayBackend). The input's first two bytes give the length of
// the record's part (little-endian, at most the input); the rest is frames.bin. A bad record
// must end in tissueguard::Error (FormatError naming the file and line); any other
// exception, a crash or a sanitizer report is a finding.
#include <cstdint>
#include <filesystem>
#include <string>

#include "fuzz_input_file.h"
#include "tissueguard/core/error.h"
#include "tissueguard/hw/replay/replay_backend.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const std::string dir = [] {
    const std::string d = tg_fuzz::scratch_path(".replay");
    std::filesystem::create_directories(d);
    return d;
  }();
  if (size < 2) return 0;
  std::size_t n = data[0] | (static_cast<std::size_t>(data[1]) << 8);
  if (n > size - 2) n = size - 2;
  tg_fuzz::write_input(dir + "/episode.jsonl", data + 2, n);
  tg_fuzz::write_input(dir + "/frames.bin", data + 2 + n, size - 2 - n);
  try {
    tissueguard::hw::replay::ReplayBackend replay(dir);
    // Drive it as a session would: every frame out, every command checked.
    for (std::size_t i = 0; i <= replay.steps().size(); ++i) {
      replay.camera().trigger();
      replay.arm().read();
      (void)replay.camera().latest();
      (void)replay.grasps_m();
    }
  } catch (const tissueguard::Error&) {
    // the documented outcome of a bad record
  }
  return 0;
}
