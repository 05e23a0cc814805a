// ur10_bridge against the simulated controller over real TCP: pbd::ursim::Server over a SimController (UR10,
// CB3, 125 Hz) on 127.0.0.1, stepped in real time by a thread of the test; a ProcessHost with the bridge and a
// probe component that reads robot/state and writes commands. DDS domains 90..99 and 50..54.
#include "../../common/host_test_util.hpp"
#include <pbd/component.hpp>
#include <pbd/runtime.hpp>
#include <pbd/ur/kinematics.hpp>
#include <pbd/ur10/socket.hpp>
#include <pbd/ur10/ur10_bridge.hpp>
#include <pbd/ursim/server.hpp>
#include <pbd/ursim/sim_controller.hpp>

#include "sim_thread.hpp"

#include <gtest/gtest.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <thread>
#include <unistd.h>

namespace {

using namespace std::chrono_literals;
using pbd::ursim::GroundTruth;
using pbd::ur10::test::SimThread;

/// Reads robot/state (also while inactive) and writes commands on demand from the test thread.
class BridgeProbe : public pbd::Component {
public:
  static void declare(pbd::Declare<BridgeProbe>& d) {
    d.type("test_bridge_probe", "Reads robot/state, writes robot commands on demand (ur10_bridge tests)")
        .read("state", &BridgeProbe::state_in_, "robot/state", pbd::QosSpec::state_stream(), "robot state")
        .when_inactive()
        .write("twist", &BridgeProbe::twist_out_, "robot/cmd_twist", pbd::QosSpec::command(), "twist commands")
        .write("joint", &BridgeProbe::joint_out_, "robot/cmd_joint_velocity", pbd::QosSpec::command(), "joint commands")
        .write("control", &BridgeProbe::control_out_, "robot/control", pbd::QosSpec::event(), "control requests");
  }
  void on_configure() override {
    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      last_ = s;
      ++received_;
    });
  }
  uint64_t received() const {
    std::lock_guard<std::mutex> l(mu_);
    return received_;
  }
  pbd::msg::RobotState last() const {
    std::lock_guard<std::mutex> l(mu_);
    return last_;
  }
  bool matched() const { return twist_out_.matched() > 0 && joint_out_.matched() > 0 && control_out_.matched() > 0; }
  pbd::WriteResult twist(double vx, double horizon_s = 0.05, double acceleration = 0.5) {
    std::lock_guard<std::mutex> l(mu_);
    tw_.robot_id("ur10");
    tw_.seq(tw_.seq() + 1);
    tw_.stamp_ns(clock().now_ns());
    tw_.twist().linear().x(vx);
    tw_.acceleration(acceleration);
    tw_.horizon_s(horizon_s);
    return twist_out_.write(tw_);
  }
  pbd::WriteResult joint(double qd0, double horizon_s = 0.05) {
    std::lock_guard<std::mutex> l(mu_);
    jv_.robot_id("ur10");
    jv_.seq(jv_.seq() + 1);
    jv_.stamp_ns(clock().now_ns());
    jv_.qd()[0] = qd0;
    jv_.acceleration(1.0);
    jv_.horizon_s(horizon_s);
    return joint_out_.write(jv_);
  }
  pbd::WriteResult control(pbd::msg::RobotCommand c, double value = 0, const std::array<double, 6>& joints = {}) {
    pbd::msg::RobotControl m;
    m.command(c);
    m.value(value);
    m.joints(joints);
    return control(m);
  }
  /// Any request (robot_id, seq, stamp and version filled in).
  pbd::WriteResult control(pbd::msg::RobotControl m) {
    std::lock_guard<std::mutex> l(mu_);
    m.schema_version(pbd::msg::RobotControl_SCHEMA_VERSION);
    m.robot_id("ur10");
    m.seq(++control_seq_);
    m.stamp_ns(clock().now_ns());
    return control_out_.write(m);
  }

private:
  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Output<pbd::msg::TwistCommand> twist_out_;
  pbd::Output<pbd::msg::JointVelocityCommand> joint_out_;
  pbd::Output<pbd::msg::RobotControl> control_out_;
  mutable std::mutex mu_;
  pbd::msg::RobotState last_;
  pbd::msg::TwistCommand tw_;
  pbd::msg::JointVelocityCommand jv_;
  uint64_t received_ = 0, control_seq_ = 0;
};

