// `pbd record`, `pbd bag` and `pbd replay` end to end (domains 15–17, 20, 23, 24), running the built `pbd`: a recording stopped with
// Ctrl-C (SIGINT) is complete, `pbd bag info / cat / export` show it, Foxglove's omgidl decoder
// (@foxglove/omgidl-parser + -serialization, npm fixture mcap_npm_install) decodes every contract-type
// message, @mcap/core accepts it; a `pbd record` killed with SIGKILL leaves a file readable up to its last
// chunk and `pbd bag recover` makes it complete (accepted by @mcap/core); a file whose schema is an older
// version of a type than this build's is decoded by `pbd bag cat` with its own schema; the mcap_recorder
// component in a composition run by `pbd launch`, also sharing its process (its own participant: its own
// process's topics and system/heartbeat are recorded); `pbd replay` with a rate factor, a topic filter and a remap
// delivers the recorded bytes, instances (key hashes) and publish times to raw readers, withholds command
// topics unless --publish-commands, and exits 1 naming the file and the offset of a corrupt chunk.
#include "bag_test_util.hpp"
#include "player_test_util.hpp"

#include <pbd/idl/idl_text.hpp>
#include <pbd/idl/introspect.hpp>
#include <pbd/msg/Example.h>
#include <pbd/msg/ExamplePubSubTypes.h>
#include <pbd/msg/Robot.h>
#include <pbd/msg/RobotPubSubTypes.h>
#include <pbd/msg/System.h>
#include <pbd/msg/SystemPubSubTypes.h>
#include <pbd/topic_traits.hpp>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <csignal>
#include <cstring>
#include <fstream>
#include <sstream>

#include <sys/wait.h>
#include <unistd.h>

namespace pbd::test {
namespace {

using namespace std::chrono_literals;

Composition domain_composition(int domain) { return local_composition("bag-cli-test", domain, "localhost"); }


pbd::msg::RobotState state(uint64_t seq) {
  pbd::msg::RobotState s;
  s.schema_version(TopicTraits<pbd::msg::RobotState>::schema_version);
  s.robot_id("ur10");
  s.seq(seq);
  s.tcp_pose().position().x(0.25 + 0.001 * static_cast<double>(seq));
  s.q()[2] = -1.5;
  return s;
}

/// Runs a shell command, returns (exit code, stdout+stderr).
std::pair<int, std::string> sh(const std::string& cmd) {
  std::string out;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return {-1, ""};
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int st = ::pclose(p);
  return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, out};
}

/// `pbd ARGS...` as a child process (stdout/stderr to `log`).
pid_t spawn(const std::vector<std::string>& args, const std::string& log) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    FILE* f = std::freopen(log.c_str(), "w", stdout);
    (void)f;
    ::dup2(::fileno(stdout), 2);
    std::vector<char*> argv;
    std::string bin = PBD_CLI;
    argv.push_back(bin.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  return pid;
}

int wait_exit(pid_t pid, std::chrono::seconds timeout = 20s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  int st = 0;
  while (::waitpid(pid, &st, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > end) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &st, 0);
      return -2;
    }
    std::this_thread::sleep_for(10ms);
  }
  return WIFEXITED(st) ? WEXITSTATUS(st) : WIFSIGNALED(st) ? 128 + WTERMSIG(st) : -1;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

std::string node_status() {
  std::ifstream f(std::string(PBD_MCAP_NODE_DIR) + "/STATUS");
  std::string s;
  std::getline(f, s);
  return s;
}
std::string node(const std::string& script, const std::string& file) {
  return sh("cd '" + std::string(PBD_MCAP_NODE_DIR) + "' && node " + script + " '" + file + "'").second;
}

