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
// DDS domain 25, ursim port_base 1700 (the occluded person below: 32, 1750); holds the CTest lock sim_lab.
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

/// The closed-loop lab of these tests: ursim (the clock, lockstep) → bridge + executor (safety_required) → the scene
/// camera → the monitor → the driver, each its own ProcessHost, on `domain` with ursim at `port_base`.
struct SafetyLabRig {
  pbd::scene::SceneFile scene;
  std::vector<std::unique_ptr<pbd::ProcessHost>> hosts;
  SafetyDriver* drv = nullptr;
  double t_start = 0;   // executor started (process clock) [s]
  double t0 = NAN;      // scene time 0 on the process clock [s]
  std::chrono::steady_clock::time_point wall_start;

  ~SafetyLabRig() {
    for (auto it = hosts.rbegin(); it != hosts.rend(); ++it)
      if (*it) (*it)->shutdown();
  }
  template <class F>
  auto locked(F fn) {
    std::lock_guard<std::mutex> l(drv->mu);
    return fn();
  }
  StatusRec last_status() { return drv->statuses.empty() ? StatusRec{} : drv->statuses.back(); }

  /// Starts the processes (camera: `pause_s` > 0 pauses it at `pause_at_s` of scene time).
  /// `monitored_space`: the monitor's parameter (empty: not watched).
  void start(const std::string& scene_file, int domain, int port_base, double pause_at_s = 0, double pause_s = 0,
             std::vector<double> monitored_space = {}) {
    scene = pbd::scene::load_scene_file(scene_file);
    const pbd::ur::Vec6 cam = pbd::scene::camera_pose(scene.scene);
    using pbd::test::component;
    pbd::Composition c = pbd::test::local_composition("safety_lab", domain);
    pbd::test::add_process(c, "controller", {component("ursim", "ursim",
        {{"robot_id", std::string("ur10")}, {"address", std::string("127.0.0.1")}, {"port_base", int64_t{port_base}},
         {"speed", 4.0}, {"wait_for_commands", true}, {"command_timeout_s", 0.2}, {"clock", std::string("lockstep")},
         {"clock_timeout_s", 2.0}})});
    auto topic_clock = [](pbd::ProcessSpec& p) { p.clock.kind = pbd::ClockKind::Topic; };
    topic_clock(pbd::test::add_process(c, "control", {
        component("ur10_bridge", "bridge", {{"robot_id", std::string("ur10")}, {"host", std::string("127.0.0.1")},
                                            {"port_base", int64_t{port_base}}, {"frequency", int64_t{125}},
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
         {"robot_uncertainty", kZr}, {"robot_state_max_age_s", 0.2}, {"monitored_space", monitored_space}})}));
    std::map<std::string, pbd::ParamValue> camera{{"scene", scene_file}, {"robot_id", std::string("ur10")}};
    if (pause_s > 0) {
      camera["pause_at_s"] = pause_at_s;
      camera["pause_s"] = pause_s;
    }
    topic_clock(pbd::test::add_process(c, "camera", {component("scene_camera", "camera", camera)}));
    topic_clock(pbd::test::add_process(c, "driver", {component("test_safety_driver", "driver")}));
    for (const auto& p : c.processes) {
      hosts.push_back(std::make_unique<pbd::ProcessHost>(c, p.name, host_options()));
      const pbd::StartReport r = hosts.back()->start();
      ASSERT_TRUE(r.ok) << p.name << ": " << r.str();
    }
    drv = dynamic_cast<SafetyDriver*>(hosts.back()->component("driver"));
    ASSERT_NE(drv, nullptr);
  }

