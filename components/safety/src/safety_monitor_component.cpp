// The `safety_monitor` component: a thin DDS adapter over pbd::safety::SafetyMonitor (its own process by default:
// see config/compositions/sim_lab_safety.yaml).
//   kinect/depth + robot/state → SafetyMonitor::process() per frame, ::tick() at status_rate_hz → safety/status
//   (deadline QoS: a reader is told when the monitor goes silent; the executor stops on a missing status).
// Background: learned from the first `background_frames` frames after configure/activation (the workcell must be
// empty of people then; the arm may move — each frame is taken with the robot state of its moment); until then the
// status is Stop ("learning the background"). With `background_dump` (a fakenect dump folder of the empty workcell
// without the arm) it is learned from that folder at configure instead, and the frames after activation are not.
// Calibration: `camera_pose` (camera-to-base, [x, y, z, rx, ry, rz]) and `calibration_residual` (> 0, required: the
// sensor uncertainty Z_d is never silently 0).
// Faults latch (zone Stop, scale 0, sensor_ok false) until an explicit SAFETY_RESTART on safety/control or the
// lifecycle (deactivate + activate); the executor, which latches on sensor_ok false, is then started again with
// EXECUTOR_START on executor/control.
//
// NOT a safety function: a Kinect over DDS is not a safety-rated sensor. This is an additional layer following the
// ISO/TS 15066 (ISO 10218-2:2025) speed-and-separation formula, above the robot's own safety functions and the
// bridge's command horizon.
#include <pbd/component.hpp>
#include <pbd/msg/Robot.h>
#include <pbd/msg/Sensing.h>
#include <pbd/safety/monitor.hpp>
#include <pbd/scene/background_dump.hpp>
#include <pbd/topic_traits.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <memory>
#include <mutex>

