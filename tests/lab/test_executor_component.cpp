// The ds_policy_executor component over DDS against a kinematic UR10 probe (another process: its own host and
// participant): it comes up idle, moves only after EXECUTOR_START, reaches the target within 1 mm (also one moved mid-run on task/target), stops with a zero
// command when the state stream stops and stays stopped when it resumes, until started again; a restarted executor
// (new host, the model from the latched models/ds) does not move by itself. DDS domain 231. On the system clock:
// max_state_age_s is 0.5 s so that a loaded machine's scheduling gaps in the probe's 125 Hz stream never look like a stop.
#include "../common/host_test_util.hpp"
#include "../common/linear_ds_model.hpp"
#include <pbd/component.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/msg/Execution.h>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>
#include <pbd/ur/kinematics.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <mutex>
#include <thread>

using namespace std::chrono_literals;

namespace {

const pbd::ur::Vec6 kHome{0.3, -1.9, 1.9, -1.57, -1.57, 0.2};

/// A kinematic UR10 on DDS: publishes robot/state at 125 Hz from q (TCP = FK(q)) while `streaming`, integrates the
/// latest twist command (speedl: DLS of the twist, within its horizon); publishes one model on models/ds and sends
/// executor/control on request.
class ArmProbe : public pbd::Component {
public:
  static void declare(pbd::Declare<ArmProbe>& d) {
    d.type("test_arm_probe", "Kinematic UR10 probe of the executor tests")
        .read("cmd", &ArmProbe::cmd_in_, "robot/cmd_twist", pbd::QosSpec::command(), "twist commands")
        .write("state", &ArmProbe::state_out_, "robot/state", pbd::QosSpec::state_stream(), "robot state")
        .write("model", &ArmProbe::model_out_, "models/ds", pbd::QosSpec::latched(), "the model")
        .write("control", &ArmProbe::control_out_, "executor/control", pbd::QosSpec::event(), "start / stop")
        .write("target", &ArmProbe::target_out_, "task/target", pbd::QosSpec::latched(), "moves the attractor")
        .read("status", &ArmProbe::status_in_, "executor/status", pbd::QosSpec::event(), "executor status");
  }
  void on_configure() override {
    cmd_in_.on_sample([this](const pbd::msg::TwistCommand& c, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      const auto& v = c.twist().linear();
      const auto& w = c.twist().angular();
      twist_ = {v.x(), v.y(), v.z(), w.x(), w.y(), w.z()};
      horizon_ = c.horizon_s();
      ++commands_;
      double n = 0;
      for (double x : twist_) n += x * x;
      if (n > 0) ++moving_commands_;
      last_zero_ = n == 0;
    });
    status_in_.on_sample([this](const pbd::msg::ExecutorStatus& s, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      status_ = s;
      ++statuses_;
    });
  }
  void on_activate() override {
    loop_ = ctx().loop(8ms, [this] {
      std::lock_guard<std::mutex> l(mu_);
      if (horizon_ > 0) {   // speedl within its horizon
        const pbd::ur::Vec6 qd = pbd::ur::solve_dls(pbd::ur::jacobian(arm_, q_), twist_).qd;
        for (int i = 0; i < 6; ++i) q_[i] += qd[i] * 0.008;
        horizon_ -= 0.008;
      }
      t_ += 0.008;
      if (!streaming_) return;
      const pbd::ur::Vec6 p = pbd::ur::forward_pose(arm_, q_);
      pbd::msg::RobotState s;
      s.schema_version(pbd::TopicTraits<pbd::msg::RobotState>::schema_version);
      s.robot_id("ur10");
      s.seq(++seq_);
      s.controller_time_s(t_);
      s.stamp_ns(clock().now_ns());
      s.tcp_pose().position().x(p[0]);
      s.tcp_pose().position().y(p[1]);
      s.tcp_pose().position().z(p[2]);
      s.tcp_pose().rotation().x(p[3]);
      s.tcp_pose().rotation().y(p[4]);
      s.tcp_pose().rotation().z(p[5]);
      for (int i = 0; i < 6; ++i) s.q()[i] = q_[i];
      s.safety_mode(1);
      state_out_.write(s);
      ++states_;
    });
  }
  void on_deactivate() override { ctx().cancel(loop_); }