/// Publishes robot/state (keyed), example/events (unkeyed) and acme/widget (a type unknown to this build).
struct Publisher {
  std::shared_ptr<raw::Domain> d;
  std::unique_ptr<raw::Writer> st, ev, wd;
  uint64_t n = 0;
  explicit Publisher(int domain) {
    d = std::make_shared<raw::Domain>(domain_composition(domain), "localhost", "bag-cli-writers", false);
    raw::Qos q;
    q.reliable = true;
    st = d->writer("robot/state", "pbd::msg::RobotState", true, q, 1000);
    ev = d->writer("example/events", "pbd::msg::ExampleEvent", false, q, 1000);
    wd = d->writer("acme/widget", "acme::Widget", false, q, 1000);
  }
  bool matched() { return st->matched_readers() > 0 && ev->matched_readers() > 0 && wd->matched_readers() > 0; }
  void publish() {
    st->write(to_raw(state(n)));
    pbd::msg::ExampleEvent e;
    e.schema_version(TopicTraits<pbd::msg::ExampleEvent>::schema_version);
    e.seq(n);
    e.text("event, \"" + std::to_string(n) + "\"");
    ev->write(to_raw(e));
    raw::Sample w;
    w.cdr = payload(9, static_cast<uint8_t>(n));
    wd->write(w);
    ++n;
  }
};

TEST(BagCli, RecordCtrlCThenInfoCatExportAndFoxgloveDecodes) {
  TempDir d("cli");
  const std::string file = d.file("run.mcap");
  Publisher pub(15);
  const pid_t rec = spawn({"record", "-o", file, "--domain", "15", "--compression", "lz4"}, d.file("record.log"));
  ASSERT_TRUE(eventually([&] { return pub.matched(); }, 15s)) << slurp(d.file("record.log"));
  for (int i = 0; i < 50; ++i) {
    pub.publish();
    std::this_thread::sleep_for(2ms);
  }
  std::this_thread::sleep_for(500ms);   // reliable: everything is delivered before the stop
  ::kill(rec, SIGINT);
  ASSERT_EQ(wait_exit(rec), 0) << slurp(d.file("record.log"));
  const std::string log = slurp(d.file("record.log"));
  EXPECT_NE(log.find("150 messages"), std::string::npos) << log;   // the summary
  EXPECT_NE(log.find("0 dropped"), std::string::npos) << log;

  auto [rc_info, info] = sh(std::string(PBD_CLI) + " bag info " + file);
  EXPECT_EQ(rc_info, 0) << info;
  for (const char* want : {"robot/state", "example/events", "acme/widget", "pbd::msg::RobotState", "acme::Widget",
                           "messages:    150 (+50 instance records)", "compression lz4", "dropped:     0"}) {
    EXPECT_NE(info.find(want), std::string::npos) << want << " in\n" << info;
  }
  EXPECT_EQ(info.find("_pbd/instances"), std::string::npos) << "instance channels are hidden";

  auto [rc_cat, cat] = sh(std::string(PBD_CLI) + " bag cat " + file + " --topic robot/state --count 2");
  EXPECT_EQ(rc_cat, 0) << cat;
  EXPECT_NE(cat.find("robot_id: \"ur10\""), std::string::npos) << cat;
  EXPECT_NE(cat.find("x: 0.251"), std::string::npos) << cat;
  EXPECT_EQ(cat.find("seq 3 "), std::string::npos) << "--count 2";
  auto [rc_w, widget] = sh(std::string(PBD_CLI) + " bag cat " + file + " --topic acme/widget --count 1");
  EXPECT_EQ(rc_w, 0);
  EXPECT_NE(widget.find("no omgidl schema"), std::string::npos) << widget;

  const std::string csv = d.file("state.csv");
  auto [rc_x, xout] = sh(std::string(PBD_CLI) + " bag export " + file + " --topic robot/state -o " + csv);
  EXPECT_EQ(rc_x, 0) << xout;
  std::ifstream f(csv);
  std::string header, row;
  std::getline(f, header);
  EXPECT_EQ(header.rfind("log_time_ns,publish_time_ns,sequence,schema_version,robot_id,seq,", 0), 0u) << header;
  EXPECT_NE(header.find(",tcp_pose.position.x,"), std::string::npos) << header;
  EXPECT_NE(header.find(",q[2],"), std::string::npos) << header;
  int rows = 0;
  while (std::getline(f, row)) ++rows;
  EXPECT_EQ(rows, 50);
  const std::string csv2 = d.file("events.csv");
  EXPECT_EQ(sh(std::string(PBD_CLI) + " bag export " + file + " --topic example/events -o " + csv2).first, 0);
  EXPECT_NE(slurp(csv2).find("\"event, \"\"3\"\"\""), std::string::npos) << "CSV quoting";
  auto [rc_bad, bad] = sh(std::string(PBD_CLI) + " bag export " + file + " --topic acme/widget -o " + d.file("w.csv"));
  EXPECT_EQ(rc_bad, 1);
  EXPECT_NE(bad.find("no omgidl schema"), std::string::npos) << bad;

  const std::string status = node_status();
  if (status != "ok") GTEST_SKIP() << "npm packages (fixture mcap_npm_install): " << (status.empty() ? "not installed" : status);
  const std::string fox = node("check_omgidl.js", file);
  EXPECT_NE(fox.find("TOPIC robot/state pbd::msg::RobotState 50 0"), std::string::npos) << fox;
  EXPECT_NE(fox.find("TOPIC example/events pbd::msg::ExampleEvent 50 0"), std::string::npos) << fox;
  EXPECT_NE(fox.find("\"robot_id\":\"ur10\""), std::string::npos) << fox;
  EXPECT_EQ(fox.find("FAIL"), std::string::npos) << fox;
  EXPECT_NE(fox.find("DONE"), std::string::npos) << fox;
  const std::string core = node("check_mcap.js", file);
  EXPECT_NE(core.find("DONE true"), std::string::npos) << core;
}

