#include "tissueguard/hw/replay/replay_backend.h"

#include <algorithm>
#include <filesystem>

#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_record.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/io/frame_log.h"

namespace tissueguard::hw::replay {

struct ReplayBackend::Impl {
  std::vector<RecordedStep> steps;
  std::vector<CameraFrame> frames;
  std::string scenario;
  std::size_t cursor{0};  // next recorded step to replay
  double clock{0};
  std::size_t divergences{0};
  long final_frame{-1};  // frames.bin index of the view the original's success was judged on
  double final_time_s{0};
  bool final_delivered{false};

  class Arm_ : public Arm {
   public:
    explicit Arm_(Impl& m) : m_(m) {}
    void configure() override {}
    void activate() override {}
    void read() override {
      const std::size_t i = std::min(m_.cursor, m_.steps.empty() ? 0 : m_.steps.size() - 1);
      if (!m_.steps.empty()) state_.measured = m_.steps[i].measured;
      // A recorded episode starts at t = 0; a zero stamp means "invalid", so clamp as the
      // simulated arm does.
      state_.stamp_s = m_.clock > 0 ? m_.clock : 1e-9;
      state_.connected = true;
      state_.operating = OperatingState::kEnabled;
      state_.homed = true;
    }
    void write() override {
      if (pending_.kind == CommandKind::kServo || pending_.kind == CommandKind::kMove) {
        // The command of the step just decided (the camera already moved the cursor on).
        const std::size_t i = m_.cursor == 0 ? 0 : m_.cursor - 1;
        if (i < m_.steps.size()) {
          const auto& rec = m_.steps[i];
          if ((rec.command != "servo" && rec.command != "move") ||
              (rec.goal.position_m - pending_.goal.position_m).norm() > 1e-9)
            ++m_.divergences;
        }
      }
      pending_ = {};
    }
    void deactivate() override {}
    std::string name() const override { return "replay"; }
    ArmState state() const override { return state_; }
    ArmLimits limits() const override { return {}; }
    void command(const ArmCommand& c) override { pending_ = c; }
    bool set_teleop(bool) override { return true; }

   private:
    Impl& m_;
    ArmState state_;
    ArmCommand pending_;
  };

  class Camera_ : public DepthCamera {
   public:
    explicit Camera_(Impl& m) : m_(m) {}
    void configure() override {}
    void activate() override {}
    void read() override {}
    void deactivate() override {}
    void trigger() override {
      if (m_.cursor >= m_.steps.size()) {
        // After the last step the camera shows, once, the view the original was judged on;
        // then the recording is over and the camera goes silent.
        if (m_.final_frame >= 0 && !m_.final_delivered &&
            m_.final_frame < static_cast<long>(m_.frames.size())) {
          latest_ = m_.frames[static_cast<std::size_t>(m_.final_frame)];
          m_.clock = std::max(m_.clock, m_.final_time_s);
          m_.final_delivered = true;
        }
        return;
      }
      const auto& s = m_.steps[m_.cursor];
      if (s.frame_index < 0 || s.frame_index >= static_cast<long>(m_.frames.size())) {
        ++m_.cursor;
        return;
      }
      latest_ = m_.frames[static_cast<std::size_t>(s.frame_index)];
      m_.clock = s.time_s;
      ++m_.cursor;
    }
    std::optional<CameraFrame> latest() const override { return latest_; }

   private:
    Impl& m_;
    std::optional<CameraFrame> latest_;
  };

  std::unique_ptr<Arm_> arm;
  std::unique_ptr<Camera_> camera;
};

ReplayBackend::ReplayBackend(const std::string& record) : impl_(std::make_unique<Impl>()) {
  namespace fs = std::filesystem;
  fs::path jsonl = fs::is_directory(record) ? fs::path(record) / "episode.jsonl" : fs::path(record);
  fs::path frames = jsonl.parent_path() / "frames.bin";
  auto lines = io::read_episode_record(jsonl.string());
  if (lines.empty() || lines.front().value("kind", "") != "header")
    throw FormatError(jsonl.string() + ":1: not an episode record (no header line)");
  impl_->scenario = io::header_from_json(lines.front(), jsonl.string() + ":1").scenario;
  impl_->frames = io::read_frame_log(frames.string());
  if (impl_->frames.empty()) throw FormatError(frames.string() + ": no goal frame");
  long number = 0;
  for (const auto& l : lines) {
    ++number;
    if (l.value("kind", "") == "final_frame") {
      impl_->final_frame = l.value("frame_index", -1L);
      impl_->final_time_s = l.value("time_s", 0.0);
      continue;
    }
    if (l.value("kind", "") != "step") continue;
    const io::StepRecord r =
        io::step_from_json(l, jsonl.string() + ":" + std::to_string(number) + ": step line");
    RecordedStep s;
    s.time_s = r.time_s;
    s.frame_index = r.frame_index;
    s.measured = r.measured;
    s.grasps_m = r.grasps_m;
    s.command = r.command.kind;
    if (r.command.goal) s.goal = *r.command.goal;
    s.request = r.request;
    impl_->steps.push_back(s);
  }
  if (impl_->steps.empty())
    throw FormatError(jsonl.string() + ": the record has no steps to replay");
  impl_->clock = impl_->steps.front().time_s - 1e-3;
  impl_->arm = std::make_unique<Impl::Arm_>(*impl_);
  impl_->camera = std::make_unique<Impl::Camera_>(*impl_);
}

ReplayBackend::~ReplayBackend() = default;
Arm& ReplayBackend::arm() { return *impl_->arm; }
DepthCamera& ReplayBackend::camera() { return *impl_->camera; }
CameraFrame ReplayBackend::goal_frame() const { return impl_->frames.front(); }
std::vector<Eigen::Vector3d> ReplayBackend::grasps_m() const {
  const std::size_t i = impl_->cursor == 0 ? 0 : impl_->cursor - 1;
  return impl_->steps[std::min(i, impl_->steps.size() - 1)].grasps_m;
}
double ReplayBackend::now_s() const { return impl_->clock; }
void ReplayBackend::advance(double dt_s) { impl_->clock += dt_s; }
const std::vector<RecordedStep>& ReplayBackend::steps() const { return impl_->steps; }
std::size_t ReplayBackend::divergences() const { return impl_->divergences; }
std::string ReplayBackend::scenario() const { return impl_->scenario; }

}  // namespace tissueguard::hw::replay
