// DDS-Security from the composition (issue 14): the keystore steps and checks without DDS (SecurityKeys.*),
// then participants made by the runtime with their identities on domain 160-163 (SecurityDds.*): who may
// command robot/cmd_twist, who is refused, and what a packet on the wire holds.
#include <pbd/composition_loader.hpp>
#include <pbd/runtime.hpp>
#include <pbd/security.hpp>

#include "../composition/test_registry.hpp"
#include "pbd/msg/RobotPubSubTypes.h"

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>
#include <fastdds/dds/publisher/DataWriter.hpp>
#include <fastdds/dds/publisher/Publisher.hpp>
#include <fastdds/dds/publisher/qos/DataWriterQos.hpp>
#include <fastdds/dds/subscriber/DataReader.hpp>
#include <fastdds/dds/subscriber/SampleInfo.hpp>
#include <fastdds/dds/subscriber/Subscriber.hpp>
#include <fastdds/dds/subscriber/qos/DataReaderQos.hpp>
#include <fastdds/dds/topic/Topic.hpp>

#include <gtest/gtest.h>

#include <arpa/inet.h>
#include <linux/if_packet.h>
#include <net/ethernet.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

namespace fs = std::filesystem;
namespace fdds = eprosima::fastdds::dds;
namespace sec = pbd::security;