namespace pbd::safety {

struct SafetyMonitorParams {
  std::string robot_id = "ur10";                   // robot protected (key of robot/state, safety/status)
  std::string model = "ur10";                      // kinematics of the self-filter and v_r
  std::vector<double> camera_pose;                 // camera-to-base [x, y, z, rx, ry, rz] (m, rad): the calibration (required)
  double calibration_residual = 0;                 // residual of the calibration [m] (required, > 0)
  std::vector<double> intrinsics{594.21, 591.04, 339.5, 242.7};   // fx, fy, cx, cy [px]
  std::vector<double> tcp{0, 0, 0, 0, 0, 0};       // TCP offset in the flange frame [m, rad]
  double tool_radius = 0;                          // > 0: a tool capsule flange -> TCP [m]
  int64_t background_frames = 30;                  // frames of the empty cell learned after activation
  std::string background_dump;                     // a fakenect dump folder of the empty cell (wins over background_frames)
  double status_rate_hz = 100;                     // tick rate between frames [Hz]
  // separation (ISO/TS 15066)
  double reaction_time_s = 0.15;
  double deceleration = 0.5;                       // the executor's deceleration limit / speedl acceleration, the smaller [m/s^2]
  double stop_delay_s = 0.0;
  double robot_max_speed = 0.25;                   // the arm's largest TCP speed at scale 1 [m/s] (the executor's limit)
  double intrusion_distance = 0.2;                 // C [m]
  double robot_uncertainty = 0.01;                 // Z_r [m]
  // zones
  double hysteresis = 0.10;
  double dwell_s = 1.0;
  double ramp_rate = 0.5;
  double overspeed_tolerance = 0.1;
  // filter
  double foreground_margin = 0.03;
  double self_filter_margin = 0.05;
  double max_range = 6.0;
  bool occlusion = true;
  std::vector<double> monitored_space;             // [x_min, x_max, y_min, y_max, z_min, z_max] base frame [m]; empty: not watched
  // faults
  double frame_period_s = 1.0 / 30.0;
  double max_missed_periods = 3.0;
  double min_valid_fraction = 0.5;
  double processing_deadline_s = 0.02;
  double robot_state_max_age_s = 0.05;
};

class SafetyMonitorComponent : public pbd::ComponentWith<SafetyMonitorParams> {
public:
  static void declare(pbd::Declare<SafetyMonitorComponent>& d) {
    d.type("safety_monitor", "Kinect speed-and-separation monitor (not a safety-rated function): kinect/depth + "
                             "robot/state -> safety/status (speed scale, distance, zone); faults latch until SAFETY_RESTART")
        .param("robot_id", &Params::robot_id, "robot protected (key of robot/state and safety/status)")
        .choice("model", &Params::model, {"ur10", "ur10e"}, "kinematics of the self-filter and of v_r")
        .param("camera_pose", &Params::camera_pose, "m, rad", -10.0, 10.0,
               "camera-to-base transform [x, y, z, rx, ry, rz] from the calibration (required)")
        .param("calibration_residual", &Params::calibration_residual, "m", 0.0, 1.0,
               "residual of the calibration, part of Z_d (required, > 0)")
        .param("intrinsics", &Params::intrinsics, "px", 0.0, 1e5, "depth intrinsics fx, fy, cx, cy")
        .param("tcp", &Params::tcp, "m, rad", -7.0, 7.0, "TCP offset in the flange frame")
        .param("tool_radius", &Params::tool_radius, "m", 0.0, 0.5, "> 0: a tool capsule flange -> TCP is part of the arm")
        .param("background_frames", &Params::background_frames, "1", 1.0, 10000.0,
               "frames of the empty workcell learned after activation (nobody in view); not used with background_dump")
        .param("background_dump", &Params::background_dump,
               "fakenect dump folder of the empty workcell, no people and no arm in view (`pbd scene FILE --background -o DIR`): "
               "the background is learned from it at configure, instead of from the frames after activation; empty: those")
        .param("status_rate_hz", &Params::status_rate_hz, "Hz", 1.0, 1000.0, "safety/status rate between frames (fault checks)")
        .param("reaction_time_s", &Params::reaction_time_s, "s", 0.0, 5.0, "T_r: sensing + processing + command")
        .param("deceleration", &Params::deceleration, "m/s^2", 0.01, 20.0,
               "the robot's deceleration limit (the smaller of the executor's and the speedl acceleration)")
        .param("stop_delay_s", &Params::stop_delay_s, "s", 0.0, 5.0, "controller latency before braking")
        .param("robot_max_speed", &Params::robot_max_speed, "m/s", 0.001, 5.0, "the arm's TCP speed at scale 1")
        .param("intrusion_distance", &Params::intrusion_distance, "m", 0.0, 2.0, "C (ISO 13855)")
        .param("robot_uncertainty", &Params::robot_uncertainty, "m", 0.0, 1.0, "Z_r")
        .param("hysteresis", &Params::hysteresis, "m", 0.0, 2.0, "extra distance to leave a zone")
        .param("dwell_s", &Params::dwell_s, "s", 0.0, 60.0, "time the extra distance must hold")
        .param("ramp_rate", &Params::ramp_rate, "1/s", 0.01, 100.0, "speed scale increase per second")
        .param("overspeed_tolerance", &Params::overspeed_tolerance, "m/s", 0.0, 5.0, "v_r above v_max by more: stop")
        .param("foreground_margin", &Params::foreground_margin, "m", 0.0, 1.0, "nearer than the background by more: foreground")
        .param("self_filter_margin", &Params::self_filter_margin, "m", 0.0, 1.0, "points this near a link capsule are the arm")
        .param("max_range", &Params::max_range, "m", 0.5, 20.0, "readings farther are ignored")
        .param("occlusion", &Params::occlusion, "space hidden behind foreground objects counts as occupied")
        .param("monitored_space", &Params::monitored_space, "m", -50.0, 50.0,
               "watched box in the base frame [x_min, x_max, y_min, y_max, z_min, z_max] (inside the walls, z_min the floor): the "
               "space in it the camera cannot see behind the background (furniture) counts as occupied; empty: not watched (warned)")
        .param("frame_period_s", &Params::frame_period_s, "s", 0.001, 1.0, "the camera's frame period")
        .param("max_missed_periods", &Params::max_missed_periods, "1", 1.0, 100.0, "no fresh frame this many periods: fault")
        .param("min_valid_fraction", &Params::min_valid_fraction, "1", 0.0, 1.0, "fewer valid pixels: fault")
        .param("processing_deadline_s", &Params::processing_deadline_s, "s", 0.001, 10.0, "per-frame processing over this: fault")
        .param("robot_state_max_age_s", &Params::robot_state_max_age_s, "s", 0.001, 10.0, "older robot state: fault")
        .read("depth", &SafetyMonitorComponent::depth_in_, "kinect/depth", pbd::QosSpec::large_frame(), "depth frames")
        .required()
        .read("state", &SafetyMonitorComponent::state_in_, "robot/state", pbd::QosSpec::state_stream(),
              "joint positions and speeds of the arm")
        .inline_delivery()
        .read("control", &SafetyMonitorComponent::control_in_, "safety/control", pbd::QosSpec::event(),
              "SAFETY_RESTART clears a latched fault")
        .write("status", &SafetyMonitorComponent::status_out_, "safety/status", pbd::QosSpec::heartbeat(0.1),
               "speed scale, distance, zone, sensor health (offered deadline 0.1 s: missing => stop)");
  }

