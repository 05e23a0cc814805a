// Same composition, same received data: the example source → sink composition with a fixed seed and
// count, deployed (a) in one process, (b) in two processes, (c) on two "machines" (network namespaces
// joined by a veth pair: multicast, unicast-only, discovery server), (d) with the source replaced by a
// plugin built outside the main tree. In every case example_sink's report must be identical and clean:
// every expected seq received once with the content (seed, seq) defines, nothing bad/missing/extra, and
// the same order-independent content digest, which is the digest of the deterministic formula and the
// one the source side logged. Each run leases its own DDS domain and topic (DomainLease, TOPIC).
#include "composition_run.hpp"

#include <gtest/gtest.h>

#include <memory>
#include <optional>

using namespace pbd::itest;

namespace {

constexpr auto kCompleteTimeout = 30000ms;   // discovery + 400 samples at 200 Hz, generous on a loaded VM
constexpr auto kStopGrace = 10000ms;

class SameData : public ::testing::Test {
protected:
  void SetUp() override {
    shm_clean();
    dir_ = std::make_unique<TempDir>("pbd-itest-same");
  }
  void TearDown() override { dir_.reset(); }

  /// Waits for the complete report, stops every launcher (SIGINT, bounded), then checks the final report
  /// (written again at shutdown) and the launchers' exit codes.
  void expect_same_data(std::vector<Child*> launchers, const std::string& report) {
    const SinkReport live = wait_complete(report, kCompleteTimeout);
    std::string logs;
    for (Child* c : launchers) logs += "---- " + c->log_file() + "\n" + tail(c->log(), 60);
    EXPECT_TRUE(live.loaded && live.complete) << "sink report not complete within the deadline: "
                                              << (live.loaded ? live.text : live.error) << "\n" << logs;
    for (Child* c : launchers) {
      const auto code = c->stop(kStopGrace);
      EXPECT_EQ(code, std::optional<int>(0)) << "pbd launch did not exit cleanly after SIGINT\n" << tail(c->log(), 60);
    }
    const SinkReport final_report = load_report(report);
    ASSERT_TRUE(final_report.loaded) << final_report.error;
    EXPECT_EQ(final_report.data_signature(), expected_signature(params_)) << final_report.text << "\n" << logs;
    EXPECT_EQ(final_report.received, params_.count) << final_report.text;
    EXPECT_EQ(final_report.bad, 0) << "first bad: " << final_report.first_bad;
    // The source side's digest of what it wrote (example_source / the plugin log it when done).
    std::string source_digest;
    for (Child* c : launchers) {
      if (source_digest.empty()) source_digest = logged_source_digest(c->log());
    }
    ASSERT_FALSE(source_digest.empty()) << "no source digest in the launcher logs\n" << logs;
    EXPECT_EQ(final_report.digest, source_digest) << final_report.text;
  }