using pbd::test::eventually;

pbd::Composition composition(int domain, const pbd::ursim::Ports& ports,
                             const std::map<std::string, pbd::ParamValue>& extra = {}) {
  pbd::Composition c = pbd::test::local_composition("ur10-bridge-test", domain);
  pbd::ProcessSpec p;
  p.name = "robot";
  p.machine = "local";
  p.recovery.max_attempts = 100;
  p.recovery.backoff_initial_s = 0.05;
  p.recovery.backoff_max_s = 0.3;
  pbd::ComponentInstance bridge;
  bridge.type = "ur10_bridge";
  bridge.name = "bridge";
  bridge.params = {{"rtde_port", int64_t{ports.rtde}},
                   {"script_port", int64_t{ports.realtime}},
                   {"dashboard_port", int64_t{ports.dashboard}},
                   {"connect_timeout_s", 0.5},
                   {"reconnect_backoff_s", 0.05},
                   {"data_timeout_s", 0.5}};
  for (const auto& [k, v] : extra) bridge.params[k] = v;
  pbd::ComponentInstance probe;
  probe.type = "test_bridge_probe";
  probe.name = "probe";
  p.components = {bridge, probe};
  c.processes.push_back(p);
  return c;
}

pbd::HostOptions options() { return pbd::test::quiet_host_options(); }

/// A running host with the bridge and the probe, both active.
struct Rig {
  Rig(int domain, const pbd::ursim::Ports& ports, const std::map<std::string, pbd::ParamValue>& extra = {})
      : host(composition(domain, ports, extra), "robot", options()) {
    const pbd::StartReport r = host.start();
    EXPECT_TRUE(r.ok) << r.str();
    bridge = dynamic_cast<pbd::ur10::Ur10Bridge*>(host.component("bridge"));
    probe = dynamic_cast<BridgeProbe*>(host.component("probe"));
    EXPECT_TRUE(bridge && probe);
    EXPECT_TRUE(eventually([&] { return probe->matched(); }));
  }
  ~Rig() { host.shutdown(); }
  pbd::LifecycleState bridge_state() {
    for (const auto& s : host.status()) {
      if (s.name == "bridge") return s.state;
    }
    return pbd::LifecycleState::Finalized;
  }
  pbd::ProcessHost host;
  pbd::ur10::Ur10Bridge* bridge = nullptr;
  BridgeProbe* probe = nullptr;
};

double norm3(double x, double y, double z) { return std::sqrt(x * x + y * y + z * z); }
double joint_speed(const GroundTruth& g) {
  double m = 0;
  for (double v : g.qd) m = std::max(m, std::abs(v));
  return m;
}

/// Sends twist commands at 125 Hz for `seconds` of wall time (pacing only; outcomes are checked on the truth).
void stream_twist(BridgeProbe& p, double vx, double seconds, double horizon_s = 0.05) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  auto next = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() < end) {
    p.twist(vx, horizon_s);
    next += 8ms;
    std::this_thread::sleep_until(next);
  }
}

TEST(Ur10BridgeSim, StreamsStateAtTheControllerRateAndRefusesBeforeStart) {
  SimThread sim(-1);
  Rig rig(90, sim.ports());
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_TRUE(eventually([&] { return rig.probe->received() >= 20; }));
  const pbd::msg::RobotState a = rig.probe->last();
  ASSERT_TRUE(eventually([&] { return rig.probe->last().controller_time_s() >= a.controller_time_s() + 1.0; }, 20s));
  const pbd::msg::RobotState b = rig.probe->last();
  // One state per controller period: seq advances by 125 per simulated second (± a package).
  const double rate = static_cast<double>(b.seq() - a.seq()) / (b.controller_time_s() - a.controller_time_s());
  EXPECT_NEAR(rate, 125.0, 2.0);
  EXPECT_EQ(b.robot_id(), "ur10");
  EXPECT_EQ(b.schema_version(), pbd::msg::RobotState_SCHEMA_VERSION);
  EXPECT_EQ(b.robot_mode(), pbd::msg::ROBOT_MODE_RUNNING);
  EXPECT_EQ(b.safety_mode(), pbd::msg::SAFETY_MODE_NORMAL);
  EXPECT_EQ(b.controller_major(), 3u);
  EXPECT_FALSE(b.freedrive());
  EXPECT_FALSE(b.protective_stop());
  // The reported pose is the forward kinematics of the reported joints (the arm is at rest at home).
  const pbd::ur::Vec6 q{b.q()[0], b.q()[1], b.q()[2], b.q()[3], b.q()[4], b.q()[5]};
  const pbd::ur::Vec6 fk = pbd::ur::forward_pose(pbd::ur::arm(pbd::ur::Model::UR10), q);
  EXPECT_NEAR(b.tcp_pose().position().x(), fk[0], 1e-9);
  EXPECT_NEAR(b.tcp_pose().position().z(), fk[2], 1e-9);
  EXPECT_NEAR(b.q()[1], sim.truth().q[1], 1e-9);

  // Active but not started: commands are refused and counted; the arm does not move.
  stream_twist(*rig.probe, 0.05, 0.3);
  EXPECT_TRUE(eventually([&] { return rig.bridge->stats().refused_not_started >= 10; }));
  EXPECT_EQ(rig.bridge->stats().commands_sent, 0u);
  EXPECT_NE(sim.truth().command, "speedl");
  EXPECT_LT(joint_speed(sim.truth()), 1e-9);
  EXPECT_EQ(rig.bridge_state(), pbd::LifecycleState::Active);
}

