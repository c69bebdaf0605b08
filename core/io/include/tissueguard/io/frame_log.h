#pragma once
// The camera frames a session decided on, beside its episode record (frames.bin), so that
// the replay backend can feed them back bit for bit. Little-endian records:
//   file header: "TGFR" u32 version (1)
//   each frame:  u32 payload bytes, i64 index, i64 sequence, f64 stamp_s,
//                f64 base_from_camera[16] (column-major 4x4), i32 width, i32 height,
//                u32 n, f32 xyz[3n] (camera frame [m], NaN holes kept)
// Index 0 is the goal frame; the step lines of the record name the index they used.
// A torn last frame (a killed writer) is ignored by the reader.
#include <cstdio>
#include <string>
#include <vector>

#include "tissueguard/core/point_cloud.h"

namespace tissueguard::io {

class FrameLogWriter {
 public:
  explicit FrameLogWriter(const std::string& path);
  ~FrameLogWriter();
  FrameLogWriter(const FrameLogWriter&) = delete;
  FrameLogWriter& operator=(const FrameLogWriter&) = delete;
  /// Appends a frame and returns its index. Throws FormatError (e.g. disk full).
  long append(const CameraFrame& frame);

 private:
  std::string path_;
  std::FILE* file_{nullptr};
  long next_{0};
};

/// Reads every complete frame. Throws FormatError naming the file on a bad header.
std::vector<CameraFrame> read_frame_log(const std::string& path);
/// The same; `torn_bytes` receives the size of a torn tail (a record cut by a kill), which
/// the reader above drops without a word.
std::vector<CameraFrame> read_frame_log(const std::string& path, std::size_t* torn_bytes);

}  // namespace tissueguard::io