namespace {

void register_types() {
  static bool done = false;
  if (done) return;
  done = true;
  using pbd::Direction;
  using pbd::test::port;
  pbd::ComponentSpec bridge;
  bridge.type = "sec_bridge";
  bridge.description = "reads commands, writes state";
  bridge.ports = {port("cmd", "robot/cmd_twist", "pbd::msg::TwistCommand", Direction::Read),
                  port("state", "robot/state", "pbd::msg::RobotState", Direction::Write)};
  pbd::Registry::global().add(bridge);
  pbd::ComponentSpec cmd;
  cmd.type = "sec_commander";
  cmd.description = "writes commands, reads state";
  cmd.ports = {port("cmd", "robot/cmd_twist", "pbd::msg::TwistCommand", Direction::Write),
               port("state", "robot/state", "pbd::msg::RobotState", Direction::Read)};
  pbd::Registry::global().add(cmd);
  pbd::ComponentSpec player;
  player.type = "sec_player";
  player.description = "no declared ports (topics from the composition)";
  pbd::Registry::global().add(player);
}

std::string composition_text(int domain, const std::string& protect_cmd, const std::string& extra = "") {
  return "name: sec_test\n"
         "dds: { domain: " + std::to_string(domain) + ", transport: { shared_memory: false } }\n"
         "security:\n"
         "  keystore: keys\n"
         "  protect: { robot/cmd_twist: " + protect_cmd + ", \"robot/*\": encrypt }\n"
         "  grants: { replay: { writes: [\"*\"], reads: [\"*\"] } }\n"
         "  identities: { viewer: { machine: localhost, reads: [\"robot/*\"] } }\n" + extra +
         "processes:\n"
         "  - name: control\n"
         "    components: [ { type: sec_bridge, name: bridge } ]\n"
         "  - name: commander\n"
         "    components: [ { type: sec_commander, name: executor } ]\n"
         "  - name: replay\n"
         "    components: [ { type: sec_player, name: player } ]\n";
}

/// A folder with the composition file, removed at the end.
struct Lab {
  fs::path dir;
  pbd::Composition c;
  explicit Lab(const std::string& name, const std::string& text) {
    register_types();
    dir = fs::temp_directory_path() / ("pbd_sec_" + name + "_" + std::to_string(::getpid()));
    fs::remove_all(dir);
    fs::create_directories(dir);
    write(text);
  }
  void write(const std::string& text) {
    std::ofstream(dir / "lab.yaml") << text;
    c = pbd::load_composition((dir / "lab.yaml").string());
  }
  ~Lab() { fs::remove_all(dir); }
  /// pbd keys init + request (every machine) + sign, as the CLI does them.
  void make_keys() const {
    const sec::Paths p = sec::paths(c);
    fs::create_directories(p.root + "/private");
    ::chmod(p.root.c_str(), 0700);
    sec::make_key(p.ca_key);
    sec::make_ca_cert(p.ca_key, p.ca_cert, c.name, 30);
    const std::string gov = sec::governance_xml(c);
    sec::smime_sign(p.ca_cert, p.ca_key, gov, p.governance);
    for (const auto& id : sec::plan(c)) {
      fs::create_directories(p.identity_dir(id.name));
      sec::make_key(p.key(id.name));
      sec::make_csr(p.key(id.name), p.csr(id.name), sec::subject_of(c, id.name));
      sec::sign_csr(p.ca_cert, p.ca_key, p.csr(id.name), sec::subject_of(c, id.name), p.cert(id.name), 10);
      const std::time_t now = std::time(nullptr);
      sec::smime_sign(p.ca_cert, p.ca_key, sec::permissions_xml(c, id, sec::subject_of(c, id.name), now - 60, now + 86400 * 10),
                      p.permissions(id.name));
    }
  }
};

bool mentions(const std::vector<sec::Problem>& ps, const std::string& file, const std::string& text) {
  for (const auto& p : ps) {
    if (p.file == file && p.message.find(text) != std::string::npos) return true;
  }
  return false;
}

std::string all(const std::vector<sec::Problem>& ps) {
  std::string s;
  for (const auto& p : ps) s += p.str() + "\n";
  return s;
}

TEST(SecurityKeys, AFreshKeystorePassesTheCheckAndEveryIdentityIsNamed) {
  Lab lab("fresh", composition_text(160, "encrypt"));
  ASSERT_TRUE(lab.c.security.enabled);
  lab.make_keys();
  const auto ids = sec::plan(lab.c);
  std::vector<std::string> names;
  for (const auto& id : ids) names.push_back(id.name);
  EXPECT_EQ(names, (std::vector<std::string>{"control", "commander", "replay", "launcher.localhost", "viewer"}));
  EXPECT_TRUE(sec::check(lab.c, "", "").empty()) << all(sec::check(lab.c, "", ""));
  // The bridge's process reads the commands, the executor's writes them: derived from the declared ports.
  const auto& control = ids[0];
  EXPECT_NE(std::find(control.subscribe.begin(), control.subscribe.end(), "robot/cmd_twist"), control.subscribe.end());
  EXPECT_EQ(std::find(control.publish.begin(), control.publish.end(), "robot/cmd_twist"), control.publish.end());
  const auto& commander = ids[1];
  EXPECT_NE(std::find(commander.publish.begin(), commander.publish.end(), "robot/cmd_twist"), commander.publish.end());
  // The player process writes "*" by its grant, but never a command topic: a deny rule comes first.
  const auto& replay = ids[2];
  EXPECT_NE(std::find(replay.deny_publish.begin(), replay.deny_publish.end(), "robot/cmd_*"), replay.deny_publish.end());
  const std::string perm = sec::smime_verify(sec::paths(lab.c).ca_cert, sec::paths(lab.c).permissions("replay"));
  EXPECT_LT(perm.find("<deny_rule>"), perm.find("<topic>*</topic>"));
}

TEST(SecurityKeys, TheCheckNamesEachBadFile) {
  Lab lab("bad", composition_text(160, "encrypt"));
  lab.make_keys();
  const sec::Paths p = sec::paths(lab.c);
  // World-readable keystore.
  ::chmod(p.root.c_str(), 0755);
  EXPECT_TRUE(mentions(sec::check(lab.c, "", ""), p.root, "readable by every user")) << all(sec::check(lab.c, "", ""));
  ::chmod(p.root.c_str(), 0700);
  // A private key readable by the group.
  ::chmod(p.key("control").c_str(), 0640);
  EXPECT_TRUE(mentions(sec::check(lab.c, "control", ""), p.key("control"), "readable by other users"));
  ::chmod(p.key("control").c_str(), 0600);
  // Missing certificate.
  fs::rename(p.cert("commander"), p.cert("commander") + ".away");
  EXPECT_TRUE(mentions(sec::check(lab.c, "commander", ""), p.cert("commander"), "missing"));
  fs::rename(p.cert("commander") + ".away", p.cert("commander"));
  // Expired: the same files checked 11 days later (certificates signed for 10).
  const auto later = sec::check(lab.c, "commander", "", nullptr, std::time(nullptr) + 11 * 86400);
  EXPECT_TRUE(mentions(later, p.cert("commander"), "expired")) << all(later);
  EXPECT_TRUE(mentions(later, p.permissions("commander"), "expired")) << all(later);
  // The composition changes (the commander's process now also writes robot/state): its permissions and the
  // governance no longer match.
  lab.write(composition_text(160, "sign"));
  const auto changed = sec::check(lab.c, "", "");
  EXPECT_TRUE(mentions(changed, p.governance, "does not match the composition")) << all(changed);
  // A certificate from another CA.
  Lab other("other", composition_text(160, "encrypt"));
  other.make_keys();
  fs::copy_file(sec::paths(other.c).cert("viewer"), p.cert("viewer"), fs::copy_options::overwrite_existing);
  EXPECT_TRUE(mentions(sec::check(lab.c, "viewer", ""), p.cert("viewer"), "not issued by the lab CA"));
  // A permissions file signed by another CA.
  fs::copy_file(sec::paths(other.c).permissions("viewer"), p.permissions("viewer"), fs::copy_options::overwrite_existing);
  EXPECT_TRUE(mentions(sec::check(lab.c, "viewer", ""), p.permissions("viewer"), "does not verify"));
  // An identity that is not the composition's.
  EXPECT_TRUE(mentions(sec::check(lab.c, "intruder", ""), p.root, "not one of the composition's identities"));
}

TEST(SecurityKeys, TheLoaderNamesBadSecurityKeys) {
  register_types();
  const std::string base = "name: x\nprocesses:\n  - name: a\n    components: [ { type: sec_bridge } ]\n";
  auto refused = [&](const std::string& sec_text, const std::string& what) {
    try {
      pbd::load_composition_text(base + sec_text, "bad.yaml");
      ADD_FAILURE() << "accepted: " << sec_text;
    } catch (const pbd::CompositionError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  refused("security: { protect: { \"robot/*\": encrypt } }\n", "key `security.keystore`: missing");
  refused("security: { keystore: k, protect: { \"robot/*\": scramble } }\n", "unknown protection `scramble`");
  refused("security: { keystore: k, grants: { nobody: { writes: [a] } } }\n", "unknown process `nobody`");
  refused("security: { keystore: k, identities: { tool: { reads: [a] } } }\n", "missing `machine`");
  refused("security: { keystore: k, colour: red }\n", "unknown key `colour`");
  // Off by default, and `enabled: false` keeps it off.
  EXPECT_FALSE(pbd::load_composition_text(base, "ok.yaml").security.enabled);
  EXPECT_FALSE(pbd::load_composition_text(base + "security: { enabled: false, keystore: k }\n", "ok.yaml").security.enabled);
}

TEST(SecurityKeys, TheDiscoveryServerIsRefusedWithSecurityNamingTheLine) {
  // Fast DDS 2.9 has no secure discovery server (docs/security.md): the loader refuses the pair, naming
  // the file, the line of `discovery: server` and the key, and says what to use instead.
  register_types();
  auto text = [](const std::string& discovery, const std::string& security) {
    return "name: x\n"
           "dds:\n"
           "  domain: 158\n"
           "  discovery: " + discovery + "\n" +
           security +
           "machines: { m: { address: 127.0.0.1 } }\n"
           "processes:\n"
           "  - name: a\n"
           "    machine: m\n"
           "    components: [ { type: sec_bridge } ]\n";
  };
  try {
    pbd::load_composition_text(text("server", "security: { keystore: k }\n"), "lab.yaml");
    ADD_FAILURE() << "discovery: server with security was accepted";
  } catch (const pbd::CompositionError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("lab.yaml:4"), std::string::npos) << what;   // the line of `discovery: server`
    EXPECT_NE(what.find("key `dds.discovery`: `server` cannot be used with `security:` (line 5)"), std::string::npos)
        << what;
    EXPECT_NE(what.find("no secure discovery server"), std::string::npos) << what;
    EXPECT_NE(what.find("use `discovery: unicast`"), std::string::npos) << what;
  }
  // Without security the server is fine, and so is security with unicast or multicast discovery.
  const auto off = pbd::load_composition_text(text("server", "security: { enabled: false, keystore: k }\n"), "ok.yaml");
  EXPECT_EQ(off.dds.discovery, pbd::DiscoveryMode::Server);
  EXPECT_FALSE(off.security.enabled);
  EXPECT_TRUE(pbd::load_composition_text(text("unicast", "security: { keystore: k }\n"), "ok.yaml").security.enabled);
  EXPECT_TRUE(pbd::load_composition_text(text("multicast", "security: { keystore: k }\n"), "ok.yaml").security.enabled);
}

// ---- over DDS ------------------------------------------------------------------------------------------

/// A participant of the composition with `identity` ("" = none: no security at all).
struct Peer {
  fdds::DomainParticipant* p = nullptr;
  fdds::Topic* topic = nullptr;
  fdds::DataWriter* writer = nullptr;
  fdds::DataReader* reader = nullptr;
  Peer(pbd::Composition c, const std::string& identity, const std::string& topic_name) {
    c.security.identity = identity;
    if (identity.empty()) c.security.enabled = false;
    p = pbd::create_participant(c, "localhost", "sec-test-" + (identity.empty() ? std::string("none") : identity));
    fdds::TypeSupport type(new pbd::msg::TwistCommandPubSubType());
    type.register_type(p);
    topic = p->create_topic(topic_name, type.get_type_name(), fdds::TOPIC_QOS_DEFAULT);
  }
  bool make_writer() {
    auto* pub = p->create_publisher(fdds::PUBLISHER_QOS_DEFAULT);
    fdds::DataWriterQos q = fdds::DATAWRITER_QOS_DEFAULT;
    q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
    writer = topic ? pub->create_datawriter(topic, q) : nullptr;
    return writer != nullptr;
  }
  bool make_reader() {
    auto* sub = p->create_subscriber(fdds::SUBSCRIBER_QOS_DEFAULT);
    fdds::DataReaderQos q = fdds::DATAREADER_QOS_DEFAULT;
    q.reliability().kind = fdds::RELIABLE_RELIABILITY_QOS;
    q.durability().kind = fdds::VOLATILE_DURABILITY_QOS;
    q.history().kind = fdds::KEEP_ALL_HISTORY_QOS;
    q.expects_inline_qos(true);
    reader = topic ? sub->create_datareader(topic, q) : nullptr;
    return reader != nullptr;
  }
  int matched() const {
    if (writer) {
      fdds::PublicationMatchedStatus s;
      writer->get_publication_matched_status(s);
      return s.current_count;
    }
    fdds::SubscriptionMatchedStatus s;
    reader->get_subscription_matched_status(s);
    return s.current_count;
  }
  /// Samples taken within `seconds` whose source is `marker`.
  int take_marked(const std::string& marker, double seconds) {
    int n = 0;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      pbd::msg::TwistCommand m;
      fdds::SampleInfo info;
      while (reader->take_next_sample(&m, &info) == eprosima::fastrtps::types::ReturnCode_t::RETCODE_OK) {
        if (info.valid_data && m.source() == marker) ++n;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return n;
  }
  void write(const std::string& marker) {
    pbd::msg::TwistCommand m;
    m.robot_id("ur10");
    m.source(marker);
    m.horizon_s(0.1);
    writer->write(&m);
  }
  ~Peer() {
    if (p) {
      p->delete_contained_entities();
      fdds::DomainParticipantFactory::get_instance()->delete_participant(p);
    }
  }
};

bool wait_for(const std::function<bool()>& f, double seconds) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
  while (std::chrono::steady_clock::now() < end) {
    if (f()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return f();
}

/// Every UDP payload seen on the loopback interface while it runs (root only: a packet socket).
class LoopbackCapture {
public:
  bool start() {
    fd_ = ::socket(AF_PACKET, SOCK_RAW, htons(ETH_P_ALL));
    if (fd_ < 0) return false;
    sockaddr_ll sll{};
    sll.sll_family = AF_PACKET;
    sll.sll_protocol = htons(ETH_P_ALL);
    sll.sll_ifindex = static_cast<int>(if_nametoindex("lo"));
    if (::bind(fd_, reinterpret_cast<sockaddr*>(&sll), sizeof sll) != 0) return false;
    thread_ = std::thread([this] {
      std::vector<char> buf(70000);
      while (!stop_) {
        pollfd pfd{fd_, POLLIN, 0};
        if (::poll(&pfd, 1, 50) <= 0) continue;
        const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
        if (n > 0) {
          std::lock_guard<std::mutex> l(m_);
          bytes_.append(buf.data(), static_cast<size_t>(n));
          ++packets_;
        }
      }
    });
    return true;
  }
  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  ~LoopbackCapture() { stop(); }
  bool contains(const std::string& s) {
    std::lock_guard<std::mutex> l(m_);
    return bytes_.find(s) != std::string::npos;
  }
  int packets() {
    std::lock_guard<std::mutex> l(m_);
    return packets_;
  }

private:
  int fd_ = -1;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::mutex m_;
  std::string bytes_;
  int packets_ = 0;
};

TEST(SecurityDds, OnlyTheCompositionsCommanderReachesTheBridge) {
  Lab lab("dds", composition_text(161, "encrypt"));
  lab.make_keys();
  Lab stranger("stranger", composition_text(161, "encrypt"));   // the same names, another CA
  stranger.make_keys();

  Peer bridge(lab.c, "control", "robot/cmd_twist");
  ASSERT_TRUE(bridge.make_reader());
  // The commander (its process writes robot/cmd_twist): matched and received.
  {
    Peer commander(lab.c, "commander", "robot/cmd_twist");
    ASSERT_TRUE(commander.make_writer());
    ASSERT_TRUE(wait_for([&] { return commander.matched() == 1 && bridge.matched() == 1; }, 10.0));
    for (int i = 0; i < 5; ++i) commander.write("lab-commander");
    EXPECT_EQ(bridge.take_marked("lab-commander", 1.0), 5);
  }
  ASSERT_TRUE(wait_for([&] { return bridge.matched() == 0; }, 5.0));
  // A participant without security: never matched, nothing received.
  {
    Peer plain(lab.c, "", "robot/cmd_twist");
    ASSERT_TRUE(plain.make_writer());
    EXPECT_FALSE(wait_for([&] { return plain.matched() > 0 || bridge.matched() > 0; }, 2.0));
    for (int i = 0; i < 5; ++i) plain.write("no-identity");
    EXPECT_EQ(bridge.take_marked("no-identity", 0.5), 0);
  }
  // A valid identity and permissions from another CA (same subject names): refused at authentication.
  {
    Peer other(stranger.c, "commander", "robot/cmd_twist");
    ASSERT_TRUE(other.make_writer());
    EXPECT_FALSE(wait_for([&] { return other.matched() > 0 || bridge.matched() > 0; }, 2.0));
    for (int i = 0; i < 5; ++i) other.write("other-ca");
    EXPECT_EQ(bridge.take_marked("other-ca", 0.5), 0);
  }
  // Valid identities without write permission on robot/cmd_twist: the viewer (reads robot/* only) and the
  // replay process (writes "*" by its grant, which never covers a command topic): Fast DDS refuses their
  // writer, so nothing can be sent.
  for (const char* who : {"viewer", "replay"}) {
    Peer p(lab.c, who, "robot/cmd_twist");
    EXPECT_FALSE(p.make_writer()) << who << " may write robot/cmd_twist";
  }
  EXPECT_EQ(bridge.take_marked("lab-commander", 0.2), 0);
}

TEST(SecurityDds, NoIdentityNoCertificateFromAnotherCaReadsNothingEncrypted) {
  Lab lab("read", composition_text(162, "encrypt"));
  lab.make_keys();
  Lab stranger("read_stranger", composition_text(162, "encrypt"));
  stranger.make_keys();
  Peer commander(lab.c, "commander", "robot/cmd_twist");
  ASSERT_TRUE(commander.make_writer());
  Peer plain(lab.c, "", "robot/cmd_twist");
  ASSERT_TRUE(plain.make_reader());
  Peer other(stranger.c, "control", "robot/cmd_twist");
  ASSERT_TRUE(other.make_reader());
  Peer bridge(lab.c, "control", "robot/cmd_twist");
  ASSERT_TRUE(bridge.make_reader());
  ASSERT_TRUE(wait_for([&] { return commander.matched() == 1 && bridge.matched() == 1; }, 10.0));
  for (int i = 0; i < 5; ++i) commander.write("secret-command");
  EXPECT_EQ(bridge.take_marked("secret-command", 1.0), 5);
  EXPECT_EQ(plain.take_marked("secret-command", 0.1), 0);
  EXPECT_EQ(other.take_marked("secret-command", 0.1), 0);
  EXPECT_EQ(plain.matched(), 0);
  EXPECT_EQ(other.matched(), 0);
}

/// The wire: an encrypted topic's sample is not in any packet, a signed topic's is (the capture works).
TEST(SecurityDds, ACapturedPacketOfAnEncryptedTopicHoldsNoPlainSample) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root (a packet socket on the loopback interface)";
  for (const std::string protection : {"encrypt", "sign"}) {
    Lab lab("wire_" + protection, composition_text(protection == "encrypt" ? 163 : 164, protection));
    lab.make_keys();
    LoopbackCapture cap;
    ASSERT_TRUE(cap.start());
    const std::string marker = "PLAIN-SAMPLE-" + protection + "-7f3a";
    {
      Peer bridge(lab.c, "control", "robot/cmd_twist");
      ASSERT_TRUE(bridge.make_reader());
      Peer commander(lab.c, "commander", "robot/cmd_twist");
      ASSERT_TRUE(commander.make_writer());
      ASSERT_TRUE(wait_for([&] { return commander.matched() == 1 && bridge.matched() == 1; }, 10.0));
      for (int i = 0; i < 5; ++i) commander.write(marker);
      EXPECT_EQ(bridge.take_marked(marker, 1.0), 5);
    }
    cap.stop();
    EXPECT_GT(cap.packets(), 0);
    if (protection == "encrypt") {
      EXPECT_FALSE(cap.contains(marker)) << "the encrypted sample went over the wire in plain";
    } else {
      EXPECT_TRUE(cap.contains(marker)) << "a signed sample is readable on the wire: the capture saw no sample";
    }
  }
}

}  // namespace