TEST(Ur10BridgeSim, ScriptLinesTwistMovesTheArmAndItStopsWithoutCommands) {
  SimThread sim(-1);
  Rig rig(91, sim.ports(), {{"command_path", std::string("script_lines")}});
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started; }));

  // A NaN command is refused and counted; so is one that is too fast. Neither reaches the controller.
  rig.probe->twist(std::numeric_limits<double>::quiet_NaN());
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().refused_non_finite == 1; }));
  rig.probe->twist(1.0);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().refused_over_limit == 1; }));
  EXPECT_EQ(rig.bridge->stats().commands_sent, 0u);
  EXPECT_LT(joint_speed(sim.truth()), 1e-9);

  const GroundTruth g0 = sim.truth();
  const double v = 0.05;   // [m/s] along base x
  stream_twist(*rig.probe, v, 1.0);
  const GroundTruth g1 = sim.last_commanding_truth();
  EXPECT_EQ(g1.command, "speedl");
  EXPECT_NEAR(g1.commanded[0], v, 1e-12);
  // The arm moved along +x as commanded (the ramp takes v/a = 0.1 s), not along y or z, and the tool pose is
  // the kinematics of the joints.
  const double dx = g1.tcp_pose[0] - g0.tcp_pose[0];
  const double dt = g1.time - g0.time;
  EXPECT_GT(dx, 0.5 * v * dt);
  EXPECT_LT(dx, 1.05 * v * dt);
  EXPECT_NEAR(g1.tcp_pose[1], g0.tcp_pose[1], 2e-3);
  EXPECT_NEAR(g1.tcp_pose[2], g0.tcp_pose[2], 2e-3);
  const pbd::ur::Vec6 fk = pbd::ur::forward_pose(pbd::ur::arm(pbd::ur::Model::UR10), g1.q);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(g1.tcp_pose[static_cast<size_t>(k)], fk[static_cast<size_t>(k)], 1e-9);
  const pbd::ur::Vec6 twist = pbd::ur::multiply(pbd::ur::jacobian(pbd::ur::arm(pbd::ur::Model::UR10), g1.q), g1.qd);
  EXPECT_NEAR(twist[0], v, 0.01);
  EXPECT_NEAR(norm3(twist[1], twist[2], 0), 0, 0.005);


  // No more commands: the arm stops by itself within horizon + v/a of the last command (+ a few periods).
  ASSERT_TRUE(eventually([&] { return joint_speed(sim.truth()) < 1e-9 && sim.truth().time > sim.last_moving_time() + 0.1; }));
  const double stop_time = sim.last_moving_time() - sim.last_command_time();
  EXPECT_GT(stop_time, 0.05);
  EXPECT_LT(stop_time, 0.05 + v / 0.5 + 3 * sim.period());
  EXPECT_GT(rig.bridge->stats().commands_sent, 50u);
}

