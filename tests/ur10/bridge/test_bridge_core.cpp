// BridgeCore without DDS or sockets: RTDE package → RobotState, command checks → URScript lines.
#include <pbd/ur10/bridge_core.hpp>
#include <pbd/ur10/rtde_fields.hpp>
#include <pbd/ur/kinematics.hpp>
#include <pbd/ursim/sim_controller.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

namespace {

using namespace pbd::ur10;
namespace rtde = pbd::ur10::rtde;

constexpr int64_t kNow = 1'700'000'000'000'000'000;   // [ns]

rtde::Recipe bridge_recipe() {
  std::vector<rtde::Field> fields;
  for (const std::string& n : bridge_outputs()) {
    const rtde::FieldInfo* f = rtde::find_field(n, rtde::Direction::Output);
    EXPECT_NE(f, nullptr) << n;
    EXPECT_EQ(f->since_major, 3) << n << " must exist on CB3";
    fields.push_back({n, f->type});
  }
  return rtde::Recipe(1, fields);
}

pbd::msg::TwistCommand twist(double vx, double wz = 0, int64_t stamp = kNow) {
  pbd::msg::TwistCommand c;
  c.robot_id("ur10");
  c.stamp_ns(stamp);
  c.twist().linear().x(vx);
  c.twist().angular().z(wz);
  c.acceleration(0.5);
  c.horizon_s(0.05);
  return c;
}

pbd::msg::JointVelocityCommand jv(double qd0, int64_t stamp = kNow) {
  pbd::msg::JointVelocityCommand c;
  c.robot_id("ur10");
  c.stamp_ns(stamp);
  c.qd()[0] = qd0;
  c.acceleration(1.0);
  c.horizon_s(0.05);
  return c;
}

TEST(BridgeCore, FillsEveryStateField) {
  BridgeCore core;
  const rtde::Recipe r = bridge_recipe();
  core.bind(r);
  std::vector<rtde::Value> v = r.make_values();
  auto set6 = [&](const char* name, double base) {
    rtde::Vec6 x{};
    for (int k = 0; k < 6; ++k) x[static_cast<size_t>(k)] = base + k;
    v[static_cast<size_t>(r.index_of(name))] = rtde::Value::of_vec6(x);
  };
  v[static_cast<size_t>(r.index_of("timestamp"))] = rtde::Value::of_double(42.5);
  set6("actual_q", 10);
  set6("actual_qd", 20);
  set6("actual_TCP_pose", 30);
  set6("actual_TCP_speed", 40);
  set6("target_q", 50);
  set6("target_qd", 60);
  set6("actual_current", 70);
  set6("joint_temperatures", 80);
  set6("actual_TCP_force", 90);
  set6("target_TCP_pose", 100);
  v[static_cast<size_t>(r.index_of("robot_mode"))] = rtde::Value::of_int32(7);
  v[static_cast<size_t>(r.index_of("safety_mode"))] = rtde::Value::of_int32(3);
  v[static_cast<size_t>(r.index_of("runtime_state"))] = rtde::Value::of_uint32(2);
  v[static_cast<size_t>(r.index_of("robot_status_bits"))] = rtde::Value::of_uint32(0x5);   // power on + teach button
  v[static_cast<size_t>(r.index_of("safety_status_bits"))] = rtde::Value::of_uint32(0x404);
  v[static_cast<size_t>(r.index_of("speed_scaling"))] = rtde::Value::of_double(0.75);
  v[static_cast<size_t>(r.index_of("target_speed_fraction"))] = rtde::Value::of_double(0.5);

  pbd::msg::RobotState s;
  core.fill_state(v, 123, 3, s);
  EXPECT_EQ(s.schema_version(), pbd::msg::RobotState_SCHEMA_VERSION);
  EXPECT_EQ(s.robot_id(), "ur10");
  EXPECT_EQ(s.seq(), 0u);
  EXPECT_DOUBLE_EQ(s.controller_time_s(), 42.5);
  EXPECT_EQ(s.stamp_ns(), 123);
  EXPECT_DOUBLE_EQ(s.q()[5], 15);
  EXPECT_DOUBLE_EQ(s.qd()[0], 20);
  EXPECT_DOUBLE_EQ(s.tcp_pose().position().x(), 30);
  EXPECT_DOUBLE_EQ(s.tcp_pose().rotation().z(), 35);
  EXPECT_DOUBLE_EQ(s.tcp_twist().linear().y(), 41);
  EXPECT_DOUBLE_EQ(s.tcp_twist().angular().x(), 43);
  EXPECT_DOUBLE_EQ(s.target_q()[1], 51);
  EXPECT_DOUBLE_EQ(s.target_qd()[2], 62);
  EXPECT_DOUBLE_EQ(s.joint_current()[3], 73);
  EXPECT_DOUBLE_EQ(s.joint_temperature()[4], 84);
  EXPECT_DOUBLE_EQ(s.tcp_force()[5], 95);
  EXPECT_DOUBLE_EQ(s.target_tcp_pose().position().z(), 102);
  EXPECT_EQ(s.robot_mode(), pbd::msg::ROBOT_MODE_RUNNING);
  EXPECT_EQ(s.safety_mode(), pbd::msg::SAFETY_MODE_PROTECTIVE_STOP);
  EXPECT_EQ(s.runtime_state(), pbd::msg::RUNTIME_STATE_PLAYING);
  EXPECT_EQ(s.robot_status_bits(), 0x5u);
  EXPECT_EQ(s.safety_status_bits(), 0x404u);
  EXPECT_DOUBLE_EQ(s.speed_scaling(), 0.75);
  EXPECT_DOUBLE_EQ(s.target_speed_fraction(), 0.5);
  EXPECT_TRUE(s.freedrive());          // teach button held
  EXPECT_TRUE(s.protective_stop());
  EXPECT_EQ(s.controller_major(), 3u);

  // Normal again, no teach button: freedrive follows only what the bridge started.
  v[static_cast<size_t>(r.index_of("safety_mode"))] = rtde::Value::of_int32(1);
  v[static_cast<size_t>(r.index_of("safety_status_bits"))] = rtde::Value::of_uint32(1);
  v[static_cast<size_t>(r.index_of("robot_status_bits"))] = rtde::Value::of_uint32(1);
  core.fill_state(v, 124, 3, s);
  EXPECT_EQ(s.seq(), 1u);
  EXPECT_FALSE(s.freedrive());
  EXPECT_FALSE(s.protective_stop());
  core.set_script_freedrive(true);
  core.fill_state(v, 125, 3, s);
  EXPECT_TRUE(s.freedrive());
}

TEST(BridgeCore, MissingFieldsAreZero) {
  BridgeCore core;
  const rtde::Recipe r(1, {{"timestamp", rtde::FieldType::Double}});
  core.bind(r);
  std::vector<rtde::Value> v = r.make_values();
  v[0] = rtde::Value::of_double(1.5);
  pbd::msg::RobotState s;
  s.q()[0] = 9;
  core.fill_state(v, 1, 5, s);
  EXPECT_DOUBLE_EQ(s.controller_time_s(), 1.5);
  EXPECT_DOUBLE_EQ(s.q()[0], 0);
  EXPECT_EQ(s.robot_mode(), pbd::msg::ROBOT_MODE_NO_CONTROLLER);
}

TEST(BridgeCore, RefusesBeforeStart) {
  BridgeCore core;
  std::string out;
  EXPECT_EQ(core.twist_to_script(twist(0.1), kNow, out).status, CommandStatus::NotStarted);
  EXPECT_EQ(core.joint_velocity_to_script(jv(0.1), kNow, out).status, CommandStatus::NotStarted);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(core.count(CommandStatus::NotStarted), 2u);
  EXPECT_EQ(core.refused(), 2u);
}

TEST(BridgeCore, TwistBecomesSpeedlWithHorizon) {
  BridgeCore core;
  core.set_started(true);
  std::string out;
  const CommandResult r = core.twist_to_script(twist(0.1, 0.2), kNow + 1'000'000, out);
  ASSERT_TRUE(r.ok()) << r.to_string();
  EXPECT_EQ(out, "speedl([0.1,0.0,0.0,0.0,0.0,0.2],0.5,0.05)\n");
  // Acceleration 0: the limit; above the limit: cut to it; horizon 0: the default; longer: cut.
  auto c = twist(0.1);
  c.acceleration(0);
  c.horizon_s(0);
  out.clear();
  ASSERT_TRUE(core.twist_to_script(c, kNow, out).ok());
  EXPECT_EQ(out, "speedl([0.1,0.0,0.0,0.0,0.0,0.0],1.0,0.1)\n");
  c.acceleration(50);
  c.horizon_s(5);
  out.clear();
  c.stamp_ns(kNow);
  ASSERT_TRUE(core.twist_to_script(c, kNow, out).ok());
  EXPECT_EQ(out, "speedl([0.1,0.0,0.0,0.0,0.0,0.0],1.0,0.2)\n");
  EXPECT_EQ(core.count(CommandStatus::Ok), 3u);
}

TEST(BridgeCore, RefusesBadTwists) {
  BridgeCore core;
  core.set_started(true);
  std::string out;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  CommandResult r = core.twist_to_script(twist(nan), kNow, out);
  EXPECT_EQ(r.status, CommandStatus::NonFinite);
  EXPECT_STREQ(r.field, "twist.linear");
  EXPECT_EQ(core.twist_to_script(twist(0, inf), kNow, out).status, CommandStatus::NonFinite);
  auto c = twist(0.1);
  c.acceleration(nan);
  EXPECT_EQ(core.twist_to_script(c, kNow, out).status, CommandStatus::NonFinite);
  c = twist(0.1);
  c.horizon_s(inf);
  EXPECT_EQ(core.twist_to_script(c, kNow, out).status, CommandStatus::NonFinite);
  c = twist(0.1);
  c.acceleration(-1);
  EXPECT_EQ(core.twist_to_script(c, kNow, out).status, CommandStatus::BadValue);
  r = core.twist_to_script(twist(0.3), kNow, out);   // |v| 0.3 > 0.25
  EXPECT_EQ(r.status, CommandStatus::OverLimit);
  EXPECT_DOUBLE_EQ(r.limit, 0.25);
  EXPECT_NE(r.to_string().find("0.25"), std::string::npos) << r.to_string();
  EXPECT_EQ(core.twist_to_script(twist(0, 1.5), kNow, out).status, CommandStatus::OverLimit);
  // Older than the horizon (0.05 s), from the future, or without a stamp.
  EXPECT_EQ(core.twist_to_script(twist(0.1), kNow + 60'000'000, out).status, CommandStatus::Stale);
  EXPECT_EQ(core.twist_to_script(twist(0.1), kNow - 60'000'000, out).status, CommandStatus::Stale);
  EXPECT_EQ(core.twist_to_script(twist(0.1, 0, 0), kNow, out).status, CommandStatus::Stale);
  c = twist(0.1);
  c.robot_id("ur5");
  EXPECT_EQ(core.twist_to_script(c, kNow, out).status, CommandStatus::WrongRobot);
  c.robot_id("");   // not said: accepted
  EXPECT_TRUE(core.twist_to_script(c, kNow, out).ok());
  EXPECT_EQ(core.refused(), 11u);
  EXPECT_EQ(core.count(CommandStatus::NonFinite), 4u);
  EXPECT_EQ(core.count(CommandStatus::Stale), 3u);
  // Only the accepted command wrote a line.
  EXPECT_EQ(out, "speedl([0.1,0.0,0.0,0.0,0.0,0.0],0.5,0.05)\n");
}

TEST(BridgeCore, JointLimitsFromKinematics) {
  BridgeLimits l;
  l.joint_speed_fraction = 0.5;
  BridgeCore core(l);
  core.set_started(true);
  const auto& arm = pbd::ur::arm(pbd::ur::Model::UR10);
  EXPECT_DOUBLE_EQ(core.joint_speed_max()[0], 0.5 * arm.limits.speed_max[0]);
  EXPECT_DOUBLE_EQ(core.joint_speed_max()[5], 0.5 * arm.limits.speed_max[5]);
  std::string out;
  ASSERT_TRUE(core.joint_velocity_to_script(jv(0.9 * core.joint_speed_max()[0]), kNow, out).ok());
  EXPECT_EQ(out.rfind("speedj([", 0), 0u) << out;
  EXPECT_NE(out.find("],1.0,0.05)\n"), std::string::npos) << out;
  out.clear();
  CommandResult r = core.joint_velocity_to_script(jv(-1.1 * core.joint_speed_max()[0]), kNow, out);
  EXPECT_EQ(r.status, CommandStatus::OverLimit);
  EXPECT_EQ(r.element, 0);
  auto c = jv(0.1);
  c.qd()[3] = std::numeric_limits<double>::quiet_NaN();
  r = core.joint_velocity_to_script(c, kNow, out);
  EXPECT_EQ(r.status, CommandStatus::NonFinite);
  EXPECT_EQ(r.element, 3);
  EXPECT_TRUE(out.empty());
}

TEST(BridgeCore, FreedriveRefusesCommands) {
  BridgeCore core;
  core.set_started(true);
  core.set_script_freedrive(true);
  std::string out;
  EXPECT_EQ(core.twist_to_script(twist(0.1), kNow, out).status, CommandStatus::Freedrive);
  core.set_script_freedrive(false);
  EXPECT_TRUE(core.twist_to_script(twist(0.1), kNow, out).ok());
}

TEST(BridgeCore, BadLimitsThrow) {
  BridgeLimits l;
  l.max_linear_speed = 0;
  EXPECT_THROW(BridgeCore{l}, std::invalid_argument);
  l = {};
  l.horizon_s = 0.5;
  l.max_horizon_s = 0.2;
  EXPECT_THROW(BridgeCore{l}, std::invalid_argument);
  l = {};
  l.joint_speed_fraction = 1.5;
  EXPECT_THROW(BridgeCore{l}, std::invalid_argument);
}

}  // namespace