  void on_configure() override {
    const Params& p = params();
    MonitorConfig c;
    if (p.camera_pose.size() != 6)
      throw std::invalid_argument("parameter `camera_pose`: needs 6 values [x, y, z, rx, ry, rz] (the calibration), got " +
                                  std::to_string(p.camera_pose.size()));
    if (!(p.calibration_residual > 0))
      throw std::invalid_argument("parameter `calibration_residual`: required and > 0 [m] (the calibration's residual), got " +
                                  std::to_string(p.calibration_residual));
    if (p.intrinsics.size() != 4) throw std::invalid_argument("parameter `intrinsics`: needs 4 values fx, fy, cx, cy [px]");
    if (p.tcp.size() != 6) throw std::invalid_argument("parameter `tcp`: needs 6 values [x, y, z, rx, ry, rz]");
    if (!p.monitored_space.empty() && p.monitored_space.size() != 6)
      throw std::invalid_argument("parameter `monitored_space`: needs 6 values [x_min, x_max, y_min, y_max, z_min, z_max] [m] (or none), got " +
                                  std::to_string(p.monitored_space.size()));
    if (p.monitored_space.size() == 6) {
      const auto& b = p.monitored_space;
      for (int k = 0; k < 3; ++k)
        if (!(b[2 * k + 1] > b[2 * k]))
          throw std::invalid_argument("parameter `monitored_space`: " + std::string("xyz").substr(k, 1) + "_max " +
                                      std::to_string(b[2 * k + 1]) + " must be above " + std::string("xyz").substr(k, 1) + "_min " +
                                      std::to_string(b[2 * k]));
      c.monitored_space = {b[0], b[1], b[2], b[3], b[4], b[5]};
    }
    ur::Vec6 pose{}, tcp{};
    for (int i = 0; i < 6; ++i) {
      pose[i] = p.camera_pose[i];
      tcp[i] = p.tcp[i];
    }
    c.camera_to_base = ur::pose_to_transform(pose);
    c.intrinsics = {p.intrinsics[0], p.intrinsics[1], p.intrinsics[2], p.intrinsics[3]};
    c.model = p.model == "ur10e" ? ur::Model::UR10e : ur::Model::UR10;
    c.tcp = tcp;
    c.tool_radius = p.tool_radius;
    c.separation.reaction_time = p.reaction_time_s;
    c.separation.deceleration = p.deceleration;
    c.separation.stop_delay = p.stop_delay_s;
    c.separation.robot_max_speed = p.robot_max_speed;
    c.separation.intrusion_distance = p.intrusion_distance;
    c.separation.robot_uncertainty = p.robot_uncertainty;
    c.sensor.calibration_residual = p.calibration_residual;
    c.zones.hysteresis = p.hysteresis;
    c.zones.dwell = p.dwell_s;
    c.zones.ramp_rate = p.ramp_rate;
    c.zones.overspeed_tolerance = p.overspeed_tolerance;
    c.filter.foreground_margin = p.foreground_margin;
    c.filter.self_filter_margin = p.self_filter_margin;
    c.filter.max_range = p.max_range;
    c.filter.occlusion = p.occlusion;
    c.faults.frame_period = p.frame_period_s;
    c.faults.max_missed_periods = p.max_missed_periods;
    c.faults.min_valid_fraction = p.min_valid_fraction;
    c.faults.processing_deadline = p.processing_deadline_s;
    c.faults.robot_state_max_age = p.robot_state_max_age_s;
    monitor_ = std::make_unique<SafetyMonitor>(c, clock().now_ns());   // throws std::invalid_argument naming the field
    bg_frames_ = 0;
    reported_ = false;
    if (c.monitored_space.empty())
      log().warn("parameter `monitored_space` not set: a person wholly hidden behind furniture is not seen (set the box the "
                 "arm's cell occupies, inside the walls, to count the space the camera cannot see as occupied)");
    if (!p.background_dump.empty()) {   // throws std::invalid_argument naming the folder / file: configure fails
      const scene::BackgroundDumpReport b = scene::learn_background_from_dump(*monitor_, p.background_dump);
      char line[200];
      std::snprintf(line, sizeof line, "background learned from the dump %s: %d frames, %.1f %% of the pixels known "
                    "(background_frames not used)", p.background_dump.c_str(), b.frames, 100 * b.coverage);
      log().info(line);
    }
    status_.schema_version(pbd::TopicTraits<pbd::msg::SafetyStatus>::schema_version);
    status_.robot_id(p.robot_id);
    status_.monitor(ctx().name());
    status_.reason().reserve(200);

    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
      if (s.robot_id() != params().robot_id) return;
      std::lock_guard<std::mutex> l(mu_);
      for (int i = 0; i < 6; ++i) {
        robot_.q[i] = s.q()[i];
        robot_.qd[i] = s.qd()[i];
      }
      robot_.stamp_ns = clock().now_ns();
      robot_.valid = true;
    });
    depth_in_.on_sample([this](const pbd::msg::DepthFrame& f, const pbd::SampleInfo&) { on_frame(f); });
    control_in_.on_sample([this](const pbd::msg::SafetyControl& m, const pbd::SampleInfo&) {
      if (!m.robot_id().empty() && m.robot_id() != params().robot_id) return;
      if (m.command() != pbd::msg::SAFETY_RESTART) return;
      std::lock_guard<std::mutex> l(mu_);
      const bool was = monitor_->latched();
      monitor_->restart(clock().now_ns());
      log().info(std::string("restarted by request") + (m.request_id().empty() ? "" : " " + m.request_id()) +
                 (was ? ": latched fault cleared" : ""));
      publish_locked(monitor_->last());
    });
  }

  void on_activate() override {
    std::lock_guard<std::mutex> l(mu_);
    monitor_->restart(clock().now_ns());   // the lifecycle is an explicit restart too
    timer_ = ctx().every(std::chrono::nanoseconds(static_cast<int64_t>(std::llround(1e9 / params().status_rate_hz))), [this] {
      std::lock_guard<std::mutex> g(mu_);
      if (!monitor_->background_ready()) {
        publish_learning_locked();
        return;
      }
      publish_locked(monitor_->tick(robot_, clock().now_ns()));
    });
  }
  void on_deactivate() override { ctx().cancel(timer_); }
  void on_cleanup() override { monitor_.reset(); }