TEST(BagCli, SigkillLeavesChunksAndRecoverCompletesIt) {
  TempDir d("kill");
  const std::string file = d.file("killed.mcap");
  Publisher pub(16);
  const pid_t rec = spawn({"record", "-o", file, "--domain", "16", "--chunk-seconds", "0.1", "robot/state"},
                          d.file("record.log"));
  ASSERT_TRUE(eventually([&] { return pub.st->matched_readers() > 0; }, 15s)) << slurp(d.file("record.log"));
  for (int i = 0; i < 300; ++i) {
    pub.publish();
    std::this_thread::sleep_for(3ms);
  }
  std::this_thread::sleep_for(400ms);   // > the chunk time: the chunks so far are on disk
  ::kill(rec, SIGKILL);
  ASSERT_EQ(wait_exit(rec), 128 + SIGKILL);
  // Readable up to its last complete chunk, without a summary: every message from the first on, in order.
  const ReadBack rb = read_back(file);
  EXPECT_FALSE(rb.summary);
  const auto m = rb.on("robot/state");
  ASSERT_GE(m.size(), 250u) << "at most the open chunk (0.1 s) may be lost";
  for (size_t i = 0; i < m.size(); ++i) {
    ASSERT_EQ(m[i].sequence, i + 1);
    ASSERT_EQ(m[i].data, to_raw(state(i)).cdr) << i;
  }
  const std::string fixed = d.file("recovered.mcap");
  auto [rc, out] = sh(std::string(PBD_CLI) + " bag recover " + file + " -o " + fixed);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("recovered " + std::to_string(m.size() + m.size()) + " messages"), std::string::npos)
      << out << " (data + instance records)";
  const ReadBack fb = read_back(fixed);
  ASSERT_TRUE(fb.summary);
  EXPECT_EQ(fb.on("robot/state").size(), m.size());
  auto [rc_i, info] = sh(std::string(PBD_CLI) + " bag info " + file);
  EXPECT_EQ(rc_i, 0) << info;
  EXPECT_NE(info.find("no usable summary"), std::string::npos) << info;
  EXPECT_NE(info.find("dropped:     unknown"), std::string::npos) << info;
  const std::string status = node_status();
  if (status != "ok") GTEST_SKIP() << "npm packages (fixture mcap_npm_install): " << (status.empty() ? "not installed" : status);
  const std::string core = node("check_mcap.js", fixed);
  EXPECT_NE(core.find("DONE true"), std::string::npos) << core;
  EXPECT_EQ(core.find("ERROR"), std::string::npos) << core;
  const std::string fox = node("check_omgidl.js", fixed);
  EXPECT_NE(fox.find("TOPIC robot/state pbd::msg::RobotState " + std::to_string(m.size()) + " 0"), std::string::npos) << fox;
}

