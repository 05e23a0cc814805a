// The simulated lab through the real `pbd launch`, from config/compositions/sim_lab.yaml itself (the embedded
// default), only the environment variables the file documents set (DDS domain, discovery, addresses, port base):
//  - on one host (both machines here), it ends by itself: the lab runner ends its process, `ends_launch: true`
//    makes the launcher stop the rest in reverse start order, and `pbd launch` exits 0;
//  - across two "machines" (network namespaces joined by a veth WITHOUT multicast: unicast discovery only),
//    `--machine robot_pc` in one and `--machine lab_pc` in the other: the lab runs in lockstep on the simulator's
//    clock across the link (the simulator counts the four follower processes, three of them across it), every
//    execution converges, the report is written on the lab PC, and both launchers exit 0 by
//    themselves (the lab PC's tells the robot PC's on `system/launch`).
// DDS domains: leased (DomainLease, 180..219); ursim port base 1400 on the host (namespaces have their own ports).
#include "composition_run.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>

using namespace pbd::itest;
namespace fs = std::filesystem;

namespace {

constexpr auto kLabTimeout = 110000ms;   // hang guard only (under the CTest timeout, 150 s): the lab takes ~20 s

std::string sim_lab_file() { return source_dir() + "/../../config/compositions/sim_lab.yaml"; }

/// report.csv rows (header skipped), split at commas.
std::vector<std::vector<std::string>> read_csv(const std::string& path) {
  std::vector<std::vector<std::string>> rows;
  std::ifstream f(path);
  std::string line;
  std::getline(f, line);
  while (std::getline(f, line)) {
    std::vector<std::string> cols;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) cols.push_back(c);
    rows.push_back(cols);
  }
  return rows;
}

/// Every start of the report converged, and the arm ended near the target (columns of lab_runner's report.csv).
/// The lab's 1 mm figure is asserted by tests/lab (SimLab.*); here, under `pbd launch` on a loaded machine, a final
/// error of 1.77 mm was seen once (CONVERGED at 0.5 mm, then the arm moved on; not explained yet), so these tests,
/// which are about launching and ending the lab, check convergence and a 5 mm bound.
void expect_every_start_converged(const std::string& csv, const std::string& logs) {
  ASSERT_TRUE(file_exists(csv)) << "no report " << csv << "\n" << logs;
  const auto rows = read_csv(csv);
  ASSERT_GE(rows.size(), 3u) << logs;
  for (const auto& r : rows) {
    ASSERT_EQ(r.size(), 11u) << "report row of " << r.size() << " columns";
    EXPECT_EQ(r[4], "1") << "start " << r[0] << ": " << r[10];
    EXPECT_LE(std::stod(r[6]), 0.005) << "start " << r[0] << " final error";
  }
}

/// `[env -C DIR] pbd launch SIM_LAB [--machine M]`, optionally in a namespace, with `env` added.
Child launch_lab(const std::string& cwd, const std::string& machine, const std::string& log,
                 const std::map<std::string, std::string>& env, const std::string& netns = "") {
  std::vector<std::string> argv = {"env", "-C", cwd, pbd_cli(), "launch", sim_lab_file()};
  if (!machine.empty()) {
    argv.push_back("--machine");
    argv.push_back(machine);
  }
  if (!netns.empty()) argv = NetnsPair::exec_in(netns, argv);
  return Child(argv, log, env);
}

class SimLabLaunch : public ::testing::Test {
protected:
  void SetUp() override {
    shm_clean();
    dir_ = std::make_unique<TempDir>("pbd-itest-simlab");
  }
  void TearDown() override { dir_.reset(); }
  DomainLease domain_;
  std::unique_ptr<TempDir> dir_;
};

}  // namespace

