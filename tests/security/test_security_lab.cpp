// The simulated lab (config/compositions/sim_lab.yaml itself, with a `security:` section added) through
// `pbd launch` with DDS-Security on, while two intruders flood robot/cmd_twist with an upward twist: one
// without security, one with the bridge's own identity name but certificates of another CA. The lab ends by
// itself with 0 (taught, learned, every start converged) and the bridge sent exactly the executor's commands
// (sent + refused = the executor's count): no intruder command reached it. Domain 169, ursim port base 2100;
// holds the CTest lock `sim_lab`.
#include "composition_run.hpp"
#include "harness.hpp"

#include <pbd/composition_loader.hpp>
#include <pbd/runtime.hpp>
#include <pbd/security.hpp>

#include "pbd/msg/RobotPubSubTypes.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/domain/qos/DomainParticipantQos.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include <gtest/gtest.h>

#include <cstdlib>

#include <atomic>
#include <regex>
#include <thread>

using namespace pbd::itest;
using namespace std::chrono_literals;
namespace fdds = eprosima::fastdds::dds;

namespace {

std::string secure_sim_lab(const std::string& keystore) {
  std::string text = read_file(std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab.yaml");
  const size_t at = text.find("\nmachines:\n");
  if (at == std::string::npos) return "";
  text.insert(at + 1, "security:\n  keystore: " + keystore +
                          "\n  protect: { \"robot/cmd_*\": encrypt, \"robot/*\": sign }\n  default: sign\n"
                          "  grants: { controller: { writes: [system/clock] } }\n");
  return text;
}

/// pbd keys init, request for both machines, sign.
void make_keys(const std::string& file, const std::string& dir) {
  for (const auto& step : std::vector<std::vector<std::string>>{{pbd_cli(), "keys", "init", file},
                                                                {pbd_cli(), "keys", "request", file, "--machine", "robot_pc"},
                                                                {pbd_cli(), "keys", "request", file, "--machine", "lab_pc"},
                                                                {pbd_cli(), "keys", "sign", file}}) {
    const std::string log = dir + "/keys-" + step[2] + "-" + (step.size() > 4 ? step[5] : "") + ".log";
    ASSERT_EQ(run(step, 60000ms, log), 0) << read_file(log);
  }
}

/// The lab's domain without the lab's components (this test links none): a command process only.
pbd::Composition bare_domain(const std::string& keystore) {
  return pbd::load_composition_text("name: sim_lab\ndds: { domain: 169 }\n" +
                                        (keystore.empty() ? std::string() : "security: { keystore: " + keystore + " }\n") +
                                        "processes:\n  - { name: none, command: [\"true\"] }\n",
                                    "intruder.yaml");
}

/// A participant writing an upward twist on robot/cmd_twist every 10 ms until `stop`: without security, or
/// with the files of `identity` in `keystore` (another CA's: given to Fast DDS as they are).
void flood(const std::string& keystore, const std::string& identity, const std::atomic<bool>& stop,
           std::atomic<int>& written) {
  const pbd::Composition plain = bare_domain("");
  fdds::DomainParticipantQos q = pbd::make_participant_qos(plain, "", "intruder");
  if (!keystore.empty()) {
    for (const auto& [k, v] : pbd::security::properties(bare_domain(keystore), identity)) {
      q.properties().properties().emplace_back(k, v);
    }
  }
  fdds::DomainParticipant* p = fdds::DomainParticipantFactory::get_instance()->create_participant(169, q);
  ASSERT_NE(p, nullptr);
  fdds::TypeSupport type(new pbd::msg::TwistCommandPubSubType());
  type.register_type(p);
  fdds::Topic* t = p->create_topic("robot/cmd_twist", type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  fdds::DataWriter* w = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT)->create_datawriter(t, fdds::DATAWRITER_QOS_DEFAULT);
  uint64_t seq = 0;
  while (!stop && w) {
    pbd::msg::TwistCommand m;
    m.schema_version(1);
    m.robot_id("ur10");
    m.seq(++seq);
    m.twist().linear().z(0.2);
    m.acceleration(1.0);
    m.horizon_s(0.1);
    m.source("intruder");
    if (w->write(&m)) ++written;
    std::this_thread::sleep_for(10ms);
  }
  p->delete_contained_entities();
  fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
}

TEST(SecuritySimLab, TheLabRunsWithSecurityOnAndNoIntruderCommandReachesTheBridge) {
  // Known problem, open in issue 14: in the fresh-clone CI run of 2026-12-15 the secured lab stopped after the
  // model was received (the runner never moved the arm to its first start; no SECURITY error logged; 170 s
  // timeout), and it failed once of five on the security branch. Until that is understood the test runs only
  // when asked; SecurityDds.* and NetnsSecurity.* cover the permissions and the two machines.
  if (std::getenv("PBD_TEST_SECURITY_LAB") == nullptr)
    GTEST_SKIP() << "known hang of the secured lab (issue 14): set PBD_TEST_SECURITY_LAB=1 to run it";
  shm_clean();
  TempDir dir("pbd-sec-lab");
  TempDir other("pbd-sec-lab-other");
  const std::string file = dir / "sim_lab.yaml";
  write_file(file, secure_sim_lab("keys"));
  const std::string other_file = other / "sim_lab.yaml";
  write_file(other_file, secure_sim_lab("keys"));
  ::setenv("PBD_LAB_DOMAIN", "169", 1);
  ::setenv("PBD_LAB_PORT_BASE", "2100", 1);
  make_keys(file, dir / "");
  make_keys(other_file, other / "");
  std::atomic<bool> stop{false};
  std::atomic<int> plain_written{0}, stranger_written{0};
  std::thread plain([&] { flood("", "", stop, plain_written); });
  std::thread impostor([&] { flood(other / "keys", "control", stop, stranger_written); });
  // Launched from the folder: the lab writes sim_lab_output/ into its working directory.
  Child lab({"sh", "-c", "cd '" + (dir / "") + "' && exec '" + pbd_cli() + "' launch sim_lab.yaml"}, dir / "launch.log");
  const auto code = lab.wait_for(170000ms);
  stop = true;
  plain.join();
  impostor.join();
  const std::string log = lab.log();
  ASSERT_EQ(code, std::optional<int>(0)) << tail(log, 60);
  EXPECT_GT(plain_written.load(), 100);
  EXPECT_GT(stranger_written.load(), 100);
  EXPECT_EQ(log.find("SECURITY"), std::string::npos) << "a permission the lab needs is missing:\n" << tail(log, 60);
  std::smatch m;
  ASSERT_TRUE(std::regex_search(log, m, std::regex("latency over ([0-9]+) commands"))) << tail(log, 60);
  const int executor_commands = std::stoi(m[1]);
  ASSERT_TRUE(std::regex_search(log, m, std::regex("sent ([0-9]+) commands, refused ([0-9]+)"))) << tail(log, 60);
  EXPECT_GT(executor_commands, 100);
  EXPECT_EQ(std::stoi(m[1]) + std::stoi(m[2]), executor_commands) << "the bridge got commands the executor did not send";
  EXPECT_NE(log.find("every execution converged"), std::string::npos) << tail(log, 60);
}

}  // namespace