private:
  void on_frame(const pbd::msg::DepthFrame& f) {
    std::lock_guard<std::mutex> l(mu_);
    DepthImageView v;
    v.data = f.depth().size() == static_cast<size_t>(f.width()) * f.height() ? f.depth().data() : nullptr;
    v.width = static_cast<int>(f.width());
    v.height = static_cast<int>(f.height());
    v.seq = f.seq();
    v.stamp_ns = f.stamp_ns();
    // A header that cannot be right (seq far beyond the last or beyond 2^32 — 4.5 years at 30 Hz —, a stamp in the future) is refused with a warning: the
    // core would otherwise take its seq as the newest and ignore every later frame as not fresh.
    const int64_t now = clock().now_ns();
    if ((last_seq_ && f.seq() > last_seq_ + 1000000) || f.seq() > (1ULL << 32) || f.stamp_ns() > now + 1000000000LL) {
      if (bad_headers_++ < 5)
        log().warn(depth_in_.topic() + ": frame refused: seq " + std::to_string(f.seq()) + " (last " + std::to_string(last_seq_) +
                   "), stamp " + std::to_string((f.stamp_ns() - now) * 1e-9) + " s from now");
      return;
    }
    last_seq_ = f.seq();
    if (!intrinsics_checked_) {
      intrinsics_checked_ = true;
      const Intrinsics& in = monitor_->config().intrinsics;
      if (std::abs(f.intrinsics().fx() - in.fx) > 1e-3 || std::abs(f.intrinsics().fy() - in.fy) > 1e-3 ||
          std::abs(f.intrinsics().cx() - in.cx) > 1e-3 || std::abs(f.intrinsics().cy() - in.cy) > 1e-3)
        log().warn("camera " + f.camera_id() + " reports other intrinsics than the parameter `intrinsics`: the parameter is used");
    }
    if (!monitor_->background_ready()) {
      if (v.data && robot_.valid && monitor_->add_background_frame(v, robot_)) ++bg_frames_;
      if (bg_frames_ >= params().background_frames) {
        monitor_->finish_background();
        monitor_->restart(clock().now_ns());
        char line[160];
        std::snprintf(line, sizeof line, "background learned from %d frames: %.1f %% of the pixels known, %.1f %% only next to the arm",
                      bg_frames_, 100 * monitor_->background_coverage(), 100 * monitor_->background_arm_fraction());
        log().info(line);
      }
      publish_learning_locked();
      return;
    }
    if (!reported_ && robot_.valid) report_unobserved_locked();
    publish_locked(monitor_->process(v, robot_, clock().now_ns()));
  }
  // The setup report, once the background is known and the arm's pose too: how near the unobserved space in the
  // monitored space comes to the arm; a warning when within the protective distance at robot_max_speed.
  void report_unobserved_locked() {
    reported_ = true;
    const UnobservedReport r = monitor_->unobserved_report(robot_.q);
    if (!r.watched) return;
    if (r.within_protective) log().warn(r.text);
    else log().info(r.text);
  }

  void publish_learning_locked() {
    SafetyResult r;
    r.stamp_ns = clock().now_ns();
    r.zone = Zone::Stop;
    r.sensor_ok = true;   // not a fault: nothing may move until the background is known (scale 0)
    std::snprintf(r.reason_text, sizeof r.reason_text, "learning the background (%d of %lld frames%s)", bg_frames_,
                  static_cast<long long>(params().background_frames), robot_.valid ? "" : ", waiting for robot/state");
    publish_locked(r);
  }

  void publish_locked(const SafetyResult& r) {
    if (r.fault != last_fault_) {
      last_fault_ = r.fault;
      if (r.fault != Fault::None) log().warn(r.reason_text);
    }
    if (r.zone != last_zone_) {
      last_zone_ = r.zone;
      log().info(std::string("zone ") + zone_name(r.zone) + ": " + r.reason_text);
    }
    status_.seq(status_.seq() + 1);
    status_.stamp_ns(clock().now_ns());
    status_.frame_stamp_ns(r.frame_stamp_ns);
    status_.min_distance(r.min_distance);
    status_.protective_distance(r.protective_distance);
    status_.max_speed(r.max_speed);
    status_.speed_scale(r.speed_scale);
    status_.zone(static_cast<pbd::msg::SafetyZone>(static_cast<int>(r.zone)));
    status_.sensor_ok(r.sensor_ok && r.fault == Fault::None);
    status_.valid_fraction(r.valid_fraction);
    status_.reason(r.reason_text);
    status_out_.write(status_);
  }

  pbd::Input<pbd::msg::DepthFrame> depth_in_;
  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::SafetyControl> control_in_;
  pbd::Output<pbd::msg::SafetyStatus> status_out_;
  std::mutex mu_;   // the inline robot/state callback runs on the receiving thread
  std::unique_ptr<SafetyMonitor> monitor_;
  RobotState robot_;
  pbd::msg::SafetyStatus status_;
  int bg_frames_ = 0;
  uint64_t last_seq_ = 0;
  uint64_t bad_headers_ = 0;
  bool intrinsics_checked_ = false;
  bool reported_ = false;   // the setup report (unobserved space) was logged
  Fault last_fault_ = Fault::None;
  Zone last_zone_ = Zone::Stop;
  pbd::TimerId timer_ = 0;
};

}  // namespace pbd::safety

PBD_REGISTER_COMPONENT(pbd::safety::SafetyMonitorComponent)