  pbd::ur::Vec3 tcp() {
    std::lock_guard<std::mutex> l(mu_);
    const pbd::ur::Vec6 p = pbd::ur::forward_pose(arm_, q_);
    return {p[0], p[1], p[2]};
  }
  void publish_model(const pbd::ur::Vec3& target) {
    model_out_.write(pbd::lab::to_msg(pbd::test::linear_ds_model("probe", target), "probe", clock().now_ns()));
  }
  void control(pbd::msg::ExecutorCommand c) {
    pbd::msg::ExecutorControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::ExecutorControl>::schema_version);
    m.robot_id("ur10");
    m.command(c);
    control_out_.write(m);
  }
  void move_target(const pbd::ur::Vec3& t) {
    pbd::msg::Target m;
    m.schema_version(pbd::TopicTraits<pbd::msg::Target>::schema_version);
    m.robot_id("ur10");
    m.position({t[0], t[1], t[2]});
    target_out_.write(m);
  }
  void stream(bool on) {
    std::lock_guard<std::mutex> l(mu_);
    streaming_ = on;
  }
  struct Snapshot {
    uint64_t commands = 0, moving_commands = 0, states = 0, statuses = 0;
    bool last_zero = true;
    pbd::msg::ExecutorStatus status;
  };
  Snapshot snap() {
    std::lock_guard<std::mutex> l(mu_);
    return {commands_, moving_commands_, states_, statuses_, last_zero_, status_};
  }
  int executors() const { return control_out_.matched(); }

private:
  pbd::Input<pbd::msg::TwistCommand> cmd_in_;
  pbd::Input<pbd::msg::ExecutorStatus> status_in_;
  pbd::Output<pbd::msg::RobotState> state_out_;
  pbd::Output<pbd::msg::DsModel> model_out_;
  pbd::Output<pbd::msg::ExecutorControl> control_out_;
  pbd::Output<pbd::msg::Target> target_out_;
  const pbd::ur::Arm& arm_ = pbd::ur::arm(pbd::ur::Model::UR10);
  std::mutex mu_;
  pbd::ur::Vec6 q_ = kHome, twist_{};
  double horizon_ = 0, t_ = 10.0;
  bool streaming_ = true, last_zero_ = true;
  uint64_t seq_ = 0, commands_ = 0, moving_commands_ = 0, states_ = 0, statuses_ = 0;
  pbd::msg::ExecutorStatus status_;
  pbd::TimerId loop_ = 0;
};
PBD_REGISTER_COMPONENT(ArmProbe)

using pbd::test::eventually;

pbd::HostOptions options() { return pbd::test::quiet_host_options(); }

pbd::Composition lab() {
  pbd::Composition c;
  c.name = "executor-test";
  c.dds.domain = 231;
  pbd::MachineSpec m;
  m.name = "local";
  m.address = "127.0.0.1";
  c.machines.push_back(m);
  pbd::ProcessSpec robot;
  robot.name = "robot";
  robot.machine = "local";
  pbd::ComponentInstance probe;
  probe.type = "test_arm_probe";
  probe.name = "probe";
  robot.components = {probe};
  pbd::ProcessSpec control;
  control.name = "control";
  control.machine = "local";
  pbd::ComponentInstance ex;
  ex.type = "ds_policy_executor";
  ex.name = "executor";
  ex.params = {{"robot_id", std::string("ur10")}, {"converged_tolerance", 0.001}, {"max_state_age_s", 0.5}};
  control.components = {ex};
  c.processes = {robot, control};
  return c;
}

double dist(const pbd::ur::Vec3& a, const pbd::ur::Vec3& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

}  // namespace