TEST(BagCli, TypeEvolutionCatDecodesAnOlderSchema) {
  // A recording made by a build whose ExampleEvent was version 1 without `text` but with a `level`
  // field: this build (another layout) decodes it with the file's own schema.
  TempDir d("evolve");
  const std::string v1 =
      "module pbd {\nmodule msg {\n"
      "const unsigned short ExampleEvent_SCHEMA_VERSION = 1;\n"
      "struct ExampleEvent {\n"
      "  unsigned short schema_version;\n"
      "  unsigned long long seq;\n"
      "  long long stamp_ns;\n"
      "  long level;\n"
      "};\n};\n};\n";
  ASSERT_NE(std::string(pbd::idl::idl_text("pbd::msg::ExampleEvent")), v1);
  pbd::idl::TypeLibrary lib;
  lib.parse_string(v1, "v1");
  const auto& t = lib.at("pbd::msg::ExampleEvent");
  pbd::idl::Value v = pbd::idl::default_value(t);
  for (auto& [n, f] : v.fields) {
    if (n == "schema_version") f.u = 1;
    if (n == "seq") f.u = 41;
    if (n == "level") f.i = -7;
  }
  const auto bytes = pbd::idl::encode(t, v);
  const std::string file = d.file("old.mcap");
  {
    mcap::WriterOptions wo;
    wo.profile = bag::kProfile;
    mcap::Writer w(file, wo);
    const uint16_t s = w.add_schema("pbd::msg::ExampleEvent", bag::kSchemaEncoding, v1);
    bag::TopicInfo ti{"example/events", "pbd::msg::ExampleEvent", false, {}};
    const uint16_t c = w.add_channel(s, "example/events", bag::kMessageEncoding, bag::channel_metadata(ti));
    w.add_message(c, 1, 1000, 900, bytes.data(), bytes.size());
    w.close();
  }
  auto [rc, cat] = sh(std::string(PBD_CLI) + " bag cat " + file);
  EXPECT_EQ(rc, 0) << cat;
  EXPECT_NE(cat.find("schema_version: 1"), std::string::npos) << cat;
  EXPECT_NE(cat.find("seq: 41"), std::string::npos) << cat;
  EXPECT_NE(cat.find("level: -7"), std::string::npos) << cat;
  EXPECT_EQ(cat.find("text"), std::string::npos) << cat;
  auto [rc_x, x] = sh(std::string(PBD_CLI) + " bag export " + file + " --topic example/events -o " + d.file("old.csv"));
  EXPECT_EQ(rc_x, 0) << x;
  EXPECT_NE(slurp(d.file("old.csv")).find(",1,41,0,-7"), std::string::npos) << slurp(d.file("old.csv"));
  // A corrupt file: the error names the file and the offset.
  const std::string bad = d.file("bad.mcap");
  {
    std::string b = slurp(file);
    b.resize(b.size() / 2);
    std::ofstream(bad) << b;
  }
  auto [rc_b, out_b] = sh(std::string(PBD_CLI) + " bag cat " + bad);
  EXPECT_NE(out_b.find(bad), std::string::npos) << out_b;
  EXPECT_NE(out_b.find("byte"), std::string::npos) << out_b;
  (void)rc_b;
}

