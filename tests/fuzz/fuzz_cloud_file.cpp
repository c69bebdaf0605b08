// libFuzzer target: the PCD/PLY reading path (cloud::load_cloud_file, PCL underneath). The
// first byte picks the extension (even: .pcd, odd: .ply), the rest is the file. Bad input
// must end in tissueguard::Error (FormatError naming the file); a crash, a hang, a huge
// allocation or another exception is a finding.
#include <cstdint>

#include "fuzz_input_file.h"
#include "tissueguard/cloud/cloud_file.h"
#include "tissueguard/core/error.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  static const std::string pcd = tg_fuzz::scratch_path(".pcd");
  static const std::string ply = tg_fuzz::scratch_path(".ply");
  const std::string& path = (data[0] & 1) ? ply : pcd;
  tg_fuzz::write_input(path, data + 1, size - 1);
  try {
    (void)tissueguard::cloud::load_cloud_file(path);
  } catch (const tissueguard::Error&) {
  }
  return 0;
}
