// The `ds_policy_executor` component: a thin DDS adapter over pbd::executor::DsPolicy.
//   models/ds + robot/state + task/target (+ safety/status) + executor/control → robot/cmd_twist (Cartesian) or
//   robot/cmd_joint_velocity (joint space), both `.motion()` ports, and executor/status at status_rate_hz and on
//   every state change.
// Rate: one step per robot/state sample (inline delivery: the command answers the state it was computed from, which
// is also what keeps a lockstep simulator in step); dt is the controller-time difference of consecutive states. A
// stopped state stream is caught by robot/state's max_age (on_stale): one step on the process clock, which gives
// the zero command and Stopped (stale state) within max_state_age_s. Armed only by EXECUTOR_START on
// executor/control (ctx().arm_motion(true) + policy.start()); every activation comes up idle and disarmed.
#include <pbd/component.hpp>
#include <pbd/executor/ds_policy.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/msg/Execution.h>
#include <pbd/msg/Sensing.h>
#include <pbd/topic_traits.hpp>

#include <algorithm>
#include <array>
#include <cstdio>
#include <chrono>
#include <cmath>
#include <memory>
#include <mutex>

namespace pbd::executor {

struct DsPolicyExecutorParams {
  std::string robot_id = "ur10";
  std::string model_name;              // empty: the newest model
  std::string space = "cartesian";
  std::string arm = "ur10";
  double max_linear_speed = 0.25;
  double max_linear_acceleration = 0.5;
  double max_angular_speed = 0.5;
  double joint_speed_fraction = 0.5;
  double max_joint_acceleration = 1.0;
  double speed_factor = 1.0;
  double horizon_s = 0.1;
  double converged_tolerance = 0.001;
  double max_state_age_s = 0.05;
  bool safety_required = false;
  double max_safety_age_s = 0.2;
  std::vector<double> workspace_min{-1.3, -1.3, 0.0};
  std::vector<double> workspace_max{1.3, 1.3, 1.5};
  std::vector<double> hold_orientation;   // empty: the orientation at the start of the check
  double check_max_time_s = 30.0;
  double status_rate_hz = 5.0;
};

class DsPolicyExecutor : public pbd::ComponentWith<DsPolicyExecutorParams> {
public:
  static void declare(pbd::Declare<DsPolicyExecutor>& d) {
    d.type("ds_policy_executor", "Runs a learned DS (models/ds) towards task/target as velocity commands, after an "
                                 "explicit start and a pre-execution check; limits, safety scale, staleness, latching")
        .param("robot_id", &Params::robot_id, "robot commanded (key of robot/state, task/target, the commands)")
        .param("model_name", &Params::model_name, "models/ds instance to run (empty: the newest)")
        .choice("space", &Params::space, {"cartesian", "joint"}, "cartesian: speedl on the TCP position; joint: speedj on q")
        .choice("arm", &Params::arm, {"ur10", "ur10e"}, "kinematics and joint limits of the check")
        .param("max_linear_speed", &Params::max_linear_speed, "m/s", 0.001, 1.0, "TCP speed limit")
        .param("max_linear_acceleration", &Params::max_linear_acceleration, "m/s^2", 0.01, 10.0, "TCP acceleration limit")
        .param("max_angular_speed", &Params::max_angular_speed, "rad/s", 0.01, 3.0, "orientation hold speed limit")
        .param("joint_speed_fraction", &Params::joint_speed_fraction, "1", 0.01, 1.0, "fraction of the joint speed limits")
        .param("max_joint_acceleration", &Params::max_joint_acceleration, "rad/s^2", 0.01, 20.0, "joint acceleration limit")
        .param("speed_factor", &Params::speed_factor, "1", 0.01, 2.0, "initial speed factor (EXECUTOR_SET_SPEED_FACTOR changes it)")
        .param("horizon_s", &Params::horizon_s, "s", 0.008, 1.0, "speedl/speedj time of every command (watchdog)")
        .param("converged_tolerance", &Params::converged_tolerance, "m", 1e-5, 0.1, "converged within this of the target")
        .param("max_state_age_s", &Params::max_state_age_s, "s", 0.005, 5.0, "older robot state: zero command, stopped")
        .param("safety_required", &Params::safety_required, "a safety monitor is in the composition: its absence stops")
        .param("max_safety_age_s", &Params::max_safety_age_s, "s", 0.01, 5.0, "older safety status counts as absent")
        .param("workspace_min", &Params::workspace_min, "m", -5.0, 5.0, "TCP box of the check, lower corner (x, y, z)")
        .param("workspace_max", &Params::workspace_max, "m", -5.0, 5.0, "TCP box of the check, upper corner (x, y, z)")
        .param("hold_orientation", &Params::hold_orientation, "rad", -7.0, 7.0,
               "TCP rotation vector to hold (empty: the orientation at the start)")
        .param("check_max_time_s", &Params::check_max_time_s, "s", 0.1, 600.0, "the check's rollout must converge within this")
        .param("status_rate_hz", &Params::status_rate_hz, "Hz", 0.1, 100.0, "executor/status rate")
        .read("model", &DsPolicyExecutor::model_in_, "models/ds", pbd::QosSpec::latched(), "the learned models")
        .read("state", &DsPolicyExecutor::state_in_, "robot/state", pbd::QosSpec::state_stream(),
              "robot state: one control step per sample")
        .inline_delivery()
        .max_age(std::chrono::milliseconds(50))
        .read("target", &DsPolicyExecutor::target_in_, "task/target", pbd::QosSpec::latched(), "moves the attractor")
        .read("safety", &DsPolicyExecutor::safety_in_, "safety/status", pbd::QosSpec::state_stream(),
              "speed scale and sensor health of a safety monitor")
        .read("control", &DsPolicyExecutor::control_in_, "executor/control", pbd::QosSpec::event(), "start / stop / speed factor")
        .write("cmd_twist", &DsPolicyExecutor::twist_out_, "robot/cmd_twist", pbd::QosSpec::command(), "Cartesian commands")
        .motion()
        .write("cmd_joint_velocity", &DsPolicyExecutor::joint_out_, "robot/cmd_joint_velocity", pbd::QosSpec::command(),
               "joint-space commands")
        .motion()
        .write("status", &DsPolicyExecutor::status_out_, "executor/status", pbd::QosSpec::event(),
               "state, distance, speed, scale at status_rate_hz and on every change");
  }