TEST(BagCli, McapRecorderComponentRecordsWhileActive) {
  // A composition (domain 17) with an example source in one process and the mcap_recorder in another, run by
  // `pbd launch --duration`: the component records the source's topic and closes the file at shutdown.
  TempDir d("component");
  const std::string file = d.file("comp.mcap");
  const std::string yaml = d.file("rec.yaml");
  std::ofstream(yaml) << "name: bag_component_test\n"
                         "dds: { domain: 17, discovery: multicast, lease_announcement_s: 0.5 }\n"
                         "machines:\n  local: { address: 127.0.0.1 }\n"
                         "processes:\n"
                         "  - name: recording\n    machine: local\n    restart: never\n    components:\n"
                         "      - { type: mcap_recorder, name: rec, params: { output: '" << file << "', compression: lz4 } }\n"
                         "  - name: producer\n    machine: local\n    restart: never\n    components:\n"
                         "      - { type: example_source, name: source, params: { rate_hz: 50, payload_bytes: 64 } }\n";
  auto [rc, out] = sh(std::string(PBD_CLI) + " launch " + yaml + " --duration 4");
  ASSERT_EQ(rc, 0) << out;
  const ReadBack rb = read_back(file);
  ASSERT_TRUE(rb.summary) << out;
  const auto m = rb.on("example/samples");
  EXPECT_GE(m.size(), 50u) << out;   // ~3 s at 50 Hz after discovery
  const auto* c = rb.channel("example/samples");
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(rb.schemas.at(c->schema_id).name, "pbd::msg::ExampleSample");
  EXPECT_EQ(rb.channel("recording/status"), nullptr) << "its own ports are not recorded";
  ASSERT_NE(rb.meta(bag::kMetaRecording), nullptr);
  EXPECT_EQ(rb.meta(bag::kMetaRecording)->metadata.at("recorder"), "rec");
  ASSERT_NE(rb.meta(bag::kMetaDropped), nullptr);
  EXPECT_EQ(rb.meta(bag::kMetaDropped)->metadata.at("example/samples"), "reader=0 queue=0");
  std::string writers;
  for (const auto& md : rb.metadata) {
    if (md.name != bag::kMetaWriter) continue;
    for (const auto& [k, v] : md.metadata) writers += k + "=" + v + " ";
    writers += "\n";
  }
  EXPECT_NE(writers.find("participant_name=pbd/bag_component_test/producer"), std::string::npos) << writers;
  EXPECT_NE(writers.find("machine=local"), std::string::npos) << writers;
  EXPECT_NE(writers.find("topic=example/samples"), std::string::npos) << writers;
}