// ---- the register command program, run by the simulated controller in simulated time (no sockets) ----

namespace {

/// Writes one command into the controller's input registers as the bridge's RTDE recipe would.
constexpr int32_t kEpoch = 12345;

void write_registers(pbd::ursim::Inputs& in, int base, RegisterMode mode, int32_t seq, const std::array<double, 6>& v,
                     double a, double t, int32_t epoch = kEpoch) {
  std::vector<rtde::Value> vals(kRegisterInts + kRegisterDoubles);
  fill_register_inputs(vals, mode, epoch, seq, v, a, t);
  for (int k = 0; k < kRegisterInts; ++k) in.input_int_register[static_cast<size_t>(base + k)] = vals[static_cast<size_t>(k)].as_int32();
  for (int k = 0; k < kRegisterDoubles; ++k) {
    in.input_double_register[static_cast<size_t>(base + k)] = vals[static_cast<size_t>(kRegisterInts + k)].as_double();
  }
}

double max_abs(const std::array<double, 6>& v) {
  double m = 0;
  for (double x : v) m = std::max(m, std::abs(x));
  return m;
}

std::string errors(pbd::ursim::SimController& c) {
  std::string e;
  for (const auto& m : c.take_messages()) {
    if (m.kind == pbd::ursim::Message::Kind::RuntimeException) e += m.text + "\n";
  }
  return e;
}

}  // namespace

