// `pbd robot` against the ur10_bridge and the simulated controller over TCP: the CLI (the built `pbd`
// binary, run as a child process) reads robot/state once and writes robot/control; the effects are read
// from the bridge's counters and the simulator's ground truth. DDS domains 55..56.
#include "../../common/host_test_util.hpp"
#include "sim_thread.hpp"

#include <pbd/runtime.hpp>
#include <pbd/ur10/ur10_bridge.hpp>

#include <gtest/gtest.h>

#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <functional>
#include <string>
#include <thread>

namespace {

using namespace std::chrono_literals;
using pbd::ur10::test::SimThread;

struct CliRun {
  int code = -1;
  std::string out;   // stdout and stderr
};

/// Runs `pbd ARGS` and waits for it.
CliRun pbd_cli(const std::string& args) {
  CliRun r;
  const std::string cmd = std::string(PBD_CLI) + " " + args + " 2>&1";
  FILE* f = popen(cmd.c_str(), "r");
  if (!f) return r;
  char buf[4096];
  size_t n = 0;
  while ((n = fread(buf, 1, sizeof buf, f)) > 0) r.out.append(buf, n);
  const int st = pclose(f);
  r.code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

using pbd::test::eventually;

pbd::Composition composition(int domain, const pbd::ursim::Ports& ports) {
  pbd::Composition c = pbd::test::local_composition("ur10-cli-test", domain);
  pbd::test::add_process(c, "robot",
                         {pbd::test::component("ur10_bridge", "bridge",
                                               {{"rtde_port", int64_t{ports.rtde}},
                                                {"script_port", int64_t{ports.realtime}},
                                                {"dashboard_port", int64_t{ports.dashboard}},
                                                {"connect_timeout_s", 0.5}})});
  return c;
}

pbd::HostOptions options() { return pbd::test::quiet_host_options(); }

TEST(RobotCli, HelpAndUsageErrorsNeedNoRobot) {
  CliRun h = pbd_cli("robot --help");
  EXPECT_EQ(h.code, 0) << h.out;
  EXPECT_NE(h.out.find("pbd robot freedrive on|off"), std::string::npos) << h.out;
  EXPECT_NE(h.out.find("--robot-id"), std::string::npos) << h.out;
  EXPECT_EQ(pbd_cli("help robot").code, 0);
  CliRun bad = pbd_cli("robot speed 1.5 --domain 55");
  EXPECT_EQ(bad.code, 2) << bad.out;
  EXPECT_NE(bad.out.find("speed: F in [0, 1]"), std::string::npos) << bad.out;
  EXPECT_EQ(pbd_cli("robot move-joints 1 2 3 --domain 55").code, 2);
  EXPECT_EQ(pbd_cli("robot freedrive maybe --domain 55").code, 2);
  EXPECT_EQ(pbd_cli("robot dance --domain 55").code, 2);
  EXPECT_EQ(pbd_cli("robot").code, 2);
  // No bridge on the domain: a clear failure after --wait.
  CliRun none = pbd_cli("robot status --domain 55 --wait 0.3");
  EXPECT_EQ(none.code, 1) << none.out;
  EXPECT_NE(none.out.find("no robot/state sample of robot `ur10`"), std::string::npos) << none.out;
}

TEST(RobotCli, StatusAndEveryCommandThroughTheBridge) {
  pbd::ursim::SimOptions so;
  so.power_on_delay = 0.05;
  so.brake_release_delay = 0.05;
  so.protective_stop_unlock_delay = 0.05;
  SimThread sim(-1, so);
  pbd::ProcessHost host(composition(56, sim.ports()), "robot", options());
  ASSERT_TRUE(host.start().ok);
  auto* bridge = dynamic_cast<pbd::ur10::Ur10Bridge*>(host.component("bridge"));
  ASSERT_NE(bridge, nullptr);
  const std::string d = " --domain 56";

  CliRun st = pbd_cli("robot status" + d);
  ASSERT_EQ(st.code, 0) << st.out;
  EXPECT_NE(st.out.find("robot ur10"), std::string::npos) << st.out;
  EXPECT_NE(st.out.find("RUNNING (7)"), std::string::npos) << st.out;
  EXPECT_NE(st.out.find("NORMAL (1)"), std::string::npos) << st.out;
  EXPECT_NE(st.out.find("-90.00"), std::string::npos) << st.out;   // q at home, degrees
  EXPECT_EQ(pbd_cli("robot status --robot-id other --wait 0.5" + d).code, 1);

  ASSERT_EQ(pbd_cli("robot start" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return bridge->stats().started; }));
  std::array<double, 6> q{};
  for (size_t j = 0; j < 6; ++j) q[j] = sim.truth().q[j];
  CliRun mv = pbd_cli("robot move-joints --deg 5 -90 90 -90 -90 0" + d);
  ASSERT_EQ(mv.code, 0) << mv.out;
  ASSERT_TRUE(eventually([&] { return std::abs(sim.truth().q[0] - 5 * M_PI / 180) < 1e-4 && sim.truth().qd[0] == 0; }));
  EXPECT_NEAR(sim.truth().q[1], q[1], 1e-9);
  ASSERT_EQ(pbd_cli("robot speed 0.4" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return std::abs(sim.state().target_speed_fraction - 0.4) < 1e-12; }));
  ASSERT_EQ(pbd_cli("robot stop" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return !bridge->stats().started; }));
  ASSERT_EQ(pbd_cli("robot freedrive on" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return sim.freedrive(); }));
  CliRun fd = pbd_cli("robot status" + d);
  EXPECT_NE(fd.out.find("freedrive        on"), std::string::npos) << fd.out;
  ASSERT_EQ(pbd_cli("robot freedrive off" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return !sim.freedrive(); }));
  ASSERT_EQ(pbd_cli("robot tcp 0 0 0.12 0 0 0" + d).code, 0);
  ASSERT_EQ(pbd_cli("robot payload 1.5 0 0 0.04" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return sim.state().payload == 1.5 && sim.state().tcp_offset[2] == 0.12; }));
  ASSERT_EQ(pbd_cli("robot power off" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return sim.state().robot_mode == 3; }));
  ASSERT_EQ(pbd_cli("robot power on" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return sim.state().robot_mode == 5; }));
  ASSERT_EQ(pbd_cli("robot brake-release" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return sim.state().robot_mode == 7; }));
  // A protective stop raised elsewhere, unlocked from the CLI.
  {
    pbd::ur10::net::ConnectResult c = pbd::ur10::net::connect_tcp("127.0.0.1", sim.ports().secondary, 2.0);
    ASSERT_TRUE(c.ok());
    const std::string line = "protective_stop()\n";
    ASSERT_TRUE(pbd::ur10::net::send_all(c.socket, line.data(), line.size(), 2.0));
  }
  ASSERT_TRUE(eventually([&] { return sim.truth().protective_stop; }));
  const double t_stop = sim.truth().time;
  ASSERT_TRUE(eventually([&] { return sim.truth().time > t_stop + 0.1; }));   // past the controller's unlock delay
  CliRun ps = pbd_cli("robot status" + d);
  EXPECT_NE(ps.out.find("PROTECTIVE_STOP (3)"), std::string::npos) << ps.out;
  ASSERT_EQ(pbd_cli("robot unlock" + d).code, 0);
  ASSERT_TRUE(eventually([&] { return !sim.truth().protective_stop; }));
  EXPECT_EQ(bridge->stats().controls_refused, 0u);
  host.shutdown();
}

}  // namespace
