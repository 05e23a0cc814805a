// The safety monitor in closed loop with the simulated UR10, in lockstep on the simulator's clock (issue 10 items 3,
// 4, 6): ursim (the clock) → ur10_bridge + ds_policy_executor (safety_required) → scene_camera (its own process: the
// scene rendered with the arm at the current joints and a person walking in and out) → safety_monitor (its own
// process) → safety/status → the executor. A driver (its own process) publishes a small linear DS, starts the
// executor once the monitor is clear, and moves the target back and forth at every convergence, so that the arm
// keeps moving. Ground truth: the same scene file evaluated at the frame's scene time (the person's capsules) against
// the link capsules of the joint positions the bridge reports.
//   - the arm alone never stops itself (before the person enters: never Stop, the scale stays 1);
//   - the person walking in makes the arm slow (Slow before Stop) and stop: it never moves faster than 1 cm/s while
//     the true separation is below C + Z_r + the calibration residual (what the formula leaves once the person's and
//     the robot's travel during reaction and stopping are spent), and it is at rest while the person is closest;
//   - it resumes by itself after the person leaves (hysteresis + dwell + ramp, no command sent);
//   - the camera paused: Stop with sensor_ok false within three frame periods (+ one status tick) of the last frame,
//     the executor latched; frames again do not clear it; SAFETY_RESTART + EXECUTOR_START do; then the camera process
//     ends: Stop within three periods again.
// DDS domain 25, ursim port_base 1700; holds the CTest lock sim_lab.
#include "../common/host_test_util.hpp"
#include "../common/linear_ds_model.hpp"

