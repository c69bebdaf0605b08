#pragma once
// The one lifecycle every hardware backend implements (after ros2_control):
//   configure  - read settings, allocate, connect; no motion
//   activate   - start streaming / enable; the device may move only after this
//   read       - refresh the measured state (called once per control tick)
//   write      - send the pending command (called once per control tick)
//   deactivate - stop commanding, hold, disconnect; safe to call twice
// Backends are not copyable: each owns a device connection.
namespace tissueguard::hw {

class Lifecycle {
 public:
  Lifecycle() = default;
  Lifecycle(const Lifecycle&) = delete;
  Lifecycle& operator=(const Lifecycle&) = delete;
  virtual ~Lifecycle() = default;

  virtual void configure() = 0;
  virtual void activate() = 0;
  virtual void read() = 0;
  virtual void write() = 0;
  virtual void deactivate() = 0;
};

}  // namespace tissueguard::hw