  void on_configure() override {
    const Params& p = params();
    ExecutorConfig c;
    c.space = parse_space(p.space);
    c.arm = p.arm == "ur10e" ? pbd::ur::Model::UR10e : pbd::ur::Model::UR10;
    c.max_linear_speed = p.max_linear_speed;
    c.max_linear_acceleration = p.max_linear_acceleration;
    c.max_angular_speed = p.max_angular_speed;
    c.joint_speed_fraction = p.joint_speed_fraction;
    c.max_joint_acceleration = p.max_joint_acceleration;
    c.speed_factor = p.speed_factor;
    c.horizon_s = p.horizon_s;
    c.converged_tolerance = p.converged_tolerance;
    c.max_state_age_s = p.max_state_age_s;
    c.safety_required = p.safety_required;
    c.max_safety_age_s = p.max_safety_age_s;
    c.check_max_time_s = p.check_max_time_s;
    if (p.workspace_min.size() != 3 || p.workspace_max.size() != 3)
      throw std::invalid_argument("workspace_min / workspace_max need 3 values (x, y, z) [m]");
    for (int i = 0; i < 3; ++i) {
      c.workspace_min[i] = p.workspace_min[i];
      c.workspace_max[i] = p.workspace_max[i];
    }
    policy_ = std::make_unique<DsPolicy>(c);   // throws std::invalid_argument naming the field
    if (!p.hold_orientation.empty()) {
      if (p.hold_orientation.size() != 3) throw std::invalid_argument("hold_orientation needs 3 values (rotation vector) [rad]");
      policy_->set_hold_orientation({p.hold_orientation[0], p.hold_orientation[1], p.hold_orientation[2]});
    }
    twist_.schema_version(pbd::TopicTraits<pbd::msg::TwistCommand>::schema_version);
    twist_.robot_id(p.robot_id);
    twist_.source(ctx().name());
    joint_.schema_version(pbd::TopicTraits<pbd::msg::JointVelocityCommand>::schema_version);
    joint_.robot_id(p.robot_id);
    joint_.source(ctx().name());
    status_.schema_version(pbd::TopicTraits<pbd::msg::ExecutorStatus>::schema_version);
    status_.robot_id(p.robot_id);
    status_.executor(ctx().name());
    status_.target().reserve(6);
    status_.reason().reserve(400);

    model_in_.on_sample([this](const pbd::msg::DsModel& m, const pbd::SampleInfo&) {
      if (!params().model_name.empty() && m.name() != params().model_name) return;
      std::lock_guard<std::mutex> l(mu_);
      try {
        const pbd::seds::ModelFile f = pbd::lab::from_msg(m);
        policy_->set_model(f.model, clock().now_ns());
        model_name_ = m.name();
        target_.assign(f.model.target.data(), f.model.target.data() + f.model.target.size());
        status_.model_name(model_name_);
        log().info("model " + m.name() + " (d = " + std::to_string(m.dim()) + ", K = " + std::to_string(m.k()) +
                   ") installed; idle until EXECUTOR_START");
      } catch (const std::exception& e) {
        log().warn("model " + m.name() + " refused: " + e.what());
      }
      publish_status_locked();
    });
    target_in_.on_sample([this](const pbd::msg::Target& t, const pbd::SampleInfo&) {
      if (!t.robot_id().empty() && t.robot_id() != params().robot_id) return;
      if (!t.model_name().empty() && t.model_name() != model_name_) return;
      std::lock_guard<std::mutex> l(mu_);
      if (policy_->set_target(t.position().data(), static_cast<int>(t.position().size()))) {
        target_ = t.position();
        log().info("target moved");
      } else {
        log().warn("target refused (size, finite, workspace box, or no model)");
      }
    });
    safety_in_.on_sample([this](const pbd::msg::SafetyStatus& s, const pbd::SampleInfo&) {
      if (!s.robot_id().empty() && s.robot_id() != params().robot_id) return;
      std::lock_guard<std::mutex> l(mu_);
      in_.safety.stamp_ns = clock().now_ns();
      in_.safety.speed_scale = s.speed_scale();
      in_.safety.sensor_ok = s.sensor_ok();
    });
    control_in_.on_sample([this](const pbd::msg::ExecutorControl& m, const pbd::SampleInfo&) {
      if (!m.robot_id().empty() && m.robot_id() != params().robot_id) return;
      std::lock_guard<std::mutex> l(mu_);
      switch (m.command()) {
        case pbd::msg::EXECUTOR_START:
          if (policy_->start()) {
            ctx().arm_motion(true);
            log().info("started: checking");
          } else {
            log().warn(std::string("start refused: ") + to_string(policy_->status().reason));
          }
          break;
        case pbd::msg::EXECUTOR_STOP:
          policy_->stop();
          log().info("stopped by request");
          break;
        case pbd::msg::EXECUTOR_SET_SPEED_FACTOR:
          if (!policy_->set_speed_factor(m.speed_factor()))
            log().warn("speed factor " + std::to_string(m.speed_factor()) + " refused");
          break;
      }
      publish_status_locked();
    });
    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
      if (s.robot_id() != params().robot_id) return;
      std::lock_guard<std::mutex> l(mu_);
      RobotInput& r = in_.state;
      r.stamp_ns = clock().now_ns();
      const auto& tp = s.tcp_pose();
      r.tcp_pose = {tp.position().x(), tp.position().y(), tp.position().z(),
                    tp.rotation().x(), tp.rotation().y(), tp.rotation().z()};
      for (int i = 0; i < 6; ++i) r.q[i] = s.q()[i];
      r.safety_mode = static_cast<int32_t>(s.safety_mode());
      r.protective_stop = s.protective_stop();
      r.freedrive = s.freedrive();
      double dt = last_time_ > 0 ? s.controller_time_s() - last_time_ : 0.008;
      if (!(dt > 0) || dt > 0.1) dt = 0.008;
      last_time_ = s.controller_time_s();
      step(dt, s.stamp_ns());
    });
    // No state for 50 ms: a step now and once max_state_age_s after the last state, on the process clock — the
    // policy sees the old stamp: zero command, Stopped (stale state), within max_state_age_s (+ one step).
    state_in_.on_stale([this] {
      std::lock_guard<std::mutex> l(mu_);
      log().debug("robot/state stale");
      step(0.008, 0);
      const int64_t due = in_.state.stamp_ns + static_cast<int64_t>(params().max_state_age_s * 1e9) + 1000000 - clock().now_ns();
      ctx().after(std::chrono::nanoseconds(std::max<int64_t>(due, 1000000)), [this] {
        std::lock_guard<std::mutex> g(mu_);
        if (in_.state.stamp_ns != 0 && clock().now_ns() - in_.state.stamp_ns > static_cast<int64_t>(params().max_state_age_s * 1e9))
          step(0.008, 0);
      });
    });
  }

  void on_activate() override {
    const auto period = std::chrono::nanoseconds(static_cast<int64_t>(1e9 / params().status_rate_hz));
    status_timer_ = ctx().every(period, [this] {
      std::lock_guard<std::mutex> l(mu_);
      publish_status_locked();
    });
  }
  void on_deactivate() override {
    std::lock_guard<std::mutex> l(mu_);
    policy_->stop();
    ctx().arm_motion(false);
    log_latency();
  }
  void on_cleanup() override { policy_.reset(); }

