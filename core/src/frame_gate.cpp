#include "tissueguard/core/frame_gate.h"

#include <cstdio>

namespace tissueguard {

FrameVerdict check_frame(const CameraFrame* frame, double now_s, double max_age_s,
                         const LastDecidedFrame& last) {
  FrameVerdict v;
  if (!frame) {
    v.reason = "camera silent: no frame received";
    return v;
  }
  if (!(frame->stamp_s > 0)) {
    v.reason = "camera frame has a zero stamp (invalid)";
    return v;
  }
  v.age_s = now_s - frame->stamp_s;
  if (v.age_s > max_age_s) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "camera stale: newest frame %.2f s old (limit %.2f s)", v.age_s,
                  max_age_s);
    v.reason = buf;
    return v;
  }
  if (frame->sequence == last.sequence || frame->stamp_s == last.stamp_s) {
    v.reason = "camera frozen: no new frame since the last decision";
    return v;
  }
  v.ok = true;
  return v;
}

}  // namespace tissueguard