#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/msg/Execution.h>
#include <pbd/msg/Robot.h>
#include <pbd/msg/Sensing.h>
#include <pbd/runtime.hpp>
#include <pbd/scene/scene_file.hpp>
#include <pbd/topic_traits.hpp>
#include <pbd/ur/kinematics.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <unistd.h>
#include <vector>

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace {

struct StateRec {
  double t;         // process clock [s]
  pbd::ur::Vec6 q;
  double speed;     // |TCP velocity| [m/s] (RTDE actual_TCP_speed)
};
struct StatusRec {
  double t;
  int zone;
  double scale;
  double min_distance;
  bool sensor_ok;
  double frame_t;   // stamp of the frame it is based on [s]
  std::string reason;
};

/// The test's hands and eyes: model, executor/control, safety/control, target flips; records robot/state,
/// safety/status, executor/status and the camera's scene clock (frame stamp − device timestamp).
class SafetyDriver : public pbd::Component {
public:
  static void declare(pbd::Declare<SafetyDriver>& d) {
    d.type("test_safety_driver", "Driver of the closed-loop safety tests")
        .read("state", &SafetyDriver::state_in_, "robot/state", pbd::QosSpec::state_stream(), "robot state")
        .inline_delivery()
        .read("safety", &SafetyDriver::safety_in_, "safety/status", pbd::QosSpec::state_stream(), "safety status")
        .inline_delivery()
        .read("exec", &SafetyDriver::exec_in_, "executor/status", pbd::QosSpec::event(), "executor status")
        .read("depth", &SafetyDriver::depth_in_, "kinect/depth", pbd::QosSpec::large_frame(), "frames (their clocks)")
        .write("model", &SafetyDriver::model_out_, "models/ds", pbd::QosSpec::latched(), "the model")
        .write("control", &SafetyDriver::control_out_, "executor/control", pbd::QosSpec::event(), "start / stop")
        .write("safety_control", &SafetyDriver::safety_control_out_, "safety/control", pbd::QosSpec::event(), "restart")
        .write("target", &SafetyDriver::target_out_, "task/target", pbd::QosSpec::latched(), "target flips")
        .write("robot", &SafetyDriver::robot_out_, "robot/control", pbd::QosSpec::event(), "ROBOT_START");
  }
  void on_configure() override {
    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu);
      StateRec r;
      r.t = clock().now_s();
      for (int i = 0; i < 6; ++i) r.q[i] = s.q()[i];
      const auto& v = s.tcp_twist().linear();
      r.speed = std::sqrt(v.x() * v.x() + v.y() * v.y() + v.z() * v.z());
      tcp = {s.tcp_pose().position().x(), s.tcp_pose().position().y(), s.tcp_pose().position().z()};
      states.push_back(r);
    });
    safety_in_.on_sample([this](const pbd::msg::SafetyStatus& s, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu);
      statuses.push_back({clock().now_s(), static_cast<int>(s.zone()), s.speed_scale(), s.min_distance(), s.sensor_ok(),
                          s.frame_stamp_ns() * 1e-9, s.reason()});
    });
    exec_in_.on_sample([this](const pbd::msg::ExecutorStatus& s, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu);
      exec_state = s.state();
      exec_reason = s.reason();
      if (s.state() == pbd::msg::EXECUTOR_HELD_BY_SAFETY) held_seen_at.push_back(clock().now_s());
      if (flip && s.state() == pbd::msg::EXECUTOR_CONVERGED && !converged_) {   // to the other point, started again
        at_a = !at_a;
        move_target_locked(at_a ? a : b);
        start_executor();
      }
      converged_ = s.state() == pbd::msg::EXECUTOR_CONVERGED;
    });
    depth_in_.on_sample([this](const pbd::msg::DepthFrame& f, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu);
      scene_t0 = f.stamp_ns() * 1e-9 - f.device_timestamp() * 1e-7;   // scene_camera: device_timestamp = scene time · 1e7
      ++frames;
    });
  }
  void publish_model(const pbd::ur::Vec3& target) {
    model_out_.write(pbd::lab::to_msg(pbd::test::linear_ds_model("safety_probe", target), "safety_probe", clock().now_ns()));
  }
  void start_robot() { robot(pbd::msg::ROBOT_START, {}); }
  void move_joints(const pbd::ur::Vec6& q) { robot(pbd::msg::ROBOT_MOVE_JOINTS, q); }
  void robot(pbd::msg::RobotCommand c, const pbd::ur::Vec6& q) {
    pbd::msg::RobotControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::RobotControl>::schema_version);
    m.robot_id("ur10");
    m.command(c);
    for (int i = 0; i < 6; ++i) m.joints()[i] = q[i];
    m.source("driver");
    robot_out_.write(m);
  }
  void start_executor() {
    pbd::msg::ExecutorControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::ExecutorControl>::schema_version);
    m.robot_id("ur10");
    m.command(pbd::msg::EXECUTOR_START);
    control_out_.write(m);
  }
  void restart_monitor() {
    pbd::msg::SafetyControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::SafetyControl>::schema_version);
    m.robot_id("ur10");
    m.command(pbd::msg::SAFETY_RESTART);
    m.request_id("test");
    safety_control_out_.write(m);
  }
  void move_target_locked(const pbd::ur::Vec3& t) {
    pbd::msg::Target m;
    m.schema_version(pbd::TopicTraits<pbd::msg::Target>::schema_version);
    m.robot_id("ur10");
    m.position({t[0], t[1], t[2]});
    target_out_.write(m);
  }
  double now_s() const { return clock().now_s(); }

  std::mutex mu;
  std::vector<StateRec> states;
  std::vector<StatusRec> statuses;
  std::vector<double> held_seen_at;
  pbd::msg::ExecutorState exec_state = pbd::msg::EXECUTOR_IDLE;
  std::string exec_reason;
  pbd::ur::Vec3 tcp{};
  pbd::ur::Vec3 a{}, b{};
  bool at_a = true;
  std::atomic<bool> flip{false};
  double scene_t0 = NAN;
  uint64_t frames = 0;

private:
  bool converged_ = false;
  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::SafetyStatus> safety_in_;
  pbd::Input<pbd::msg::ExecutorStatus> exec_in_;
  pbd::Input<pbd::msg::DepthFrame> depth_in_;
  pbd::Output<pbd::msg::DsModel> model_out_;
  pbd::Output<pbd::msg::ExecutorControl> control_out_;
  pbd::Output<pbd::msg::SafetyControl> safety_control_out_;
  pbd::Output<pbd::msg::Target> target_out_;
  pbd::Output<pbd::msg::RobotControl> robot_out_;
};

}  // namespace