private:
  // state → command latency: the command's time minus the state's stamp_ns (the bridge's receipt time; the same
  // clock on one machine), 10 µs bins up to 50 ms; logged on deactivation (the benchmark's figure).
  static constexpr int kBins = 5000;
  void record_latency(int64_t state_stamp_ns) {
    if (state_stamp_ns <= 0) return;
    const int64_t d = in_.now_ns - state_stamp_ns;
    const int64_t b = d < 0 ? 0 : d / 10000;
    ++latency_[static_cast<size_t>(b < kBins ? b : kBins)];
    ++latency_n_;
    latency_max_ = std::max(latency_max_, d);
  }
  void log_latency() {
    if (latency_n_ == 0) return;
    auto pct = [&](double q) {
      uint64_t acc = 0;
      const uint64_t want = static_cast<uint64_t>(q * static_cast<double>(latency_n_));
      for (int b = 0; b <= kBins; ++b) {
        acc += latency_[static_cast<size_t>(b)];
        if (acc > want) return (b + 0.5) * 0.01;
      }
      return kBins * 0.01;
    };
    char line[200];
    std::snprintf(line, sizeof line, "state -> command latency over %llu commands: p50 %.2f ms, p99 %.2f ms, max %.2f ms",
                  static_cast<unsigned long long>(latency_n_), pct(0.5), pct(0.99), latency_max_ * 1e-6);
    log().info(line);
  }

  // mu_ held. Never allocates on the command path (the status path may grow strings once).
  void step(double dt, int64_t state_stamp_ns) {
    in_.now_ns = clock().now_ns();
    const Command c = policy_->step(in_, dt);
    if (c.publish) {
      if (c.space == Space::Cartesian) {
        twist_.seq(twist_.seq() + 1);
        twist_.stamp_ns(in_.now_ns);
        twist_.state_stamp_ns(state_stamp_ns);
        auto& lin = twist_.twist().linear();
        auto& ang = twist_.twist().angular();
        lin.x(c.twist[0]);
        lin.y(c.twist[1]);
        lin.z(c.twist[2]);
        ang.x(c.twist[3]);
        ang.y(c.twist[4]);
        ang.z(c.twist[5]);
        twist_.acceleration(c.acceleration);
        twist_.horizon_s(c.horizon_s);
        if (twist_out_.write(twist_) == pbd::WriteResult::Ok) record_latency(state_stamp_ns);
      } else {
        joint_.seq(joint_.seq() + 1);
        joint_.stamp_ns(in_.now_ns);
        joint_.state_stamp_ns(state_stamp_ns);
        for (int i = 0; i < 6; ++i) joint_.qd()[i] = c.qd[i];
        joint_.acceleration(c.acceleration);
        joint_.horizon_s(c.horizon_s);
        if (joint_out_.write(joint_) == pbd::WriteResult::Ok) record_latency(state_stamp_ns);
      }
    }
    const State st = policy_->state();
    if ((st == State::Stopped || st == State::Latched || st == State::Idle) && ctx().motion_armed() && !c.publish)
      ctx().arm_motion(false);   // the zero command went out: nothing moves until the next start
    if (st != last_state_) {   // a reliable write never runs on the (inline) state path: posted
      last_state_ = st;
      ctx().post([this, st] {
        std::lock_guard<std::mutex> l(mu_);
        if (st == State::Stopped || st == State::Latched || st == State::Converged || st == State::Running) {
          const Status s = policy_->status();
          log().info(std::string(to_string(st)) + (s.reason == Reason::None ? std::string()
                                                   : std::string(": ") + to_string(s.reason) + (s.detail && *s.detail ? std::string(" (") + s.detail + ")" : "")));
        }
        publish_status_locked();
      });
    }
  }

  void publish_status_locked() {
    if (!policy_) return;
    const Status s = policy_->status();
    pbd::msg::ExecutorState e = pbd::msg::EXECUTOR_IDLE;
    switch (s.state) {
      case State::Idle: e = pbd::msg::EXECUTOR_IDLE; break;
      case State::Checking: e = pbd::msg::EXECUTOR_CHECKING; break;
      case State::Running: e = s.speed_scale <= 0 ? pbd::msg::EXECUTOR_HELD_BY_SAFETY : pbd::msg::EXECUTOR_RUNNING; break;
      case State::Converged: e = pbd::msg::EXECUTOR_CONVERGED; break;
      case State::Stopped:
        e = (s.reason == Reason::StaleState || s.reason == Reason::StaleModel || s.reason == Reason::StaleSafety)
                ? pbd::msg::EXECUTOR_STALE_INPUT
                : pbd::msg::EXECUTOR_IDLE;
        break;
      case State::Latched: e = pbd::msg::EXECUTOR_LATCHED; break;
    }
    status_.state(e);
    status_.target(target_);
    status_.distance_to_target(s.distance_to_target);
    status_.commanded_speed(s.commanded_speed);
    status_.speed_scale(s.speed_scale);
    status_.state_age_s(s.state_age_s);
    status_.commands(s.commands);
    status_.stamp_ns(clock().now_ns());
    status_.reason(s.reason == Reason::None ? std::string() : std::string(to_string(s.reason)) +
                                                                   (s.detail && *s.detail ? std::string(": ") + s.detail : ""));
    status_out_.write(status_);
  }

  pbd::Input<pbd::msg::DsModel> model_in_;
  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::Target> target_in_;
  pbd::Input<pbd::msg::SafetyStatus> safety_in_;
  pbd::Input<pbd::msg::ExecutorControl> control_in_;
  pbd::Output<pbd::msg::TwistCommand> twist_out_;
  pbd::Output<pbd::msg::JointVelocityCommand> joint_out_;
  pbd::Output<pbd::msg::ExecutorStatus> status_out_;
  std::mutex mu_;   // the inline state callback runs on the receiving thread
  std::unique_ptr<DsPolicy> policy_;
  StepInput in_;
  State last_state_ = State::Idle;
  double last_time_ = 0;
  std::string model_name_;
  std::vector<double> target_;
  pbd::msg::TwistCommand twist_;
  pbd::msg::JointVelocityCommand joint_;
  pbd::msg::ExecutorStatus status_;
  pbd::TimerId status_timer_ = 0;
  std::array<uint64_t, kBins + 1> latency_{};
  uint64_t latency_n_ = 0;
  int64_t latency_max_ = 0;
};

}  // namespace pbd::executor

PBD_REGISTER_COMPONENT(pbd::executor::DsPolicyExecutor)
