// The `demo_recorder` component: a thin DDS adapter over pbd::recorder::DemoRecorder.
//   robot/state + recorder/control → demos/raw (reliable, transient-local, keyed by dataset + index) + dataset folder.
// A discarded demonstration that had been published is withdrawn by publishing its instance again with length 0
// (the runtime has no dispose): the preprocessor forgets that index.
#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/recorder/demo_recorder.hpp>
#include <pbd/recorder/segmentation_params.hpp>
#include <pbd/topic_traits.hpp>

#include <memory>

namespace pbd::recorder {

/// The segmentation parameters (SegmentationParams, declared by pbd/recorder/segmentation_params.hpp, shared with
/// vision_demo_capture) and the robot's.
struct DemoRecorderParams : SegmentationParams {
  std::string robot_id = "ur10";
  std::string space = "tcp";
  bool allow_outside_freedrive = false;
  double expected_rate_hz = 125.0;
};

/// robot/state as the recorder reads it: best effort like every state stream, but a queue of 256 samples (0.5 s at
/// 500 Hz) instead of the newest one only. Every sample of a take counts (a gap refuses the take), and a recorder
/// whose executor is descheduled for a few periods (a loaded machine; across machines in lockstep the states may
/// arrive after the clock's tick) would otherwise lose all but the last of them.
inline pbd::QosSpec recorder_state_qos() {
  pbd::QosSpec q = pbd::QosSpec::state_stream();
  q.depth = 256;
  return q;
}

class DemoRecorderComponent : public pbd::ComponentWith<DemoRecorderParams> {
public:
  static void declare(pbd::Declare<DemoRecorderComponent>& d) {
    d.type("demo_recorder", "Records demonstrations from robot/state (TCP pose, joints) segmented by recorder/control, "
                            "the teach button or motion onset/stillness; publishes each on demos/raw and writes it "
                            "to the dataset folder at once; refuses bad takes by index with the reason")
        .param("robot_id", &Params::robot_id, "robot whose state is recorded (robot/state key)")
        .choice("space", &Params::space, {"tcp", "joints"}, "what demos/raw positions hold: TCP position (dim 3) or joints (dim 6)")
        .param("allow_outside_freedrive", &Params::allow_outside_freedrive, "accept samples taken outside freedrive")
        .param("expected_rate_hz", &Params::expected_rate_hz, "Hz", 1.0, 2000.0, "state rate the buffers are reserved for");
    declare_segmentation_params(d, {{"manual", "teach_button", "motion"}, "arm", "state samples"});
    d.read("state", &DemoRecorderComponent::state_in_, "robot/state", recorder_state_qos(), "robot state samples")
        .read("control", &DemoRecorderComponent::control_in_, "recorder/control", pbd::QosSpec::event(),
              "start / stop / discard / save")
        .write("demos", &DemoRecorderComponent::demos_out_, "demos/raw", pbd::QosSpec::latched(),
               "each saved demonstration (key: dataset, index)");
  }

  void on_configure() override {
    const Params& p = params();
    RecorderConfig c = recorder_config(p);   // throws std::invalid_argument naming a bad segmentation
    c.robot_id = p.robot_id;
    c.allow_outside_freedrive = p.allow_outside_freedrive;
    c.expected_rate_hz = p.expected_rate_hz;
    rec_ = std::make_unique<DemoRecorder>(c);   // throws std::invalid_argument naming the parameter
    joints_ = p.space == "joints";
    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
      if (!params().robot_id.empty() && s.robot_id() != params().robot_id) return;
      StateSample x;
      x.time_s = s.controller_time_s();
      x.stamp_ns = s.stamp_ns();
      const auto& tp = s.tcp_pose();
      x.tcp_pose = {tp.position().x(), tp.position().y(), tp.position().z(),
                    tp.rotation().x(), tp.rotation().y(), tp.rotation().z()};
      for (int i = 0; i < 6; ++i) x.q[i] = s.q()[i];
      x.robot_status_bits = s.robot_status_bits();
      x.freedrive = s.freedrive();
      x.protective_stop = s.protective_stop();
      const FeedResult r = rec_->feed(x);
      if (r.started) log().info("recording " + rec_->current_dataset() + " demo " + std::to_string(rec_->current_index()));
      if (r.finished) drain();
    });
    control_in_.on_sample([this](const pbd::msg::RecorderControl& m, const pbd::SampleInfo&) {
      if (!m.robot_id().empty() && !params().robot_id.empty() && m.robot_id() != params().robot_id) return;
      Control ctl;
      ctl.action = static_cast<Action>(static_cast<int>(m.action()));   // same order: start, stop, discard, save
      ctl.dataset = m.dataset();
      ctl.demo_index = m.demo_index();
      const ControlResult r = rec_->control(ctl);
      (r.ok ? log().info(std::string(to_string(ctl.action)) + ": " + r.message)
            : log().warn(std::string(to_string(ctl.action)) + " refused: " + r.message));
      drain();
    });
  }

  void on_cleanup() override { rec_.reset(); }

private:
  void drain() {
    for (Outcome& o : rec_->take_outcomes()) {
      switch (o.kind) {
        case OutcomeKind::Saved: {
          const pbd::msg::Demonstration m = pbd::lab::to_msg(o.demo, joints_);
          const pbd::WriteResult w = demos_out_.write(m);
          log().info("demo " + std::to_string(o.index) + " of " + o.dataset + ": " + std::to_string(o.demo.length()) +
                     " samples, published (" + pbd::to_string(w) + ")" +
                     (o.files.empty() ? std::string() : ", written to " + o.files[0]) +
                     (o.write_error.empty() ? std::string() : "; write error: " + o.write_error));
          break;
        }
        case OutcomeKind::Refused: log().warn(o.detail); break;
        case OutcomeKind::Accepted: log().info(o.detail.empty() ? "demo accepted, waiting for SAVE" : o.detail); break;
        case OutcomeKind::Discarded:
          log().info("demo " + std::to_string(o.index) + " of " + o.dataset + " discarded");
          if (o.was_saved) {
            pbd::msg::Demonstration m;
            m.schema_version(pbd::TopicTraits<pbd::msg::Demonstration>::schema_version);
            m.dataset(o.dataset);
            m.index(o.index);
            m.robot_id(params().robot_id);
            m.source("discarded");
            demos_out_.write(m);   // length 0: withdrawn
          }
          break;
      }
    }
  }

  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::RecorderControl> control_in_;
  pbd::Output<pbd::msg::Demonstration> demos_out_;
  std::unique_ptr<DemoRecorder> rec_;
  bool joints_ = false;
};

}  // namespace pbd::recorder

PBD_REGISTER_COMPONENT(pbd::recorder::DemoRecorderComponent)