  /// The model toward A = the first TCP + (0.25, −0.25, −0.1); B = the first TCP; the arm flips between them at every
  /// convergence. The background is learned while the arm sweeps through a few poses (movej through the bridge, not
  /// the executor), so that every pixel is seen past the moving links (the monitor's learning procedure,
  /// components/safety/README.md); once the monitor is Clear the executor is started.
  /// `expect_clear` false: the monitor is expected never to clear (unobserved space near the arm); the executor is
  /// started once the background is learned.
  void learn_and_start(bool expect_clear = true) {
    ASSERT_TRUE(pbd::test::eventually([&] { return locked([&] { return !drv->states.empty(); }); }, 60s)) << "no robot/state";
    locked([&] {
      drv->a = {drv->tcp[0] + 0.25, drv->tcp[1] - 0.25, drv->tcp[2] - 0.1};
      drv->b = drv->tcp;
      drv->at_a = true;
      return 0;
    });
    drv->start_robot();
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
    if (expect_clear) {
      ASSERT_TRUE(pbd::test::eventually([&] { return locked([&] { return last_status().zone == 0 && last_status().sensor_ok; }); }, 90s))
          << "monitor never clear: " << locked([&] { return last_status().reason; });
    } else {
      ASSERT_TRUE(pbd::test::eventually([&] {
        return locked([&] { return last_status().sensor_ok && last_status().reason.rfind("learning", 0) != 0 &&
                                   last_status().reason.find("waiting") == std::string::npos; });
      }, 90s)) << "background never learned: " << locked([&] { return last_status().reason; });
    }
    t_start = drv->now_s();
    wall_start = std::chrono::steady_clock::now();
    drv->start_executor();
    t0 = locked([&] { return drv->scene_t0; });
    ASSERT_TRUE(std::isfinite(t0));
    ASSERT_LT(t_start - t0, scene.scene.people[0].start_time - 1.0) << "the monitor took too long to clear";
  }

  /// Scene time when people[0] has walked `distance` along its path.
  double walked(double distance) const {
    const auto& p = scene.scene.people[0];
    return p.start_time + distance / p.speed;
  }
  double path_length() const {
    double len = 0;
    const auto& path = scene.scene.people[0].path;
    for (size_t i = 1; i < path.size(); ++i) len += std::hypot(path[i][0] - path[i - 1][0], path[i][1] - path[i - 1][1]);
    return len;
  }
};

/// What a walk-in did to the arm (from the records, on the simulated clock).
/// The monitored space of the lab's rooms ([-3, 3]^2 x [0, 3]): inside the walls and below the ceiling by 5 cm, from the
/// floor, so that their shadows fall outside it.
const std::vector<double> kRoomInside{-2.95, 2.95, -2.95, 2.95, 0.0, 2.95};

struct WalkResult {
  double first_slow = NAN, first_stop = NAN;   // process clock [s]
  double min_all = INFINITY, t_closest = 0, speed_closest = 0, min_moving = INFINITY, max_speed_near = 0;
  pbd::ur::Vec6 q_closest{};
  double resumed = NAN, moving_after = 0;      // scene time [s], m/s
  int hidden_stops = 0;
};