TEST(RegisterProgram, NamesAndBaseChecks) {
  const auto n = register_inputs(24);
  ASSERT_EQ(n.size(), 10u);
  EXPECT_EQ(n[0], "input_int_register_24");
  EXPECT_EQ(n[1], "input_int_register_25");
  EXPECT_EQ(n[2], "input_double_register_24");
  EXPECT_EQ(n[9], "input_double_register_31");
  for (const auto& name : n) EXPECT_NE(rtde::find_field(name, rtde::Direction::Input), nullptr) << name;
  EXPECT_THROW(register_inputs(41), std::invalid_argument);
  EXPECT_THROW(register_inputs(-1), std::invalid_argument);
  EXPECT_NE(register_program(0, 1, 0).find("read_input_integer_register(1)"), std::string::npos);
  EXPECT_THROW(register_program(24, 0, 0), std::invalid_argument);
  EXPECT_THROW(register_program(24, kMaxRegisterEpoch + 1, 0), std::invalid_argument);
  std::vector<rtde::Value> in(kRegisterInts + kRegisterDoubles);
  fill_register_inputs(in, RegisterMode::SpeedJ, kMaxRegisterEpoch, 7, {1, 2, 3, 4, 5, 6}, 0.5, 0.1);
  EXPECT_EQ(in[0].as_int32(), 4 * kMaxRegisterEpoch + 2);   // fits an INT32
  EXPECT_EQ(in[1].as_int32(), 7);
  EXPECT_EQ(in[7].as_double(), 6.0);
  EXPECT_EQ(in[9].as_double(), 0.1);
}

