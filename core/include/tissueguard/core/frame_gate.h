#pragma once
// The gate every camera frame passes before the loop decides on it: a pure function of the
// frame, the session clock and the last frame decided on, so that a silent, invalid, stale
// or frozen camera is refused by one rule (tested without a camera).
#include <string>

#include "tissueguard/core/point_cloud.h"

namespace tissueguard {

/// What the gate remembers of the frame the loop last decided on.
struct LastDecidedFrame {
  long sequence{-1};   ///< CameraFrame::sequence; -1: none yet
  double stamp_s{-1};  ///< CameraFrame::stamp_s [s]; -1: none yet
};

struct FrameVerdict {
  bool ok{false};
  std::string reason;  ///< why not (a fault's text in the record); empty when ok
  double age_s{0};     ///< now - stamp [s] (0 without a frame or stamp)
};

/// Refuses, in this order: no frame ("camera silent"), a stamp that is not positive (invalid),
/// a frame older than `max_age_s` (stale), a frame whose sequence or stamp equals the last
/// decided one (frozen).
FrameVerdict check_frame(const CameraFrame* frame, double now_s, double max_age_s,
                         const LastDecidedFrame& last);

}  // namespace tissueguard