TEST(BagCli, McapRecorderRecordsHeartbeatsAndTopicsOfItsOwnProcess) {
  // Domain 24: the mcap_recorder shares its process with an example_source (remapped to example/near); another
  // process runs one on example/samples. On a participant of its own the recorder records both, and
  // system/heartbeat of both processes (its own registers ComponentHeartbeat compiled).
  TempDir d("component_hb");
  const std::string file = d.file("hb.mcap");
  const std::string yaml = d.file("rec_hb.yaml");
  std::ofstream(yaml) << "name: bag_heartbeat_test\n"
                         "dds: { domain: 24, discovery: multicast, lease_announcement_s: 0.5 }\n"
                         "machines:\n  local: { address: 127.0.0.1 }\n"
                         "processes:\n"
                         "  - name: recording\n    machine: local\n    restart: never\n    components:\n"
                         "      - { type: mcap_recorder, name: rec, params: { output: '" << file << "', compression: zstd } }\n"
                         "      - { type: example_source, name: near, remap: { out: example/near }, params: { rate_hz: 50, payload_bytes: 16 } }\n"
                         "  - name: producer\n    machine: local\n    restart: never\n    components:\n"
                         "      - { type: example_source, name: source, params: { rate_hz: 50, payload_bytes: 64 } }\n";
  auto [rc, out] = sh(std::string(PBD_CLI) + " launch " + yaml + " --duration 4");
  ASSERT_EQ(rc, 0) << out;
  EXPECT_EQ(out.find("cannot"), std::string::npos) << out;
  const ReadBack rb = read_back(file);
  ASSERT_TRUE(rb.summary) << out;
  EXPECT_GE(rb.on("example/samples").size(), 50u) << out;
  EXPECT_GE(rb.on("example/near").size(), 50u) << "its own process's topic\n" << out;
  EXPECT_EQ(rb.channel("recording/status"), nullptr) << "its own ports are not recorded";
  const auto* hb = rb.channel("system/heartbeat");
  ASSERT_NE(hb, nullptr) << out;
  EXPECT_EQ(rb.schemas.at(hb->schema_id).name, "pbd::msg::ComponentHeartbeat");
  std::set<std::string> seen;   // process/component of every heartbeat, decoded with the compiled type
  for (const auto& m : rb.on("system/heartbeat")) {
    pbd::msg::ComponentHeartbeat h;
    pbd::msg::ComponentHeartbeatPubSubType t;
    eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(m.data.size()));
    std::copy(m.data.begin(), m.data.end(), pl.data);
    pl.length = static_cast<uint32_t>(m.data.size());
    ASSERT_TRUE(t.deserialize(&pl, &h)) << "heartbeat " << m.sequence;
    EXPECT_EQ(h.composition(), "bag_heartbeat_test");
    seen.insert(h.process() + "/" + h.name());
  }
  EXPECT_EQ(seen, (std::set<std::string>{"recording/rec", "recording/near", "producer/source"}));
  std::string writers;   // a fresh participant learns every writer's participant name (none discovered earlier)
  for (const auto& md : rb.metadata) {
    if (md.name != bag::kMetaWriter) continue;
    for (const auto& [k, v] : md.metadata) writers += k + "=" + v + " ";
    writers += "\n";
  }
  EXPECT_NE(writers.find("participant_name=pbd/bag_heartbeat_test/recording"), std::string::npos) << writers;
  EXPECT_NE(writers.find("participant_name=pbd/bag_heartbeat_test/producer"), std::string::npos) << writers;
  ASSERT_NE(rb.meta(bag::kMetaDropped), nullptr);
  EXPECT_EQ(rb.meta(bag::kMetaDropped)->metadata.at("example/near"), "reader=0 queue=0");
}

constexpr int64_t kT0 = 1'750'000'000'000'000'000;
constexpr int64_t kMs = 1'000'000;

std::vector<uint8_t> event_cdr(uint64_t seq) {
  pbd::msg::ExampleEvent e;
  e.schema_version(TopicTraits<pbd::msg::ExampleEvent>::schema_version);
  e.seq(seq);
  e.text("replayed " + std::to_string(seq));
  return to_raw(e).cdr;
}

std::vector<raw::Sample> take_all(raw::Reader& r) {
  std::vector<raw::Sample> v;
  raw::Sample s;
  while (r.take(s)) v.push_back(s);
  return v;
}

