#include "tissueguard/io/frame_log.h"

#include <cerrno>
#include <cstdint>
#include <cstring>
#include <fstream>

#include "tissueguard/core/error.h"

namespace tissueguard::io {

namespace {
constexpr char kMagic[4] = {'T', 'G', 'F', 'R'};
constexpr std::uint32_t kVersion = 1;

template <typename T>
void put(std::string& b, const T& v) {
  b.append(reinterpret_cast<const char*>(&v), sizeof(T));
}
template <typename T>
bool get(const char*& p, const char* end, T& v) {
  if (end - p < static_cast<long>(sizeof(T))) return false;
  std::memcpy(&v, p, sizeof(T));
  p += sizeof(T);
  return true;
}
}  // namespace

FrameLogWriter::FrameLogWriter(const std::string& path) : path_(path) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw FormatError(path + ": cannot create frame log: " + std::strerror(errno));
  std::string h(kMagic, 4);
  put(h, kVersion);
  if (std::fwrite(h.data(), 1, h.size(), file_) != h.size() || std::fflush(file_) != 0)
    throw FormatError(path + ": cannot write frame log header: " + std::strerror(errno));
}

FrameLogWriter::~FrameLogWriter() {
  if (file_) std::fclose(file_);
}

long FrameLogWriter::append(const CameraFrame& f) {
  std::string b;
  const long index = next_;
  put(b, static_cast<std::int64_t>(index));
  put(b, static_cast<std::int64_t>(f.sequence));
  put(b, f.stamp_s);
  const Eigen::Matrix4d m = f.base_from_camera.matrix();
  for (int i = 0; i < 16; ++i) put(b, m.data()[i]);
  put(b, static_cast<std::int32_t>(f.width));
  put(b, static_cast<std::int32_t>(f.height));
  put(b, static_cast<std::uint32_t>(f.points_m.cols()));
  b.append(reinterpret_cast<const char*>(f.points_m.data()),
           sizeof(float) * 3 * static_cast<std::size_t>(f.points_m.cols()));
  std::string rec;
  put(rec, static_cast<std::uint32_t>(b.size()));
  rec += b;
  if (std::fwrite(rec.data(), 1, rec.size(), file_) != rec.size() || std::fflush(file_) != 0)
    throw FormatError(path_ + ": cannot append frame " + std::to_string(index) + ": " +
                      std::strerror(errno));
  ++next_;
  return index;
}

std::vector<CameraFrame> read_frame_log(const std::string& path) {
  return read_frame_log(path, nullptr);
}

std::vector<CameraFrame> read_frame_log(const std::string& path, std::size_t* torn_bytes) {
  if (torn_bytes) *torn_bytes = 0;
  std::ifstream in(path, std::ios::binary);
  if (!in) throw FormatError(path + ": cannot open frame log");
  std::string data((std::istreambuf_iterator<char>(in)), {});
  if (data.size() < 8 || std::memcmp(data.data(), kMagic, 4) != 0)
    throw FormatError(path + ": not a frame log (bad magic)");
  std::uint32_t version = 0;
  std::memcpy(&version, data.data() + 4, 4);
  if (version != kVersion) throw FormatError(path + ": frame log version " + std::to_string(version) + " unknown");
  std::vector<CameraFrame> out;
  const char* p = data.data() + 8;
  const char* end = data.data() + data.size();
  while (p < end) {
    std::uint32_t bytes = 0;
    const char* record = p;
    if (!get(p, end, bytes) || end - p < static_cast<long>(bytes)) {  // torn tail
      if (torn_bytes) *torn_bytes = static_cast<std::size_t>(end - record);
      break;
    }
    const char* q = p;
    const char* rend = p + bytes;
    std::int64_t index = 0, seq = 0;
    double stamp = 0;
    double m[16];
    std::int32_t w = 0, h = 0;
    std::uint32_t n = 0;
    bool ok = get(q, rend, index) && get(q, rend, seq) && get(q, rend, stamp);
    for (double& v : m) ok = ok && get(q, rend, v);
    ok = ok && get(q, rend, w) && get(q, rend, h) && get(q, rend, n);
    if (!ok || rend - q != static_cast<long>(sizeof(float) * 3 * n))
      throw FormatError(path + ": frame " + std::to_string(out.size()) + " is malformed");
    CameraFrame f;
    f.sequence = seq;
    f.stamp_s = stamp;
    f.base_from_camera.matrix() = Eigen::Map<const Eigen::Matrix4d>(m);
    f.width = w;
    f.height = h;
    f.points_m.resize(3, n);
    std::memcpy(f.points_m.data(), q, sizeof(float) * 3 * n);
    out.push_back(std::move(f));
    p = rend;
  }
  return out;
}

}  // namespace tissueguard::io