TEST(Ur10BridgeSim, StopDisarmsAndFreedriveRefusesCommands) {
  SimThread sim(-1);
  Rig rig(92, sim.ports());
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started; }));
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_STOP), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return !rig.bridge->stats().started; }));
  const uint64_t refused = rig.bridge->stats().refused_not_started;
  rig.probe->twist(0.05);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().refused_not_started > refused; }));

  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_FREEDRIVE_ON), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return sim.freedrive() && rig.probe->last().freedrive(); }));
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);   // refused while in freedrive
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_FREEDRIVE_OFF), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return !sim.freedrive() && !rig.probe->last().freedrive(); }));
  EXPECT_FALSE(rig.bridge->stats().started);
  EXPECT_EQ(rig.bridge->stats().commands_sent, 0u);
}

TEST(Ur10BridgeSim, SpeedSliderJointVelocityAndMoveJoints) {
  SimThread sim(-1);
  Rig rig(94, sim.ports());
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_SPEED_SLIDER, 0.5), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return std::abs(rig.probe->last().target_speed_fraction() - 0.5) < 1e-12; }));
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_SPEED_SLIDER, 1.0), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return std::abs(rig.probe->last().target_speed_fraction() - 1.0) < 1e-12; }));

  // Not started: a move is ignored, a joint velocity refused.
  const GroundTruth g0 = sim.truth();
  std::array<double, 6> target{};
  for (size_t j = 0; j < 6; ++j) target[j] = g0.q[j];
  target[0] += 0.05;
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_MOVE_JOINTS, 0, target), pbd::WriteResult::Ok);
  rig.probe->joint(0.1);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().refused_not_started >= 1 && rig.bridge->stats().controls >= 3; }));
  EXPECT_EQ(sim.truth().commands_received, g0.commands_received);

  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started; }));
  const auto end = std::chrono::steady_clock::now() + 300ms;
  auto next = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() < end) {
    rig.probe->joint(0.1);
    next += 8ms;
    std::this_thread::sleep_until(next);
  }
  const GroundTruth g1 = sim.last_commanding_truth();
  EXPECT_EQ(g1.command, "speedj");
  EXPECT_GT(g1.q[0], g0.q[0] + 0.005);
  EXPECT_NEAR(g1.q[1], g0.q[1], 1e-9);
  ASSERT_TRUE(eventually([&] { return joint_speed(sim.truth()) < 1e-9; }));

  // movej to a joint target at the bridge's limited speed.
  for (size_t j = 0; j < 6; ++j) target[j] = sim.truth().q[j];
  target[0] -= 0.05;
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_MOVE_JOINTS, 0, target), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return sim.truth().command == "movej"; }));
  ASSERT_TRUE(eventually([&] { return std::abs(sim.truth().q[0] - target[0]) < 1e-4 && joint_speed(sim.truth()) < 1e-9; }));
}

TEST(Ur10BridgeSim, ConfigureFailsClearlyWithoutAController) {
  pbd::ursim::Ports ports;
  {
    SimThread sim(-1);   // ports that were free a moment ago and have no listener now
    ports = sim.ports();
  }
  pbd::Composition c = composition(95, ports);
  c.processes[0].on_component_error = pbd::ErrorPolicy::Stay;
  pbd::ProcessHost host(c, "robot", options());
  const pbd::StartReport r = host.start();
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.str().find("cannot connect to the RTDE interface at 127.0.0.1:" + std::to_string(ports.rtde)),
            std::string::npos)
      << r.str();
  host.shutdown();
}

TEST(Ur10BridgeSim, ReportsAndUnlocksAProtectiveStop) {
  pbd::ursim::SimOptions o;
  o.protective_stop_unlock_delay = 0.05;
  SimThread sim(-1, o);
  Rig rig(96, sim.ports());
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_TRUE(eventually([&] { return rig.probe->received() > 0 && !rig.probe->last().protective_stop(); }));
  // Another client (a pendant program) raises a protective stop.
  pbd::ur10::net::ConnectResult c = pbd::ur10::net::connect_tcp("127.0.0.1", sim.ports().secondary, 2.0);
  ASSERT_TRUE(c.ok()) << c.error;
  const std::string line = "protective_stop()\n";
  ASSERT_TRUE(pbd::ur10::net::send_all(c.socket, line.data(), line.size(), 2.0));
  ASSERT_TRUE(eventually([&] { return rig.probe->last().protective_stop(); }));
  EXPECT_EQ(rig.probe->last().safety_mode(), pbd::msg::SAFETY_MODE_PROTECTIVE_STOP);
  EXPECT_TRUE(sim.truth().protective_stop);
  // The controller accepts an unlock only after its delay (0.05 s of simulated time).
  const double t_stop = sim.truth().time;
  ASSERT_TRUE(eventually([&] { return sim.truth().time > t_stop + 0.1; }));
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_UNLOCK_PROTECTIVE_STOP), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return !rig.probe->last().protective_stop(); }));
  EXPECT_EQ(rig.probe->last().safety_mode(), pbd::msg::SAFETY_MODE_NORMAL);
  EXPECT_EQ(rig.bridge_state(), pbd::LifecycleState::Active);
}