TEST(ExecutorComponent, MovesOnlyWhenStartedStopsOnStaleStateAndARestartStaysIdle) {
  const pbd::Composition c = lab();
  pbd::ProcessHost robot(c, "robot", options());
  ASSERT_TRUE(robot.start().ok);
  auto* probe = dynamic_cast<ArmProbe*>(robot.component("probe"));
  ASSERT_NE(probe, nullptr);
  const pbd::ur::Vec3 p0 = probe->tcp();
  const pbd::ur::Vec3 target{p0[0] + 0.06, p0[1] - 0.03, p0[2] + 0.02};
  probe->publish_model(target);
  auto executor = std::make_unique<pbd::ProcessHost>(c, "control", options());
  ASSERT_TRUE(executor->start().ok);

  // comes up idle with the latched model: statuses, no command
  ASSERT_TRUE(eventually([&] { return probe->snap().statuses >= 3 && probe->snap().status.model_name() == "probe"; }));
  EXPECT_EQ(probe->snap().status.state(), pbd::msg::EXECUTOR_IDLE);
  EXPECT_EQ(probe->snap().moving_commands, 0u);
  EXPECT_EQ(probe->snap().status.commands(), 0u);

  // explicit start: check, run, converge within 1 mm
  ASSERT_TRUE(eventually([&] { return probe->executors() > 0; }));
  probe->control(pbd::msg::EXECUTOR_START);
  ASSERT_TRUE(eventually([&] { return probe->snap().status.state() == pbd::msg::EXECUTOR_CONVERGED; }))
      << probe->snap().status.reason();
  EXPECT_LE(dist(probe->tcp(), target), 0.0011);
  EXPECT_GT(probe->snap().moving_commands, 10u);

  // moving again (a new start from a displaced target is not needed: stop, start again), then the state stops
  probe->control(pbd::msg::EXECUTOR_STOP);
  ASSERT_TRUE(eventually([&] { return probe->snap().status.state() == pbd::msg::EXECUTOR_IDLE; }));
  probe->publish_model({p0[0], p0[1], p0[2]});   // a new model: back to the first position
  ASSERT_TRUE(eventually([&] {
    const auto s = probe->snap().status;
    return s.target().size() == 3 && std::abs(s.target()[0] - p0[0]) < 1e-9;
  }));
  probe->control(pbd::msg::EXECUTOR_START);
  ASSERT_TRUE(eventually([&] { return probe->snap().status.state() == pbd::msg::EXECUTOR_RUNNING; }));
  ASSERT_TRUE(eventually([&] { return dist(probe->tcp(), p0) < 0.05; }));
  probe->stream(false);   // the state stream stops mid-run
  ASSERT_TRUE(eventually([&] { return probe->snap().status.state() == pbd::msg::EXECUTOR_STALE_INPUT; }))
      << "state " << probe->snap().status.state() << ": " << probe->snap().status.reason();
  ASSERT_TRUE(eventually([&] { return probe->snap().last_zero; }));   // the last command is the zero command
  const uint64_t moving = probe->snap().moving_commands;
  const uint64_t states = probe->snap().states;
  probe->stream(true);    // it resumes: the executor stays stopped
  ASSERT_TRUE(eventually([&] { return probe->snap().states > states + 60; }));
  EXPECT_EQ(probe->snap().moving_commands, moving);
  EXPECT_NE(probe->snap().status.state(), pbd::msg::EXECUTOR_RUNNING);
  const pbd::ur::Vec3 held = probe->tcp();

  // a restarted executor (a new process) gets the latched model and does not move by itself
  executor->shutdown();
  executor.reset();
  const uint64_t statuses = probe->snap().statuses;
  executor = std::make_unique<pbd::ProcessHost>(c, "control", options());
  ASSERT_TRUE(executor->start().ok);
  ASSERT_TRUE(eventually([&] { return probe->snap().statuses >= statuses + 5 && probe->snap().status.model_name() == "probe"; }));
  EXPECT_EQ(probe->snap().status.state(), pbd::msg::EXECUTOR_IDLE);
  EXPECT_EQ(probe->snap().moving_commands, moving);
  EXPECT_LT(dist(probe->tcp(), held), 1e-6);
  // started, and the target moved mid-run (task/target): it converges to the moved target
  ASSERT_TRUE(eventually([&] { return probe->executors() > 0; }));
  probe->control(pbd::msg::EXECUTOR_START);
  ASSERT_TRUE(eventually([&] { return probe->snap().status.state() == pbd::msg::EXECUTOR_RUNNING; }));
  const pbd::ur::Vec3 moved{p0[0] + 0.02, p0[1] + 0.03, p0[2] - 0.02};
  probe->move_target(moved);
  ASSERT_TRUE(eventually([&] { return probe->snap().status.state() == pbd::msg::EXECUTOR_CONVERGED; }))
      << probe->snap().status.reason();
  EXPECT_LE(dist(probe->tcp(), moved), 0.0011);
  executor->shutdown();
  robot.shutdown();
}