/// The walk-in criteria shared by the tests: the arm alone (before `person_in`) never Stop and at scale 1 after the
/// ramp; Slow before Stop, the first Stop a person's; never faster than 1 cm/s while the true separation is below
/// C + Z_r + the residual, at rest when the person is closest; Clear at scale 1 and moving again after `person_out`.
WalkResult check_walk(SafetyLabRig& lab, double person_in, double person_out) {
  WalkResult w;
  std::vector<StateRec> states;
  std::vector<StatusRec> statuses;
  lab.locked([&] {
    states = lab.drv->states;
    statuses = lab.drv->statuses;
    return 0;
  });
  const double t0 = lab.t0, t_start = lab.t_start;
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
  for (const auto& s : statuses) {
    if (s.t < t_start + 0.2) continue;
    if (s.zone == 1 && std::isnan(w.first_slow)) w.first_slow = s.t;
    if (s.zone == 2 && std::isnan(w.first_stop)) {
      w.first_stop = s.t;
      EXPECT_TRUE(s.sensor_ok) << s.reason;
    }
    if (s.zone == 2 && s.sensor_ok && s.reason.find("hidden space") != std::string::npos) ++w.hidden_stops;
  }
  EXPECT_FALSE(std::isnan(w.first_slow)) << "never slowed";
  EXPECT_FALSE(std::isnan(w.first_stop)) << "never stopped";
  EXPECT_LT(w.first_slow, w.first_stop);
  const double guard = kC + kZr + kResidual;
  for (const auto& r : states) {
    if (r.t < t_start) continue;
    const double d = true_distance(lab.scene.scene, r.t - t0, r.q);
    if (r.speed > 0.01) w.min_moving = std::min(w.min_moving, d);
    if (d < w.min_all) {
      w.min_all = d;
      w.t_closest = r.t - t0;
      w.speed_closest = r.speed;
      w.q_closest = r.q;
    }
    if (d < 0.6) w.max_speed_near = std::max(w.max_speed_near, r.speed);
  }
  std::printf("closed loop: first Slow at %.3f s, first Stop at %.3f s (scene time); true separation: min %.3f m at %.3f s "
              "(arm speed there %.4f m/s), min while moving > 1 cm/s %.3f m (guard C + Z_r + residual = %.3f m), "
              "largest speed within 0.6 m %.3f m/s; Stop statuses decided by hidden space behind the person: %d\n",
              w.first_slow - t0, w.first_stop - t0, w.min_all, w.t_closest, w.speed_closest, w.min_moving, guard,
              w.max_speed_near, w.hidden_stops);
  EXPECT_LT(w.min_all, 0.6) << "the person never came close: the scene does not test anything";
  EXPECT_GE(w.min_moving, guard);
  EXPECT_LT(w.speed_closest, 0.01);
  for (const auto& s : statuses)
    if (s.t - t0 > person_out && s.zone == 0 && s.scale == 1.0 && std::isnan(w.resumed)) w.resumed = s.t - t0;
  EXPECT_FALSE(std::isnan(w.resumed)) << "never cleared after the person left";
  for (const auto& r : states)
    if (!std::isnan(w.resumed) && r.t - t0 > w.resumed) w.moving_after = std::max(w.moving_after, r.speed);
  EXPECT_GT(w.moving_after, 0.1) << "the arm did not resume by itself; executor " << lab.locked([&] {
    return std::to_string(lab.drv->exec_state) + " " + lab.drv->exec_reason; });
  std::printf("clear again at %.3f s (person out at %.3f s), moving again at up to %.3f m/s\n", w.resumed, person_out,
              w.moving_after);
  return w;
}

}  // namespace