TEST(Ur10BridgeSim, FailsWhenStateStopsWhileConnectedAndRecovers) {
  SimThread sim(-1);
  Rig rig(97, sim.ports());
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started; }));
  sim.pause(true);   // a hung controller: connected, silent
  ASSERT_TRUE(eventually([&] { return !rig.bridge->stats().connected; }));
  EXPECT_FALSE(rig.bridge->stats().started);
  sim.pause(false);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().connects >= 2 && rig.bridge->stats().connected &&
                                      rig.bridge_state() == pbd::LifecycleState::Active; }, 20s));
  EXPECT_FALSE(rig.bridge->stats().started);
}

/// A port base whose five ports are free now (so that a second server can take the same ones later).
std::unique_ptr<SimThread> sim_on_fixed_ports(int& base) {
  for (int attempt = 0; attempt < 50; ++attempt) {
    // ports 29999 + base .. 30004 + base stay within 30999 .. 65004
    base = 1000 + static_cast<int>((static_cast<unsigned>(getpid()) * 7919u + static_cast<unsigned>(attempt) * 104729u) % 3400u) * 10;
    try {
      return std::make_unique<SimThread>(base);
    } catch (const std::exception&) {
    }
  }
  return nullptr;
}

TEST(Ur10BridgeSim, FailsWhenTheControllerGoesAwayAndRecoversIdle) {
  int base = 0;
  std::unique_ptr<SimThread> sim = sim_on_fixed_ports(base);
  ASSERT_TRUE(sim);
  const pbd::ursim::Ports ports = sim->ports();
  Rig rig(93, ports);
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started; }));
  EXPECT_EQ(rig.bridge->stats().connects, 1u);

  sim.reset();   // the controller goes away: every socket closes
  ASSERT_TRUE(eventually([&] { return !rig.bridge->stats().connected; }));
  EXPECT_FALSE(rig.bridge->stats().started);
  const uint64_t states_down = rig.bridge->stats().states;

  // A new controller on the same ports: the runtime's recovery reconnects.
  for (int attempt = 0; attempt < 100 && !sim; ++attempt) {
    try {
      sim = std::make_unique<SimThread>(base);
    } catch (const std::exception&) {
      std::this_thread::sleep_for(20ms);
    }
  }
  ASSERT_TRUE(sim);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().connects == 2 && rig.bridge_state() == pbd::LifecycleState::Active; }, 20s));
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().states > states_down + 10; }));
  // Idle until started again.
  EXPECT_FALSE(rig.bridge->stats().started);
  const uint64_t refused = rig.bridge->stats().refused_not_started;
  rig.probe->twist(0.05);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().refused_not_started > refused; }));
  EXPECT_NE(sim->truth().command, "speedl");
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started; }));
  stream_twist(*rig.probe, 0.05, 0.2);
  EXPECT_TRUE(eventually([&] { return sim->truth().command == "speedl"; }));
}

std::array<double, 6> tcp_of(const pbd::msg::RobotState& s) {
  const auto& p = s.tcp_offset().position();
  const auto& r = s.tcp_offset().rotation();
  return {p.x(), p.y(), p.z(), r.x(), r.y(), r.z()};
}