TEST(BagCli, ReplayWithRateTopicsAndRemapDeliversTheRecordingAndWithholdsCommands) {
  // A recording (domain 20) of 40 samples per topic every 50 ms (1.95 s): robot/state keyed (two robots,
  // their real key hashes), example/events, robot/cmd_twist (a command topic) and acme/other; publish_time =
  // log_time - 1 ms.
  TempDir d("replay");
  const std::string file = d.file("run.mcap");
  constexpr int kN = 40;
  std::vector<raw::Sample> states;
  {
    bag::test::RecordingWriter w(file);
    const uint16_t st = w.topic(bag::test::topic_of("robot/state", "pbd::msg::RobotState", true, true));
    const uint16_t ev = w.topic(bag::test::topic_of("example/events", "pbd::msg::ExampleEvent", false, true));
    const uint16_t cmd = w.topic(bag::test::topic_of("robot/cmd_twist", "pbd::msg::ExampleEvent", false, true));
    const uint16_t other = w.topic(bag::test::topic_of("acme/other", "acme::Other", false, true));
    for (int i = 0; i < kN; ++i) {
      const int64_t t = kT0 + i * 50 * kMs;
      pbd::msg::RobotState s = state(static_cast<uint64_t>(i));
      s.robot_id(i % 2 ? "ur10b" : "ur10");
      states.push_back(to_raw(s));
      ASSERT_TRUE(states.back().has_key);
      w.keyed(st, t, raw::Sample::Kind::Data, states.back().key, states.back().cdr, t - kMs);
      w.data(ev, t, event_cdr(static_cast<uint64_t>(i)), t - kMs);
      w.data(cmd, t, event_cdr(static_cast<uint64_t>(100 + i)), t - kMs);
      w.data(other, t, payload(8, static_cast<uint8_t>(i)), t - kMs);
    }
    w.close();
  }
  auto reader_side = std::make_shared<raw::Domain>(domain_composition(20), "localhost", "replay-readers", false);
  raw::Qos q;
  q.reliable = true;
  auto st = reader_side->reader("robot/state", "pbd::msg::RobotState", true, q, 1000);
  auto remapped = reader_side->reader("replayed/events", "pbd::msg::ExampleEvent", false, q, 1000);
  auto original = reader_side->reader("example/events", "pbd::msg::ExampleEvent", false, q, 1000);
  auto cmd = reader_side->reader("robot/cmd_twist", "pbd::msg::ExampleEvent", false, q, 1000);
  auto other = reader_side->reader("acme/other", "acme::Other", false, q, 1000);

  auto [rc, out] = sh(std::string(PBD_CLI) + " replay " + file +
                      " --domain 20 --rate 4 --no-clock --wait-readers 15 --topics robot/state,example/events,robot/cmd_twist"
                      " --remap example/events:=replayed/events");
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("2 topics, 1.95 s at rate 4"), std::string::npos) << out;
  EXPECT_NE(out.find("example/events -> replayed/events"), std::string::npos) << out;
  EXPECT_NE(out.find("not replayed: `robot/cmd_twist`: command topic"), std::string::npos) << out;
  EXPECT_NE(out.find(std::to_string(2 * kN) + " samples"), std::string::npos) << out;

  std::vector<raw::Sample> got_st, got_ev;
  ASSERT_TRUE(eventually([&] {
    for (auto& s : take_all(*st)) got_st.push_back(s);
    for (auto& s : take_all(*remapped)) got_ev.push_back(s);
    return got_st.size() >= kN && got_ev.size() >= kN;
  }, 10s)) << got_st.size() << " robot/state, " << got_ev.size() << " replayed/events\n" << out;
  std::this_thread::sleep_for(200ms);
  for (auto& s : take_all(*st)) got_st.push_back(s);
  for (auto& s : take_all(*remapped)) got_ev.push_back(s);
  ASSERT_EQ(got_st.size(), static_cast<size_t>(kN));
  ASSERT_EQ(got_ev.size(), static_cast<size_t>(kN));
  // robot/state: the recorded instances (a reader takes by instance: match each sample by its bytes)
  std::set<raw::KeyHash> keys;
  for (const auto& s : got_st) {
    ASSERT_TRUE(s.has_key);
    keys.insert(s.key);
    int i = -1;
    for (int k = 0; k < kN; ++k) {
      if (states[k].cdr == s.cdr) i = k;
    }
    ASSERT_GE(i, 0) << "bytes as recorded";
    EXPECT_EQ(s.key, states[i].key) << "the recorded key hash, sample " << i;
    EXPECT_EQ(s.source_time_ns, kT0 + i * 50 * kMs - kMs) << "the recorded publish_time, sample " << i;
  }
  EXPECT_EQ(keys.size(), 2u);
  // replayed/events: in order, as recorded; spread over the recording's span / 4 (rate 4), well under 1.95 s
  for (int i = 0; i < kN; ++i) {
    EXPECT_EQ(got_ev[i].cdr, event_cdr(static_cast<uint64_t>(i))) << i;
    EXPECT_EQ(got_ev[i].source_time_ns, kT0 + i * 50 * kMs - kMs) << i;
  }
  const double span_s = static_cast<double>(got_ev.back().reception_time_ns - got_ev.front().reception_time_ns) * 1e-9;
  EXPECT_GE(span_s, 1.95 / 4 * 0.9) << "rate 4: samples are not sent before they are due";
  EXPECT_LT(span_s, 1.95 * 0.9) << "rate 4: faster than the recording";
  EXPECT_TRUE(take_all(*original).empty()) << "remapped: nothing under the recorded name";
  EXPECT_TRUE(take_all(*other).empty()) << "not in --topics";
  EXPECT_TRUE(take_all(*cmd).empty()) << "a command topic without --publish-commands";

  // with --publish-commands the command topic is replayed, as recorded
  auto [rc2, out2] = sh(std::string(PBD_CLI) + " replay " + file +
                        " --domain 20 --rate 20 --no-clock --wait-readers 15 --topics robot/cmd_twist --publish-commands --quiet");
  ASSERT_EQ(rc2, 0) << out2;
  std::vector<raw::Sample> got_cmd;
  ASSERT_TRUE(eventually([&] {
    for (auto& s : take_all(*cmd)) got_cmd.push_back(s);
    return got_cmd.size() >= kN;
  }, 10s)) << got_cmd.size();
  for (int i = 0; i < kN; ++i) EXPECT_EQ(got_cmd[i].cdr, event_cdr(static_cast<uint64_t>(100 + i))) << i;
  EXPECT_TRUE(take_all(*st).empty()) << "only --topics";
}

