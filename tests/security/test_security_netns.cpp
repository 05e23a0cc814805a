// DDS-Security over two network namespaces (issue 14): the example source → sink composition with
// `security:` on, its keystore made by `pbd keys init / request --machine / sign / check`, launched by
// `pbd launch --machine` in each namespace: every sample arrives encrypted across the veth; in the sink's
// namespace `pbd echo` without an identity sees nothing and says why, with the `operator` identity it
// reads the stream. Domain 165, subnet 10.201.165.0/24. Root only (skips otherwise); holds the `netns` lock.
#include "composition_run.hpp"
#include "harness.hpp"

#include <gtest/gtest.h>

#include <sys/stat.h>

#include <cstdio>

using namespace pbd::itest;
using namespace std::chrono_literals;

namespace {

constexpr int kDomain = 165;

std::string composition(const NetnsPair& net, const std::string& report) {
  return "name: sec_two_machines\n"
         "dds: { domain: " + std::to_string(kDomain) + ", discovery: multicast, lease_announcement_s: 0.5 }\n"
         "security:\n"
         "  keystore: keys\n"
         "  protect: { \"itest/*\": encrypt }\n"
         "  identities: { operator: { machine: beta, reads: [\"itest/*\"] } }\n"
         "machines:\n"
         "  alpha: { address: " + net.addr_a() + " }\n"
         "  beta: { address: " + net.addr_b() + " }\n"
         "processes:\n"
         "  - name: producer\n"
         "    machine: alpha\n"
         "    restart: never\n"
         "    components:\n"
         "      - { type: example_source, name: source, remap: { out: itest/sec/samples }, params: { count: 400, seed: 4242,"
         " rate_hz: 100, payload_bytes: 256, wait_for_readers: 1 } }\n"
         "  - name: consumer\n"
         "    machine: beta\n"
         "    restart: never\n"
         "    components:\n"
         "      - { type: example_sink, name: sink, remap: { in: itest/sec/samples }, params: { expected_count: 400, seed: 4242,"
         " expected_source: source, report: \"" + report + "\" } }\n";
}

TEST(NetnsSecurity, TheSecureCompositionRunsAcrossTwoMachinesAndOnlyAnIdentityReadsIt) {
  const std::string why = NetnsPair::unavailable_reason();
  if (!why.empty()) GTEST_SKIP() << why;
  shm_clean();
  TempDir dir("pbd-sec-netns");
  NetnsPair net(165);
  ASSERT_TRUE(net.ok()) << net.error();
  const std::string file = dir / "lab.yaml";
  const std::string report = dir / "report.yaml";
  write_file(file, composition(net, report));
  const std::string pbd = pbd_cli();
  // The keystore steps (the CA and both machines share the folder here; the test checks the layout below).
  for (const auto& step : std::vector<std::vector<std::string>>{{pbd, "keys", "init", file},
                                                                {pbd, "keys", "request", file, "--machine", "alpha"},
                                                                {pbd, "keys", "request", file, "--machine", "beta"},
                                                                {pbd, "keys", "sign", file},
                                                                {pbd, "keys", "check", file}}) {
    const std::string log = dir / ("keys-" + step[2] + ".log");
    ASSERT_EQ(run(step, 60000ms, log), 0) << step[2] << ":\n" << read_file(log);
  }
  const std::string keys = dir / "keys";
  EXPECT_TRUE(file_exists(keys + "/identities/producer/cert.pem"));
  EXPECT_TRUE(file_exists(keys + "/identities/launcher.beta/permissions.p7s"));
  // A world-readable keystore is refused, naming the folder.
  ::chmod(keys.c_str(), 0755);
  const std::string bad_log = dir / "keys-check-bad.log";
  EXPECT_EQ(run({pbd, "keys", "check", file}, 30000ms, bad_log), 1);
  EXPECT_NE(read_file(bad_log).find(keys + ": the keystore is readable by every user"), std::string::npos) << read_file(bad_log);
  ::chmod(keys.c_str(), 0700);

  // A missing certificate: `pbd launch` starts nothing and names the file.
  const std::string cert = keys + "/identities/producer/cert.pem";
  ASSERT_EQ(::rename(cert.c_str(), (cert + ".away").c_str()), 0);
  const std::string refused_log = dir / "launch-refused.log";
  EXPECT_EQ(run({pbd, "launch", file, "--machine", "alpha"}, 30000ms, refused_log), 1);
  EXPECT_NE(read_file(refused_log).find(cert + ": missing"), std::string::npos) << read_file(refused_log);
  ASSERT_EQ(::rename((cert + ".away").c_str(), cert.c_str()), 0);

  Child alpha = launch(file, "alpha", dir / "alpha.log", net.ns_a());
  Child beta = launch(file, "beta", dir / "beta.log", net.ns_b());
  // On the sink's machine, while the stream runs: no identity → nothing, and the reason; operator → samples.
  const std::string none_log = dir / "echo-none.log";
  const int none = run(NetnsPair::exec_in(net.ns_b(), {pbd, "echo", "itest/sec/samples", "--composition", file,
                                                       "--machine", "beta", "--count", "1", "--wait", "3"}),
                       20000ms, none_log);
  EXPECT_EQ(none, 1) << read_file(none_log);
  EXPECT_NE(read_file(none_log).find("has DDS-Security on"), std::string::npos) << read_file(none_log);
  EXPECT_EQ(read_file(none_log).find("seq"), std::string::npos) << read_file(none_log);
  const std::string op_log = dir / "echo-operator.log";
  const int op = run(NetnsPair::exec_in(net.ns_b(), {pbd, "echo", "itest/sec/samples", "--composition", file,
                                                     "--machine", "beta", "--identity", "operator", "--count", "1",
                                                     "--wait", "10"}),
                     20000ms, op_log);
  EXPECT_EQ(op, 0) << read_file(op_log);
  EXPECT_NE(read_file(op_log).find("seq"), std::string::npos) << read_file(op_log);

  const SinkReport live = wait_complete(report, 40000ms);
  EXPECT_TRUE(live.loaded && live.complete) << (live.loaded ? live.text : live.error) << "\n"
                                            << tail(alpha.log()) << "\n" << tail(beta.log());
  EXPECT_EQ(beta.stop(10000ms), std::optional<int>(0)) << tail(beta.log());
  EXPECT_EQ(alpha.stop(10000ms), std::optional<int>(0)) << tail(alpha.log());
  const SinkReport final_report = load_report(report);
  ASSERT_TRUE(final_report.loaded) << final_report.error;
  EXPECT_EQ(final_report.received, 400) << final_report.text;
  EXPECT_EQ(final_report.bad, 0) << final_report.text;
}

}  // namespace