TEST(SafetyLab, APersonWalkingInSlowsAndStopsTheArmItResumesAndStaleFramesLatchUntilRestart) {
  const fs::path dir = fs::temp_directory_path() / ("pbd_safety_lab_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  std::ofstream(dir / "walk.yaml") << kScene;
  SafetyLabRig lab;
  lab.start((dir / "walk.yaml").string(), 25, 1700, kPauseAt, kPause, kRoomInside);
  if (HasFatalFailure()) return;
  lab.learn_and_start();
  if (HasFatalFailure()) return;
  SafetyDriver* drv = lab.drv;
  const double t0 = lab.t0;
  auto last_status = [&] { return lab.last_status(); };
  const double person_in = lab.walked(1.0);   // through the wall at x = 3 (1 m)
  const double person_out = lab.walked(lab.path_length());
  // wait until the person has left and the arm has resumed (or give up: a hang guard only)
  ASSERT_TRUE(pbd::test::eventually([&] { return drv->now_s() - t0 > person_out + 4.0; }, 150s)) << "simulated time stalled";
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - lab.wall_start).count();
  std::printf("%.2f s of simulated time in %.2f s of wall time (%.2fx real time)\n", drv->now_s() - lab.t_start, wall,
              (drv->now_s() - lab.t_start) / wall);
  check_walk(lab, person_in, person_out);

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
  lab.locked([&] {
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
  lab.locked([&] {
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
  ASSERT_TRUE(pbd::test::eventually([&] { return lab.locked([&] { return last_status().sensor_ok && last_status().zone == 0; }); }, 60s))
      << lab.locked([&] { return last_status().reason; });
  lab.locked([&] {
    drv->at_a = !drv->at_a;
    drv->move_target_locked(drv->at_a ? drv->a : drv->b);
    return 0;
  });
  drv->flip = true;
  drv->start_executor();
  const double t_restart = drv->now_s();
  ASSERT_TRUE(pbd::test::eventually([&] {
    return lab.locked([&] { return !drv->states.empty() && drv->states.back().t > t_restart && drv->states.back().speed > 0.05; });
  }, 60s)) << "the arm did not move after the restart";
  // ---- the camera process ends ----
  lab.hosts[3]->shutdown();
  const double t_kill = drv->now_s();
  ASSERT_TRUE(pbd::test::eventually([&] { return lab.locked([&] { return drv->exec_state == pbd::msg::EXECUTOR_LATCHED; }); }, 30s));
  lab.locked([&] {
    stale_after(t_kill - 0.5, last_frame, stop_at, why);
    return 0;
  });
  detect = stop_at - last_frame;
  std::printf("camera process ended: Stop (%s) %.1f ms after the last frame\n", why.c_str(), detect * 1e3);
  EXPECT_LE(detect, 3.0 / 30.0 + 0.02);
  fs::remove_all(dir);
}

namespace {
/// Pixels of the scene's people in view at scene time t with the arm at q: nearer than the same frame without people
/// (noise-free renders). With `furniture` false the boxes are taken out: what the person would cover unoccluded.
int person_pixels(pbd::scene::Scene s, double t, const pbd::ur::Vec6& q, bool furniture) {
  s.robot.q = q;
  s.sensor.noise_coefficient = 0;
  s.sensor.dropout = 0;
  if (!furniture) s.boxes.clear();
  pbd::scene::Renderer r(s.sensor);
  const auto with = r.render(s, t, 1, 1);
  s.people.clear();
  const auto without = r.render(s, t, 1, 1);
  int n = 0;
  for (size_t i = 0; i < with.size(); ++i)
    if (with[i] < without[i]) ++n;
  return n;
}
}  // namespace

// An occluded person still counts, in the closed loop (issue 10): config/scenes/occluded_walk_in.yaml, a person walking
// along the arm behind a 1.2 m cabinet (furniture: part of the learned background) that hides their legs and hips
// from the Kinect while they are closest. The arm still slows (Slow before Stop) and stops before the true separation
// (scene ground truth, the whole body) falls below C + Z_r + the residual, is at rest when the person is closest, and
// resumes by itself after they leave. The renderer measures how much of the person the cabinet hid at the first Stop
// and when they were closest (asserted: more than a fifth, less than all). DDS domain 32, ursim port_base 1750.
// No monitored_space here: the cabinet's own static shadow reaches the arm's base at floor level (the setup report,
// Unobserved.TheLabScenesSetupReports), which would keep the arm stopped the whole time (as in the pillar test below);
// this test is about the shadow of the partly visible person.
TEST(SafetyLab, APersonPartlyHiddenBehindACabinetStillSlowsAndStopsTheArmAndItResumesAfterTheyLeave) {
  SafetyLabRig lab;
  lab.start(std::string(PBD_SOURCE_DIR) + "/config/scenes/occluded_walk_in.yaml", 32, 1750);
  if (HasFatalFailure()) return;
  ASSERT_FALSE(lab.scene.scene.boxes.empty()) << "the scene has no obstacle";
  lab.learn_and_start();
  if (HasFatalFailure()) return;
  const double person_in = lab.walked(1.0);   // through the wall at x = 3 and 0.6 m in
  const double person_out = lab.walked(lab.path_length());
  ASSERT_TRUE(pbd::test::eventually([&] { return lab.drv->now_s() - lab.t0 > person_out + 4.0; }, 150s)) << "simulated time stalled";
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - lab.wall_start).count();
  std::printf("%.2f s of simulated time in %.2f s of wall time\n", lab.drv->now_s() - lab.t_start, wall);
  const WalkResult w = check_walk(lab, person_in, person_out);
  if (std::isnan(w.first_stop)) return;
  // how much of the person the cabinet hid: at the first Stop (the arm's joints then) and when they were closest
  pbd::ur::Vec6 q_stop{};
  lab.locked([&] {
    for (const auto& r : lab.drv->states)
      if (r.t <= w.first_stop) q_stop = r.q;
    return 0;
  });
  const double t_stop = w.first_stop - lab.t0;
  const int seen_stop = person_pixels(lab.scene.scene, t_stop, q_stop, true);
  const int all_stop = person_pixels(lab.scene.scene, t_stop, q_stop, false);
  const int seen_close = person_pixels(lab.scene.scene, w.t_closest, w.q_closest, true);
  const int all_close = person_pixels(lab.scene.scene, w.t_closest, w.q_closest, false);
  std::printf("the cabinet hid %.0f %% of the person at the first Stop (%d of %d pixels seen) and %.0f %% when they were "
              "closest (%d of %d seen, true separation %.3f m)\n", 100.0 * (all_stop - seen_stop) / std::max(1, all_stop),
              seen_stop, all_stop, 100.0 * (all_close - seen_close) / std::max(1, all_close), seen_close, all_close, w.min_all);
  ASSERT_GT(all_close, 1000);
  EXPECT_LT(seen_close, 0.8 * all_close) << "the cabinet did not hide the person when closest: nothing occluded";
  EXPECT_GT(seen_close, 0) << "wholly hidden";
  EXPECT_LT(seen_stop, 0.8 * all_stop) << "the person was not partly hidden when the arm stopped";
}

// Space the camera cannot see counts as occupied, in the closed loop (issue 10): config/scenes/pillar_walk_in.yaml, the
// walk-in person wholly hidden behind a floor-to-ceiling pillar for about 1.9 s. With the room as the monitored space,
// the pillar's shadow (from the Kinect high in the corner) reaches the arm's base at floor level (the setup report:
// Unobserved.TheLabScenesSetupReports), so no separation is ever known to be safe: the monitor keeps the arm stopped the
// whole time — before, while and after the person walks past hidden — with "unobserved space behind furniture" as
// its reason, sensor_ok (not a fault), and the arm never moves faster than 5 mm/s. DDS domain 33, ursim port_base 1760.
TEST(SafetyLab, APillarsShadowThatReachesTheArmKeepsItStoppedAndSaysWhy) {
  SafetyLabRig lab;
  lab.start(std::string(PBD_SOURCE_DIR) + "/config/scenes/pillar_walk_in.yaml", 33, 1760, 0, 0, kRoomInside);
  if (HasFatalFailure()) return;
  ASSERT_FALSE(lab.scene.scene.boxes.empty()) << "the scene has no pillar";
  lab.learn_and_start(false);
  if (HasFatalFailure()) return;
  const double person_out = lab.walked(lab.path_length());
  ASSERT_TRUE(pbd::test::eventually([&] { return lab.drv->now_s() - lab.t0 > person_out + 1.0; }, 150s)) << "simulated time stalled";
  std::vector<StateRec> states;
  std::vector<StatusRec> statuses;
  lab.locked([&] {
    states = lab.drv->states;
    statuses = lab.drv->statuses;
    return 0;
  });
  int n = 0, unobserved = 0;
  for (const auto& st : statuses) {
    if (st.t < lab.t_start) continue;
    ++n;
    EXPECT_EQ(st.zone, 2) << "at " << st.t - lab.t0 << " s: " << st.reason;
    EXPECT_TRUE(st.sensor_ok) << st.reason;
    if (st.reason.find("unobserved space behind furniture") != std::string::npos) ++unobserved;
  }
  EXPECT_GT(n, 500);
  EXPECT_GT(unobserved, 0.95 * n) << "Stop decided by something else than the unobserved space";
  double fastest = 0, min_true = INFINITY;
  for (const auto& r : states) {
    if (r.t < lab.t_start) continue;
    fastest = std::max(fastest, r.speed);
    min_true = std::min(min_true, true_distance(lab.scene.scene, r.t - lab.t0, r.q));
  }
  std::printf("pillar: %d statuses after the start, all Stop, %d decided by the unobserved space; arm at most %.4f m/s; the "
              "hidden person came to %.3f m of the arm (true separation)\n", n, unobserved, fastest, min_true);
  EXPECT_LT(fastest, 0.005);
  EXPECT_LT(min_true, 0.6) << "the person never came close: the scene does not test anything";
}