TEST(Ur10BridgeSim, ToolOffsetAndPayloadFromParametersAndRobotControl) {
  SimThread sim(-1);
  // From the composition: applied at the connection, reported in robot/state, used by the controller's FK.
  Rig rig(98, sim.ports(), {{"tcp_offset", std::vector<double>{0, 0, 0.15, 0, 0, 0}},
                            {"payload", std::vector<double>{2.5, 0, 0.01, 0.06}}});
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_TRUE(eventually([&] { return std::abs(rig.probe->last().payload_mass() - 2.5) < 1e-12; }));
  pbd::msg::RobotState s = rig.probe->last();
  EXPECT_EQ(s.schema_version(), 2u);
  EXPECT_EQ(tcp_of(s), (std::array<double, 6>{0, 0, 0.15, 0, 0, 0}));
  EXPECT_DOUBLE_EQ(s.payload_cog().y(), 0.01);
  EXPECT_DOUBLE_EQ(s.payload_cog().z(), 0.06);
  // (the test's copy of the controller state is taken just after the step that sent the package)
  EXPECT_TRUE(eventually([&] { return sim.state().payload == 2.5; }));
  EXPECT_EQ(rig.bridge->stats().tool_updates, 1u);
  const pbd::ur::Arm& arm = pbd::ur::arm(pbd::ur::Model::UR10);
  const pbd::ur::Vec6 q{s.q()[0], s.q()[1], s.q()[2], s.q()[3], s.q()[4], s.q()[5]};
  const pbd::ur::Vec6 fk = pbd::ur::forward_pose(arm, q, {0, 0, 0.15, 0, 0, 0});
  EXPECT_NEAR(s.tcp_pose().position().x(), fk[0], 1e-9);
  EXPECT_NEAR(s.tcp_pose().position().y(), fk[1], 1e-9);
  EXPECT_NEAR(s.tcp_pose().position().z(), fk[2], 1e-9);
  EXPECT_GT(std::abs(fk[1] - pbd::ur::forward_pose(arm, q)[1]) + std::abs(fk[2] - pbd::ur::forward_pose(arm, q)[2]), 0.1);

  // Through robot/control, also while not started (it moves nothing).
  pbd::msg::RobotControl m;
  m.command(pbd::msg::ROBOT_SET_TCP);
  m.tcp_offset().position().z(0.2);
  m.tcp_offset().rotation().z(0.5);
  ASSERT_EQ(rig.probe->control(m), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return std::abs(rig.probe->last().tcp_offset().position().z() - 0.2) < 1e-12; }));
  EXPECT_DOUBLE_EQ(rig.probe->last().tcp_offset().rotation().z(), 0.5);
  EXPECT_DOUBLE_EQ(rig.probe->last().payload_mass(), 2.5);   // only the TCP changed
  m = {};
  m.command(pbd::msg::ROBOT_SET_PAYLOAD);
  m.payload_mass(1.25);
  m.payload_cog().x(0.02);
  ASSERT_EQ(rig.probe->control(m), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return std::abs(rig.probe->last().payload_mass() - 1.25) < 1e-12; }));
  EXPECT_DOUBLE_EQ(rig.probe->last().payload_cog().x(), 0.02);
  EXPECT_DOUBLE_EQ(sim.state().tcp_offset[2], 0.2);

  // Out of range or not finite: refused and counted, nothing sent.
  const uint64_t updates = rig.bridge->stats().tool_updates;
  m.payload_mass(25.0);   // over the UR10's 10 kg
  ASSERT_EQ(rig.probe->control(m), pbd::WriteResult::Ok);
  m.command(pbd::msg::ROBOT_SET_TCP);
  m.tcp_offset().position().x(std::numeric_limits<double>::infinity());
  ASSERT_EQ(rig.probe->control(m), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().controls_refused == 2; }));
  EXPECT_EQ(rig.bridge->stats().tool_updates, updates);
  EXPECT_DOUBLE_EQ(sim.state().payload, 1.25);
  EXPECT_FALSE(rig.bridge->stats().started);
  EXPECT_EQ(sim.truth().commands_received, updates + 1);   // the tool programs and activation's stopl only
  EXPECT_LT(joint_speed(sim.truth()), 1e-9);
}

TEST(Ur10BridgeSim, ConfigureRefusesABadToolParameter) {
  SimThread sim(-1);
  pbd::Composition c = composition(50, sim.ports(), {{"payload", std::vector<double>{2.5, 0, 0}}});
  c.processes[0].on_component_error = pbd::ErrorPolicy::Stay;
  pbd::ProcessHost host(c, "robot", options());
  const pbd::StartReport r = host.start();
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.str().find("parameter `payload` needs 4 numbers"), std::string::npos) << r.str();
  host.shutdown();
}