  DomainLease domain_;
  SameDataParams params_;
  std::unique_ptr<TempDir> dir_;
};

TEST_F(SameData, OneProcess) {
  const std::string report = *dir_ / "report.yaml";
  const std::string file = make_composition(*dir_, "one_process.yaml.in", "one_process.yaml",
                                            same_data_vars(domain_.id(), params_, report));
  Child launcher = launch(file, "", *dir_ / "launch.log");
  expect_same_data({&launcher}, report);
}

TEST_F(SameData, SeparateProcesses) {
  const std::string report = *dir_ / "report.yaml";
  auto vars = same_data_vars(domain_.id(), params_, report);
  vars["SOURCE_TYPE"] = "example_source";
  vars["PLUGINS"] = "";
  const std::string file = make_composition(*dir_, "two_processes.yaml.in", "two_processes.yaml", vars);
  Child launcher = launch(file, "", *dir_ / "launch.log");
  // Two container processes really run (the composition is not collapsed into one).
  EXPECT_TRUE(poll_until(10000ms, [&] {
    return !find_descendants(launcher.pid(), {"container", "producer"}).empty() &&
           !find_descendants(launcher.pid(), {"container", "consumer"}).empty();
  })) << tail(launcher.log());
  expect_same_data({&launcher}, report);
}

// (d) The source is a plugin configured and built now, outside the main tree, with find_package(pbdds).
TEST_F(SameData, PluginSourceBuiltOutOfTree) {
  const std::string build = *dir_ / "plugin-build";
  const std::string cfg_log = *dir_ / "plugin-configure.log";
  const std::string build_log = *dir_ / "plugin-build.log";
  std::vector<std::string> configure = {cmake_program(), "-S", source_dir() + "/plugin_project", "-B", build,
                                        "-Dpbdds_DIR=" + build_dir(), "-DCMAKE_BUILD_TYPE=" PBD_ITEST_BUILD_TYPE,
                                        "-DCMAKE_CXX_COMPILER=" PBD_ITEST_CXX};
  if (run({"sh", "-c", "command -v ninja"}, 2000ms) == 0) {
    configure.push_back("-G");
    configure.push_back("Ninja");
  }
  ASSERT_EQ(run(configure, 120000ms, cfg_log), 0) << "configuring the plugin project failed:\n" << tail(read_file(cfg_log));
  ASSERT_EQ(run({cmake_program(), "--build", build, "-j", "2"}, 180000ms, build_log), 0)
      << "building the plugin failed:\n" << tail(read_file(build_log));
  const std::string plugin = build + "/libitest_plugin_source.so";
  ASSERT_TRUE(file_exists(plugin)) << plugin << "\n" << tail(read_file(build_log));

  const std::string report = *dir_ / "report.yaml";
  auto vars = same_data_vars(domain_.id(), params_, report);
  vars["SOURCE_TYPE"] = "itest_plugin_source";
  vars["PLUGINS"] = "plugins: [ \"" + plugin + "\" ]";
  const std::string file = make_composition(*dir_, "two_processes.yaml.in", "plugin.yaml", vars);
  Child launcher = launch(file, "", *dir_ / "launch.log");
  expect_same_data({&launcher}, report);
  EXPECT_NE(launcher.log().find("plugin source sent all"), std::string::npos)
      << "the samples did not come from the plugin:\n" << tail(launcher.log());
}

// (c) Two machines: network namespaces joined by a veth pair; each runs `ip netns exec NS pbd launch
// FILE --machine NAME`. Root only.
class NetnsSameData : public SameData {
protected:
  void SetUp() override {
    const std::string why = NetnsPair::unavailable_reason();
    if (!why.empty()) GTEST_SKIP() << why;
    SameData::SetUp();
  }

  void run_two_machines(const std::string& discovery, std::optional<bool> multicast_link = std::nullopt) {
    // 10.201.<S>.1 and .2, inside namespaces made here. Unicast mode gets a link without multicast, so
    // that nothing but unicast discovery can make it work; server mode runs on both kinds of link.
    const int domain = domain_.id();
    NetnsPair net(domain - DomainLease::kFirst + 10, multicast_link.value_or(discovery != "unicast"));
    ASSERT_TRUE(net.ok()) << net.error();
    const std::string report = *dir_ / "report.yaml";
    auto vars = same_data_vars(domain, params_, report);
    vars["DISCOVERY"] = discovery;
    vars["SERVER"] = discovery == "server" ? ", server: { machine: alpha, port: 11911 }" : "";
    vars["ADDR_A"] = net.addr_a();
    vars["ADDR_B"] = net.addr_b();
    const std::string file = make_composition(*dir_, "two_machines.yaml.in", "two_machines.yaml", vars);
    // alpha first: in server mode its launcher also starts the discovery server.
    Child alpha = launch(file, "alpha", *dir_ / "alpha.log", net.ns_a());
    Child beta = launch(file, "beta", *dir_ / "beta.log", net.ns_b());
    expect_same_data({&beta, &alpha}, report);
    if (discovery == "server") {
      EXPECT_NE(alpha.log().find("discovery"), std::string::npos) << tail(alpha.log());
    }
  }
};

TEST_F(NetnsSameData, TwoMachinesMulticastDiscovery) { run_two_machines("multicast"); }
TEST_F(NetnsSameData, TwoMachinesUnicastOnly) { run_two_machines("unicast"); }
TEST_F(NetnsSameData, TwoMachinesDiscoveryServer) { run_two_machines("server"); }
// Server mode over a link WITHOUT multicast: the clients announce only unicast locators on their
// machine's address (make_participant_qos pins them, as in unicast mode).
TEST_F(NetnsSameData, TwoMachinesDiscoveryServerWithoutMulticastLink) { run_two_machines("server", false); }

}  // namespace