PBD_REGISTER_COMPONENT(SafetyDriver)

namespace {

const char* kScene = R"(seed: 11
rate_hz: 30
room: { min: [-3, -3, 0], max: [3, 3, 3] }
camera: { eye: [2.6, 1.8, 2.5], target: [-0.3, -0.1, 0.5] }
sensor: { max_range: 8 }
people:
  - path: [[3.4, -1.4, 0], [2.4, -1.4, 0], [0.8, -0.6, 0], [0.8, 0.2, 0], [2.4, 0.9, 0], [3.4, 0.9, 0]]
    speed: 1.2
    start_time: 12.0
)";

constexpr double kResidual = 0.01;
constexpr double kPauseAt = 24.0, kPause = 2.0;   // the camera pauses (scene time) [s]
constexpr double kC = 0.2, kZr = 0.01;

pbd::HostOptions host_options() {
  pbd::HostOptions o = pbd::test::quiet_host_options();
  o.heartbeat_period_s = 1.0;
  return o;
}

double true_distance(const pbd::scene::Scene& s, double t, const pbd::ur::Vec6& q) {
  const pbd::ur::Arm& arm = pbd::ur::arm(pbd::ur::Model::UR10);
  double d = INFINITY;
  for (const auto& p : s.people)
    for (const auto& pc : pbd::scene::person_capsules(p, t))
      for (const auto& ac : pbd::ur::link_capsules(arm, q)) d = std::min(d, pbd::ur::distance_between_capsules(pc, ac));
  return d;
}

}  // namespace