// For both models: a command applies from the next cycle, holds for its horizon t, then the arm decelerates at
// a to rest (at rest within t + v/a + 2 periods of the command's arrival); a new sequence is a new command;
// registers that held values before the program started are not a command.
TEST(RegisterProgram, AppliesEachCommandForItsHorizonThenStopsByItself) {
  for (pbd::ursim::Model model : {pbd::ursim::Model::UR10, pbd::ursim::Model::UR10e}) {
    SCOPED_TRACE(model == pbd::ursim::Model::UR10 ? "UR10" : "UR10e");
    pbd::ursim::SimController c(model);
    const double dt = c.period();
    const int base = 24;
    // A command left in the registers by an earlier upload (another epoch): never applied.
    write_registers(c.inputs(), base, RegisterMode::SpeedL, 77, {0.1, 0, 0, 0, 0, 0}, 1.0, 0.5, kEpoch - 1);
    c.submit_script(register_program(base, kEpoch, 5), 30003);
    for (int k = 0; k < 20; ++k) c.step(dt);
    ASSERT_EQ(errors(c), "");
    EXPECT_TRUE(c.state().program_running);
    EXPECT_LT(max_abs(c.ground_truth().qd), 1e-12);
    EXPECT_EQ(c.state().output_int_register[base], 0);   // nothing applied
    // The hold package of this upload is not a command either.
    write_registers(c.inputs(), base, RegisterMode::Hold, 5, {}, 0, 0);
    for (int k = 0; k < 5; ++k) c.step(dt);
    EXPECT_EQ(c.state().output_int_register[base], 0);

    const double v = 0.05, a = 0.5, t = 0.05;
    int32_t seq = 6;
    // A different command every cycle (about ±v along y): each applies in the very next step, none waits a cycle.
    int late = 0;
    for (int k = 0; k < 100; ++k) {
      const double vk = v * std::sin(0.1 * k + 0.05);
      write_registers(c.inputs(), base, RegisterMode::SpeedL, seq++, {0, vk, 0, 0, 0, 0}, a, t);
      c.step(dt);
      if (c.ground_truth().commanded[1] != vk) ++late;
    }
    EXPECT_EQ(late, 0);
    // Commands every cycle for 0.5 s: the tool moves at v along x.
    for (int k = 0; k < static_cast<int>(0.5 / dt); ++k) {
      write_registers(c.inputs(), base, RegisterMode::SpeedL, seq++, {v, 0, 0, 0, 0, 0}, a, t);
      c.step(dt);
      if (k > 0) {
        ASSERT_EQ(c.ground_truth().command, "speedl") << k;
        ASSERT_DOUBLE_EQ(c.ground_truth().commanded[0], v) << k;
      }
    }
    EXPECT_EQ(c.state().output_int_register[base], seq - 1);   // the handshake echoes the applied sequence
    const pbd::ursim::GroundTruth moving = c.ground_truth();
    const pbd::ur::Vec6 tw = pbd::ur::multiply(
        pbd::ur::jacobian(pbd::ur::arm(model == pbd::ursim::Model::UR10 ? pbd::ur::Model::UR10 : pbd::ur::Model::UR10e), moving.q),
        moving.qd);
    EXPECT_NEAR(tw[0], v, 1e-3);
    // No more commands: the command holds for t, then zero, at rest within t + v/a (+ 2 periods).
    const double t_last = moving.time;   // the last command was applied in this cycle
    double zero_at = -1, rest_at = -1;
    for (int k = 0; k < static_cast<int>(1.0 / dt); ++k) {
      c.step(dt);
      const pbd::ursim::GroundTruth g = c.ground_truth();
      if (zero_at < 0 && max_abs(g.commanded) == 0) zero_at = g.time;
      if (rest_at < 0 && max_abs(g.qd) < 1e-12) rest_at = g.time;
    }
    ASSERT_GT(zero_at, 0);
    ASSERT_GT(rest_at, 0);
    EXPECT_LE(zero_at - t_last, t + dt + 1e-9);
    EXPECT_GE(zero_at - t_last, t - dt - 1e-9);
    EXPECT_LE(rest_at - t_last, t + v / a + 2 * dt + 1e-9);
    ASSERT_EQ(errors(c), "");
    EXPECT_TRUE(c.state().program_running);   // it holds and waits for the next command

    // A joint velocity command, then the same horizon stop in joint space.
    write_registers(c.inputs(), base, RegisterMode::SpeedJ, seq++, {0.1, 0, 0, 0, 0, 0}, 2.0, 0.1);
    const pbd::ursim::GroundTruth before = c.ground_truth();
    for (int k = 0; k < static_cast<int>(0.08 / dt); ++k) c.step(dt);
    EXPECT_EQ(c.ground_truth().command, "speedj");
    EXPECT_GT(c.ground_truth().q[0], before.q[0]);
    EXPECT_NEAR(c.ground_truth().q[1], before.q[1], 1e-12);
    for (int k = 0; k < static_cast<int>(0.2 / dt); ++k) c.step(dt);
    EXPECT_LT(max_abs(c.ground_truth().qd), 1e-12);
    ASSERT_EQ(errors(c), "");
  }
}

// The bridge writes the hold package and the first command before the uploaded program has started: the
// command applies as soon as it runs.
TEST(RegisterProgram, ACommandWrittenBeforeTheProgramStartsApplies) {
  pbd::ursim::SimController c(pbd::ursim::Model::UR10);
  const int base = 24;
  write_registers(c.inputs(), base, RegisterMode::Hold, 41, {}, 0, 0);
  c.submit_script(register_program(base, kEpoch, 41), 30003);
  write_registers(c.inputs(), base, RegisterMode::SpeedJ, 42, {0.05, 0, 0, 0, 0, 0}, 1.0, 0.1);
  c.step(c.period());
  c.step(c.period());
  ASSERT_EQ(errors(c), "");
  EXPECT_EQ(c.ground_truth().command, "speedj");
  EXPECT_DOUBLE_EQ(c.ground_truth().commanded[0], 0.05);
  EXPECT_EQ(c.state().output_int_register[base], 42);
}