TEST(Ur10BridgeSim, PowerOffPowerOnAndBrakeReleaseThroughTheDashboard) {
  pbd::ursim::SimOptions o;
  o.power_on_delay = 0.05;
  o.brake_release_delay = 0.05;
  SimThread sim(-1, o);
  Rig rig(51, sim.ports());
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started; }));
  ASSERT_TRUE(eventually([&] { return rig.probe->last().robot_mode() == pbd::msg::ROBOT_MODE_RUNNING; }));

  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_POWER_OFF), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.probe->last().robot_mode() == pbd::msg::ROBOT_MODE_POWER_OFF; }));
  EXPECT_FALSE(rig.bridge->stats().started);   // powering off disarms
  EXPECT_EQ(rig.probe->last().robot_status_bits() & 1u, 0u);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_POWER_ON), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.probe->last().robot_mode() == pbd::msg::ROBOT_MODE_IDLE; }));
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_BRAKE_RELEASE), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.probe->last().robot_mode() == pbd::msg::ROBOT_MODE_RUNNING; }));
  EXPECT_EQ(rig.bridge->stats().controls_refused, 0u);
  EXPECT_EQ(rig.bridge_state(), pbd::LifecycleState::Active);
  EXPECT_FALSE(rig.bridge->stats().started);   // idle until the next START
}

const std::map<std::string, pbd::ParamValue> kRegisters{{"command_path", std::string("rtde_registers")}};

TEST(Ur10BridgeSim, RegisterPathTwistMovesTheArmAndItStopsWithoutCommands) {
  SimThread sim(-1);
  Rig rig(52, sim.ports(), kRegisters);
  ASSERT_TRUE(rig.bridge && rig.probe);
  // Not started: refused, nothing uploaded.
  rig.probe->twist(0.05);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().refused_not_started >= 1; }));
  EXPECT_EQ(rig.bridge->stats().program_uploads, 0u);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started; }));
  EXPECT_EQ(rig.bridge->stats().program_uploads, 1u);
  ASSERT_TRUE(eventually([&] { return sim.state().program_name == "pbd_rtde_control" && sim.state().program_running; }));
  const uint64_t programs = sim.truth().commands_received;
  rig.probe->twist(std::numeric_limits<double>::quiet_NaN());
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().refused_non_finite == 1; }));
  EXPECT_EQ(rig.bridge->stats().commands_sent, 0u);

  const GroundTruth g0 = sim.truth();
  const double v = 0.05;
  stream_twist(*rig.probe, v, 1.0);
  const GroundTruth g1 = sim.last_commanding_truth();
  EXPECT_EQ(g1.command, "speedl");
  EXPECT_NEAR(g1.commanded[0], v, 1e-12);
  const double dx = g1.tcp_pose[0] - g0.tcp_pose[0];
  const double dt = g1.time - g0.time;
  EXPECT_GT(dx, 0.5 * v * dt);
  EXPECT_LT(dx, 1.05 * v * dt);
  EXPECT_NEAR(g1.tcp_pose[1], g0.tcp_pose[1], 2e-3);
  EXPECT_NEAR(g1.tcp_pose[2], g0.tcp_pose[2], 2e-3);
  // Every command went through the registers: no URScript was sent after the program.
  EXPECT_EQ(sim.truth().commands_received, programs);
  EXPECT_GT(rig.bridge->stats().commands_sent, 50u);

  // No more commands: at rest within horizon + v/a of the last register write (+ a few periods).
  ASSERT_TRUE(eventually([&] { return joint_speed(sim.truth()) < 1e-9 && sim.truth().time > sim.last_moving_time() + 0.1; }));
  const double stop_time = sim.last_moving_time() - sim.last_register_time();
  EXPECT_GT(stop_time, 0.05);
  EXPECT_LT(stop_time, 0.05 + v / 0.5 + 3 * sim.period());
  EXPECT_TRUE(sim.state().program_running);   // it holds, waiting for the next command
  EXPECT_EQ(rig.bridge->stats().program_uploads, 1u);
}