TEST(SafetyLab, APersonWalkingInSlowsAndStopsTheArmItResumesAndStaleFramesLatchUntilRestart) {
  const fs::path dir = fs::temp_directory_path() / ("pbd_safety_lab_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "walk.yaml") << kScene;
    const pbd::scene::SceneFile scene = pbd::scene::load_scene_file((dir / "walk.yaml").string());
  const pbd::ur::Vec6 cam = pbd::scene::camera_pose(scene.scene);

  using pbd::test::component;
  pbd::Composition c = pbd::test::local_composition("safety_lab", 25);
  pbd::test::add_process(c, "controller", {component("ursim", "ursim",
      {{"robot_id", std::string("ur10")}, {"address", std::string("127.0.0.1")}, {"port_base", int64_t{1700}},
       {"speed", 4.0}, {"wait_for_commands", true}, {"command_timeout_s", 0.2}, {"clock", std::string("lockstep")},
       {"clock_timeout_s", 2.0}})});
  auto topic_clock = [](pbd::ProcessSpec& p) { p.clock.kind = pbd::ClockKind::Topic; };
  topic_clock(pbd::test::add_process(c, "control", {
      component("ur10_bridge", "bridge", {{"robot_id", std::string("ur10")}, {"host", std::string("127.0.0.1")},
                                          {"port_base", int64_t{1700}}, {"frequency", int64_t{125}},
                                          {"connect_timeout_s", 10.0}, {"max_linear_speed", 0.3},
                                          {"linear_acceleration", 1.0}}),
      component("ds_policy_executor", "executor", {{"robot_id", std::string("ur10")}, {"max_linear_speed", 0.25},
                                                   {"max_linear_acceleration", 0.5}, {"converged_tolerance", 0.002},
                                                   {"max_state_age_s", 0.1}, {"horizon_s", 0.1},
                                                   {"safety_required", true}, {"max_safety_age_s", 0.2}})}));
  topic_clock(pbd::test::add_process(c, "safety", {component("safety_monitor", "monitor",
      {{"robot_id", std::string("ur10")}, {"camera_pose", std::vector<double>(cam.begin(), cam.end())},
       {"calibration_residual", kResidual}, {"max_range", 8.0}, {"robot_max_speed", 0.25}, {"deceleration", 0.5},
       {"background_frames", int64_t{180}}, {"processing_deadline_s", 2.0}, {"intrusion_distance", kC},
       {"robot_uncertainty", kZr}, {"robot_state_max_age_s", 0.2}})}));
  topic_clock(pbd::test::add_process(c, "camera", {component("scene_camera", "camera",
      {{"scene", (dir / "walk.yaml").string()}, {"robot_id", std::string("ur10")}, {"pause_at_s", kPauseAt},
       {"pause_s", kPause}})}));
  topic_clock(pbd::test::add_process(c, "driver", {component("test_safety_driver", "driver")}));

  std::vector<std::unique_ptr<pbd::ProcessHost>> hosts;
  for (const auto& p : c.processes) {
    hosts.push_back(std::make_unique<pbd::ProcessHost>(c, p.name, host_options()));
    const pbd::StartReport r = hosts.back()->start();
    ASSERT_TRUE(r.ok) << p.name << ": " << r.str();
  }
  struct Stop {
    std::vector<std::unique_ptr<pbd::ProcessHost>>& h;
    ~Stop() {
      for (auto it = h.rbegin(); it != h.rend(); ++it)
        if (*it) (*it)->shutdown();
    }
  } stop{hosts};
  auto* drv = dynamic_cast<SafetyDriver*>(hosts.back()->component("driver"));
  ASSERT_NE(drv, nullptr);
  auto locked = [&](auto fn) {
    std::lock_guard<std::mutex> l(drv->mu);
    return fn();
  };
  auto last_status = [&]() -> StatusRec { return drv->statuses.empty() ? StatusRec{} : drv->statuses.back(); };

  // the model toward A = the first TCP; B beside it; the arm flips between them at every convergence
  ASSERT_TRUE(pbd::test::eventually([&] { return locked([&] { return !drv->states.empty(); }); }, 60s)) << "no robot/state";
  locked([&] {
    drv->a = {drv->tcp[0] + 0.25, drv->tcp[1] - 0.25, drv->tcp[2] - 0.1};
    drv->b = drv->tcp;
    drv->at_a = true;
    return 0;
  });
  drv->start_robot();
  // the background is learned while the arm sweeps through a few poses (movej through the bridge, not the executor),
  // so that every pixel is seen past the moving links (the monitor's learning procedure, components/safety/README.md)
  const pbd::ur::Vec6 q0 = locked([&] { return drv->states.back().q; });
  for (const pbd::ur::Vec6& dq : {pbd::ur::Vec6{0.6, 0.3, -0.3, 0, 0, 0}, pbd::ur::Vec6{-0.6, -0.2, 0.3, 0, 0, 0},
                                  pbd::ur::Vec6{0, 0, 0, 0, 0, 0}}) {
    pbd::ur::Vec6 q = q0;
    for (int i = 0; i < 6; ++i) q[i] += dq[i];
    drv->move_joints(q);
    ASSERT_TRUE(pbd::test::eventually([&] {
      return locked([&] {
        double e = 0;
        for (int i = 0; i < 6; ++i) e = std::max(e, std::abs(drv->states.back().q[i] - q[i]));
        return e < 0.005 && drv->states.back().speed < 0.001;
      });
    }, 60s)) << "movej of the background sweep did not arrive";
  }
  drv->publish_model(drv->a);
  drv->flip = true;
  // background learned (180 frames = 6 s, over the sweep), then Clear after the dwell: start
  ASSERT_TRUE(pbd::test::eventually([&] { return locked([&] { return last_status().zone == 0 && last_status().sensor_ok; }); }, 90s))
      << "monitor never clear: " << locked([&] { return last_status().reason; });
  const double t_start = drv->now_s();
  const auto wall_start = std::chrono::steady_clock::now();
  drv->start_executor();
  const double t0 = locked([&] { return drv->scene_t0; });
  ASSERT_TRUE(std::isfinite(t0));
  const double person_in = scene.scene.people[0].start_time + 1.0 / 1.2;   // through the wall at x = 3 (1 m at 1.2 m/s)
  ASSERT_LT(t_start - t0, scene.scene.people[0].start_time - 1.0) << "the monitor took too long to clear";
  double path_len = 0;
  const auto& path = scene.scene.people[0].path;
  for (size_t i = 1; i < path.size(); ++i)
    path_len += std::hypot(path[i][0] - path[i - 1][0], path[i][1] - path[i - 1][1]);
  const double person_out = scene.scene.people[0].start_time + path_len / 1.2;
  // wait until the person has left and the arm has resumed (or give up: a hang guard only)
  ASSERT_TRUE(pbd::test::eventually([&] { return drv->now_s() - t0 > person_out + 4.0; }, 150s)) << "simulated time stalled";

  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall_start).count();
  std::printf("%.2f s of simulated time in %.2f s of wall time (%.2fx real time)\n", drv->now_s() - t_start, wall,
              (drv->now_s() - t_start) / wall);
  // ---- analysis on the simulated clock ----
  std::vector<StateRec> states;
  std::vector<StatusRec> statuses;
  std::vector<double> held;
  locked([&] {
    states = drv->states;
    statuses = drv->statuses;
    held = drv->held_seen_at;
    return 0;
  });
  // the arm alone: from the start to the person's entry, never Stop, the scale at 1 once ramped up
  int alone = 0;
  for (const auto& s : statuses) {
    if (s.t < t_start || s.t - t0 > person_in) continue;
    ++alone;
    EXPECT_NE(s.zone, 2) << "at " << s.t - t0 << " s: " << s.reason;
    if (s.t > t_start + 2.1) {
      EXPECT_DOUBLE_EQ(s.scale, 1.0) << "at " << s.t - t0 << " s (after the ramp): " << s.reason;
    }
  }
  EXPECT_GT(alone, 50);
  double moving_before = 0;
  for (const auto& r : states)
    if (r.t > t_start && r.t - t0 < person_in) moving_before = std::max(moving_before, r.speed);
  EXPECT_GT(moving_before, 0.1) << "the arm did not move before the person came";
  // Slow before Stop; the first Stop is a person, not a fault
  double first_slow = NAN, first_stop = NAN;
  for (const auto& s : statuses) {
    if (s.t < t_start + 0.2) continue;
    if (s.zone == 1 && std::isnan(first_slow)) first_slow = s.t;
    if (s.zone == 2 && std::isnan(first_stop)) {
      first_stop = s.t;
      EXPECT_TRUE(s.sensor_ok) << s.reason;
    }
  }
  int hidden_stops = 0;   // Stop decided by the space hidden behind the person (occlusion counts as occupied)
  for (const auto& s : statuses)
    if (s.zone == 2 && s.sensor_ok && s.reason.find("hidden space") != std::string::npos) ++hidden_stops;
  std::printf("Stop statuses decided by hidden space behind the person: %d\n", hidden_stops);
  ASSERT_FALSE(std::isnan(first_slow)) << "never slowed";
  ASSERT_FALSE(std::isnan(first_stop)) << "never stopped";
  EXPECT_LT(first_slow, first_stop);
  // ground truth: the true separation whenever the arm moves; at rest when the person is closest
  double min_moving = INFINITY, min_all = INFINITY, t_closest = 0, speed_closest = 0, max_speed_near = 0;
  const double guard = kC + kZr + kResidual;
  for (const auto& r : states) {
    if (r.t < t_start) continue;
    const double d = true_distance(scene.scene, r.t - t0, r.q);
    if (r.speed > 0.01) min_moving = std::min(min_moving, d);
    if (d < min_all) {
      min_all = d;
      t_closest = r.t - t0;
      speed_closest = r.speed;
    }
    if (d < 0.6) max_speed_near = std::max(max_speed_near, r.speed);
  }
  std::printf("closed loop: first Slow at %.3f s, first Stop at %.3f s (scene time); true separation: min %.3f m at %.3f s "
              "(arm speed there %.4f m/s), min while moving > 1 cm/s %.3f m (guard C + Z_r + residual = %.3f m), "
              "largest speed within 0.6 m %.3f m/s\n",
              first_slow - t0, first_stop - t0, min_all, t_closest, speed_closest, min_moving, guard, max_speed_near);
  EXPECT_LT(min_all, 0.6) << "the person never came close: the scene does not test anything";
  EXPECT_GE(min_moving, guard);
  EXPECT_LT(speed_closest, 0.01);
  // resumed by itself after the person left: Clear, scale 1, moving again
  double resumed = NAN;
  for (const auto& s : statuses)
    if (s.t - t0 > person_out && s.zone == 0 && s.scale == 1.0 && std::isnan(resumed)) resumed = s.t - t0;
  ASSERT_FALSE(std::isnan(resumed)) << "never cleared after the person left";
  double moving_after = 0;
  for (const auto& r : states)
    if (r.t - t0 > resumed) moving_after = std::max(moving_after, r.speed);
  EXPECT_GT(moving_after, 0.1) << "the arm did not resume by itself; executor " << locked([&] {
    return std::to_string(drv->exec_state) + " " + drv->exec_reason; });
  std::printf("clear again at %.3f s (person out at %.3f s), moving again at up to %.3f m/s\n", resumed, person_out, moving_after);

  // ---- stale frames: the camera pauses (kPauseAt .. kPauseAt + kPause of scene time) ----
  ASSERT_TRUE(pbd::test::eventually([&] { return drv->now_s() - t0 > kPauseAt + kPause + 1.0; }, 120s)) << "simulated time stalled";
  auto stale_after = [&](double from, double& last_frame, double& stop_at, std::string& why) {
    last_frame = 0;
    stop_at = NAN;
    for (const auto& s : drv->statuses) {
      if (s.t < from) continue;
      if (s.sensor_ok) last_frame = std::max(last_frame, s.frame_t);
      if (!s.sensor_ok && std::isnan(stop_at)) {
        stop_at = s.t;
        why = s.reason;
      }
    }
  };
  double last_frame = 0, stop_at = NAN;
  std::string why;
  locked([&] {
    stale_after(t0 + kPauseAt - 1.0, last_frame, stop_at, why);
    return 0;
  });
  ASSERT_FALSE(std::isnan(stop_at)) << "the paused camera never stopped the arm";
  double detect = stop_at - last_frame;
  std::printf("camera paused: Stop (%s) %.1f ms after the last frame (3 periods = 100 ms, status tick 10 ms)\n", why.c_str(),
              detect * 1e3);
  EXPECT_LE(detect, 3.0 / 30.0 + 0.02);   // 3 periods after the last frame's arrival, + one 10 ms status tick
  EXPECT_GT(detect, 2.0 / 30.0);
  // frames again since kPauseAt + kPause, but the fault stays latched and the arm at rest until an explicit restart
  locked([&] {
    EXPECT_FALSE(last_status().sensor_ok) << last_status().reason;
    EXPECT_EQ(drv->exec_state, pbd::msg::EXECUTOR_LATCHED) << drv->exec_reason;
    for (const auto& r : drv->states)
      if (r.t - t0 > kPauseAt + 0.8) {
        EXPECT_LT(r.speed, 0.005) << "moved at " << r.t - t0 << " s while latched";
      }
    return 0;
  });
  // the explicit restart: the monitor, then the executor
  drv->flip = false;
  drv->restart_monitor();
  ASSERT_TRUE(pbd::test::eventually([&] { return locked([&] { return last_status().sensor_ok && last_status().zone == 0; }); }, 60s))
      << locked([&] { return last_status().reason; });
  locked([&] {
    drv->at_a = !drv->at_a;
    drv->move_target_locked(drv->at_a ? drv->a : drv->b);
    return 0;
  });
  drv->flip = true;
  drv->start_executor();
  const double t_restart = drv->now_s();
  ASSERT_TRUE(pbd::test::eventually([&] {
    return locked([&] { return !drv->states.empty() && drv->states.back().t > t_restart && drv->states.back().speed > 0.05; });
  }, 60s)) << "the arm did not move after the restart";
  // ---- the camera process ends ----
  hosts[3]->shutdown();
  const double t_kill = drv->now_s();
  ASSERT_TRUE(pbd::test::eventually([&] { return locked([&] { return drv->exec_state == pbd::msg::EXECUTOR_LATCHED; }); }, 30s));
  locked([&] {
    stale_after(t_kill - 0.5, last_frame, stop_at, why);
    return 0;
  });
  detect = stop_at - last_frame;
  std::printf("camera process ended: Stop (%s) %.1f ms after the last frame\n", why.c_str(), detect * 1e3);
  EXPECT_LE(detect, 3.0 / 30.0 + 0.02);
  fs::remove_all(dir);
}
