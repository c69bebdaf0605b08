#include "tissueguard/hw/replay/replay_backend.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "tissueguard/core/error.h"
#include "tissueguard/io/episode_record.h"
#include "tissueguard/io/episode_schema.h"
#include "tissueguard/io/frame_log.h"

namespace tissueguard::hw::replay {

namespace {
// The largest coordinate of a tissue scene [m], for the record's grasp points.
constexpr double kMaxSceneCoordinateM = 10.0;
}  // namespace

struct ReplayBackend::Impl {
  std::vector<RecordedStep> steps;
  std::vector<CameraFrame> frames;
  std::string scenario;
  std::size_t cursor{0};  // next recorded step to replay
  double clock{0};
  std::size_t divergences{0};
  std::size_t torn_frame_bytes{0};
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
    CommandResult write_command() override {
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
      return CommandResult::sent();  // a divergence is counted, never refused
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
  if (lines.empty() || io::kind_of(lines.front()) != "header")
    throw FormatError(jsonl.string() + ":1: not an episode record (no header line)");
  impl_->scenario = io::header_from_json(lines.front(), jsonl.string() + ":1").scenario;
  std::size_t torn = 0;
  impl_->frames = io::read_frame_log(frames.string(), &torn);
  if (impl_->frames.empty()) throw FormatError(frames.string() + ": no goal frame");
  impl_->torn_frame_bytes = torn;
  const long frame_count = static_cast<long>(impl_->frames.size());
  // A record is checked whole before anything replays: a step that would be skipped or
  // reordered silently is a record that does not say what happened.
  auto frame_problem = [&](long index) -> std::string {
    if (index >= 0 && index < frame_count) return "";
    return "frame index " + std::to_string(index) + " is not in frames.bin (" +
           std::to_string(frame_count) + " frames" +
           (torn > 0 ? ", and a torn tail of " + std::to_string(torn) + " bytes" : "") + ")";
  };
  long number = 0;
  int last_step = -1;
  for (const auto& l : lines) {
    ++number;
    const std::string where = jsonl.string() + ":" + std::to_string(number);
    if (io::kind_of(l) == "final_frame") {
      const auto index = l.find("frame_index");
      const auto time = l.find("time_s");
      if (index == l.end() || !index->is_number_integer() || time == l.end() ||
          !time->is_number())
        throw FormatError(where + ": final_frame: frame_index and time_s must be numbers");
      impl_->final_frame = index->get<long>();
      impl_->final_time_s = time->get<double>();
      if (const std::string why = frame_problem(impl_->final_frame); !why.empty())
        throw FormatError(where + ": final_frame: " + why);
      if (!std::isfinite(impl_->final_time_s))
        throw FormatError(where + ": final_frame: time_s is not finite");
      continue;
    }
    if (io::kind_of(l) != "step") continue;
    const io::StepRecord r = io::step_from_json(l, where + ": step line");
    if (const std::string why = frame_problem(r.frame_index); !why.empty())
      throw FormatError(where + ": step " + std::to_string(r.step) + ": " + why);
    if (!std::isfinite(r.time_s) || r.time_s < 0)
      throw FormatError(where + ": step " + std::to_string(r.step) + ": time_s is not a time");
    if (!impl_->steps.empty()) {
      if (r.step <= last_step)
        throw FormatError(where + ": step " + std::to_string(r.step) + " follows step " +
                          std::to_string(last_step) + " (steps must increase)");
      if (r.time_s < impl_->steps.back().time_s)
        throw FormatError(where + ": step " + std::to_string(r.step) + " is earlier (" +
                          std::to_string(r.time_s) + " s) than the step before it");
    }
    last_step = r.step;
    if (!r.measured.valid())
      throw FormatError(where + ": step " + std::to_string(r.step) +
                        ": measured pose is not finite or its quaternion is not unit");
    for (const auto& g : r.grasps_m)
      if (!g.allFinite() || g.cwiseAbs().maxCoeff() > kMaxSceneCoordinateM)
        throw FormatError(where + ": step " + std::to_string(r.step) +
                          ": a grasp point is not finite or beyond " +
                          std::to_string(kMaxSceneCoordinateM) + " m");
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
std::size_t ReplayBackend::torn_frame_bytes() const { return impl_->torn_frame_bytes; }
std::string ReplayBackend::scenario() const { return impl_->scenario; }

}  // namespace tissueguard::hw::replay