TEST(Ur10BridgeSim, RegisterPathJointVelocityAndAMoveThatAbortsTheProgram) {
  SimThread sim(-1);
  Rig rig(53, sim.ports(), kRegisters);
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started; }));
  const GroundTruth g0 = sim.truth();
  auto stream_joint = [&](double qd0, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    auto next = std::chrono::steady_clock::now();
    while (std::chrono::steady_clock::now() < end) {
      rig.probe->joint(qd0);
      next += 8ms;
      std::this_thread::sleep_until(next);
    }
  };
  stream_joint(0.1, 0.3);
  EXPECT_EQ(sim.truth().command, "speedj");
  EXPECT_GT(sim.truth().q[0], g0.q[0] + 0.005);
  EXPECT_NEAR(sim.truth().q[1], g0.q[1], 1e-9);
  ASSERT_TRUE(eventually([&] { return joint_speed(sim.truth()) < 1e-9; }));

  // movej is a line statement: it replaces the register program, which is uploaded again with the next command.
  std::array<double, 6> target{};
  for (size_t j = 0; j < 6; ++j) target[j] = sim.truth().q[j];
  target[0] -= 0.05;
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_MOVE_JOINTS, 0, target), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return sim.truth().command == "movej"; }));
  ASSERT_TRUE(eventually([&] { return std::abs(sim.truth().q[0] - target[0]) < 1e-4 && joint_speed(sim.truth()) < 1e-9; }));
  EXPECT_EQ(rig.bridge->stats().program_uploads, 1u);
  const double q0 = sim.truth().q[0];
  stream_joint(-0.1, 0.3);
  EXPECT_EQ(rig.bridge->stats().program_uploads, 2u);
  EXPECT_EQ(sim.truth().command, "speedj");
  EXPECT_LT(sim.truth().q[0], q0 - 0.005);
  ASSERT_TRUE(eventually([&] { return joint_speed(sim.truth()) < 1e-9; }));

  // STOP aborts it too (a stopl statement replaces the program).
  const uint64_t received = sim.truth().commands_received;
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_STOP), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return !rig.bridge->stats().started && sim.truth().commands_received > received; }));
  EXPECT_TRUE(eventually([&] { return sim.state().program_name != "pbd_rtde_control" || !sim.state().program_running; }));
  EXPECT_LT(joint_speed(sim.truth()), 1e-9);
}

TEST(Ur10BridgeSim, RegisterPathAProtectiveStopEndsTheProgramAndUnlockAndCommandsResume) {
  pbd::ursim::SimOptions o;
  o.protective_stop_unlock_delay = 0.05;
  SimThread sim(-1, o);
  Rig rig(54, sim.ports(), kRegisters);
  ASSERT_TRUE(rig.bridge && rig.probe);
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return rig.bridge->stats().started && sim.state().program_running; }));
  pbd::ur10::net::ConnectResult c = pbd::ur10::net::connect_tcp("127.0.0.1", sim.ports().secondary, 2.0);
  ASSERT_TRUE(c.ok()) << c.error;
  const std::string line = "sec stopper():\n  protective_stop()\nend\n";
  ASSERT_TRUE(pbd::ur10::net::send_all(c.socket, line.data(), line.size(), 2.0));
  ASSERT_TRUE(eventually([&] { return rig.probe->last().protective_stop() && !sim.state().program_running; }));
  const double t_stop = sim.truth().time;
  ASSERT_TRUE(eventually([&] { return sim.truth().time > t_stop + 0.1; }));
  ASSERT_EQ(rig.probe->control(pbd::msg::ROBOT_UNLOCK_PROTECTIVE_STOP), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return !rig.probe->last().protective_stop(); }));
  const GroundTruth g0 = sim.truth();
  // Commands resume under a new program: stream until the arm has moved (the upload after the unlock takes
  // longer on a loaded machine; bounded).
  GroundTruth g1 = g0;
  for (int i = 0; i < 100 && g1.tcp_pose[0] - g0.tcp_pose[0] <= 0.3 * 0.03 * 0.5; ++i) {
    stream_twist(*rig.probe, 0.03, 0.1);
    g1 = sim.truth();
  }
  EXPECT_EQ(rig.bridge->stats().program_uploads, 2u);
  // The arm moved along +x under the new program (a displacement: it does not depend on when we look).
  EXPECT_GT(g1.tcp_pose[0] - g0.tcp_pose[0], 0.3 * 0.03 * 0.5);
  EXPECT_NEAR(g1.tcp_pose[1], g0.tcp_pose[1], 2e-3);
}

}  // namespace

PBD_REGISTER_COMPONENT(BridgeProbe)