TEST(BagCli, ReplayOfADamagedFileExitsOneNamingTheFileAndOffset) {
  // Domain 23. A chunk corrupted in the middle: exit 1, the error names the file and the chunk's offset. A file
  // cut short (no summary): exit 1 pointing at `pbd bag recover`.
  TempDir d("replay_bad");
  const std::string file = d.file("corrupt.mcap");
  {
    mcap::WriterOptions wo = bag::test::RecordingWriter::default_options();
    wo.chunk_size = 256;
    bag::test::RecordingWriter w(file, wo);
    const uint16_t ch = w.topic(bag::test::topic_of("test/x", "test::X"));
    for (int i = 0; i < 200; ++i) w.data(ch, kT0 + i * kMs, bag::test::payload(static_cast<uint32_t>(i), 32));
    w.close();
  }
  const std::string whole = slurp(file);
  uint64_t chunk = 0;
  {
    mcap::Reader r(file);
    const auto& ci = r.summary().chunk_indexes.at(r.summary().chunk_indexes.size() / 2);
    chunk = ci.chunk_start_offset;
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(ci.chunk_start_offset + ci.chunk_length - 10));
    f.put('\x7f');
  }
  auto [rc, out] = sh(std::string(PBD_CLI) + " replay " + file + " --domain 23 --rate 50 --no-clock");
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find(file), std::string::npos) << out;
  EXPECT_NE(out.find(std::to_string(chunk)), std::string::npos) << "the corrupt chunk's offset\n" << out;

  const std::string cut = d.file("cut.mcap");
  std::ofstream(cut, std::ios::binary) << whole.substr(0, whole.size() / 2);
  auto [rc_c, out_c] = sh(std::string(PBD_CLI) + " replay " + cut + " --domain 23 --no-clock");
  EXPECT_EQ(rc_c, 1) << out_c;
  EXPECT_NE(out_c.find("pbd bag recover " + cut), std::string::npos) << out_c;
  auto [rc_u, out_u] = sh(std::string(PBD_CLI) + " replay " + file + " --domain 23 --rate 0");
  EXPECT_NE(rc_u, 0) << out_u;
  EXPECT_NE(out_u.find("--rate"), std::string::npos) << out_u;
}

}  // namespace
}  // namespace pbd::test