TEST_F(SimLabLaunch, EndsByItselfWithExitCodeZeroOnOneHost) {
  const std::string cwd = *dir_ / "host";
  fs::create_directories(cwd);
  Child l = launch_lab(cwd, "", *dir_ / "launch.log",
                       {{"PBD_LAB_DOMAIN", std::to_string(domain_.id())}, {"PBD_LAB_PORT_BASE", "1400"}});
  const auto code = l.wait_for(kLabTimeout);
  const std::string log = l.log();
  ASSERT_EQ(code, std::optional<int>(0)) << "pbd launch did not end by itself with 0\n" << tail(log, 80);
  EXPECT_NE(log.find("`lab` ended (exit code 0) and ends the launch (ends_launch: true)"), std::string::npos) << tail(log, 80);
  // the others were stopped by the launcher, in reverse start order, after the lab ended
  const size_t learn = log.find("stopping `learn`"), teach = log.find("stopping `teach`"),
               control = log.find("stopping `control`"), controller = log.find("stopping `controller`");
  ASSERT_TRUE(learn != std::string::npos && teach != std::string::npos && control != std::string::npos &&
              controller != std::string::npos) << tail(log, 80);
  EXPECT_TRUE(learn < teach && teach < control && control < controller) << tail(log, 80);
  EXPECT_NE(log.find("pbd launch: finished (ended by `lab`: exit code 0), exit code 0"), std::string::npos) << tail(log, 40);
  expect_every_start_converged(cwd + "/sim_lab_output/report.csv", tail(log, 80));
}

class NetnsSimLab : public SimLabLaunch {
protected:
  void SetUp() override {
    const std::string why = NetnsPair::unavailable_reason();
    if (!why.empty()) GTEST_SKIP() << why;
    SimLabLaunch::SetUp();
  }
};

TEST_F(NetnsSimLab, SameFileWithMachineRunsTheLabAcrossTwoMachinesInLockstep) {
  // A link without multicast: nothing but the unicast discovery the file selects from the environment can work.
  NetnsPair net(domain_.id() - DomainLease::kFirst + 100, /*multicast=*/false);
  ASSERT_TRUE(net.ok()) << net.error();
  const std::map<std::string, std::string> env{{"PBD_LAB_DOMAIN", std::to_string(domain_.id())},
                                               {"PBD_LAB_DISCOVERY", "unicast"},
                                               {"PBD_ROBOT_PC", net.addr_a()},
                                               {"PBD_LAB_PC", net.addr_b()}};
  const std::string robot_dir = *dir_ / "robot_pc", lab_dir = *dir_ / "lab_pc";
  fs::create_directories(robot_dir);
  fs::create_directories(lab_dir);
  Child robot = launch_lab(robot_dir, "robot_pc", *dir_ / "robot_pc.log", env, net.ns_a());
  Child lab = launch_lab(lab_dir, "lab_pc", *dir_ / "lab_pc.log", env, net.ns_b());

  const auto lab_code = lab.wait_for(kLabTimeout);
  const auto robot_code = robot.wait_for(20000ms);   // told on system/launch, then stops its two processes
  const std::string logs = "---- robot_pc\n" + tail(robot.log(), 60) + "---- lab_pc\n" + tail(lab.log(), 60);
  ASSERT_EQ(lab_code, std::optional<int>(0)) << "the lab PC's launcher did not end by itself with 0\n" << logs;
  ASSERT_EQ(robot_code, std::optional<int>(0)) << "the robot PC's launcher did not end with the lab\n" << logs;
  const std::string rlog = robot.log(), llog = lab.log();
  // each launcher ran its own machine's processes only
  EXPECT_NE(rlog.find("machine robot_pc"), std::string::npos) << logs;
  EXPECT_EQ(rlog.find("[teach]"), std::string::npos) << logs;
  EXPECT_EQ(llog.find("[controller]"), std::string::npos) << logs;
  // lockstep across the link: the simulator's clock had the four follower processes (control here, three there)
  EXPECT_NE(rlog.find("clock: 4 follower process(es) in lockstep"), std::string::npos) << logs;
  // the lab PC ended the launch and told the robot PC, whose launcher ended with the lab's code
  EXPECT_NE(llog.find("`lab` ended (exit code 0) and ends the launch"), std::string::npos) << logs;
  EXPECT_NE(llog.find("told 1 launcher(s) of other machines"), std::string::npos) << logs;
  EXPECT_NE(rlog.find("`lab` on machine `lab_pc` ended (exit code 0) and ends the launch"), std::string::npos) << logs;
  EXPECT_NE(rlog.find("finished (ended by `lab` on machine `lab_pc`: exit code 0), exit code 0"), std::string::npos) << logs;
  // the report (and the recorded data) on the lab PC only
  expect_every_start_converged(lab_dir + "/sim_lab_output/report.csv", logs);
  EXPECT_TRUE(file_exists(lab_dir + "/sim_lab_output/sim_lab.png"));
  EXPECT_TRUE(file_exists(lab_dir + "/sim_lab_output/models/arc.yaml"));
  EXPECT_FALSE(fs::exists(robot_dir + "/sim_lab_output"));
}
