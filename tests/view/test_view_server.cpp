// The live view server on DDS and real sockets (domains 37–40, TCP ports 2001–2004), with Foxglove's own client
// (@foxglove/ws-protocol's FoxgloveClient, `node/client.js`) and omgidl decoder (npm fixture view_npm_install):
//  - every topic is advertised with the recorder's omgidl schema and decoded by Foxglove's decoder field for
//    field; nothing is read until a client subscribes, and the reader goes when the client does;
//  - a client that never reads loses messages (counted) while the DDS consumer, the server's reader and a
//    second client get every sample;
//  - malformed JSON, unknown operations, oversized messages, unknown channels and binary messages get a status
//    and the client stays served; a frame over the WebSocket limit closes only that connection;
//  - `pbd view` end to end: the lab's views (TCP path, demonstrations, streamlines) next to robot/state;
//  - the `view_server` component in a composition (domain 41, port 2005) serves its own process's topics, and a
//    second one on the same port fails its configuration naming the address and port.
#include "../common/host_test_util.hpp"
#include "../common/linear_ds_model.hpp"
#include "../common/mini_ws.hpp"
#include "../common/raw_sample.hpp"

#include <pbd/examples/example_data.hpp>
#include <pbd/composition_loader.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/runtime.hpp>
#include <pbd/topic_traits.hpp>
#include <pbd/view/server.hpp>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <csignal>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

namespace pbd::view {
namespace {

using json = nlohmann::json;
using namespace std::chrono_literals;
using pbd::test::eventually;
using pbd::test::MiniWs;

// ---- helpers ----

using pbd::test::to_raw;

std::shared_ptr<raw::Domain> domain(int id, const std::string& name) {
  return std::make_shared<raw::Domain>(pbd::test::local_composition("view-test", id), "local", name, false);
}

std::string node_status() {
  std::ifstream f(std::string(PBD_VIEW_NODE_DIR) + "/STATUS");
  std::string s;
  std::getline(f, s);
  return s;
}
#define SKIP_WITHOUT_NODE()                                                             \
  do {                                                                                  \
    const std::string st = node_status();                                               \
    if (st != "ok") GTEST_SKIP() << "Foxglove's npm client is not installed: " << st;   \
  } while (0)

/// The node client as a child process; its lines parsed when it ends.
struct NodeClient {
  FILE* p = nullptr;
  explicit NodeClient(const std::string& args) {
    p = ::popen(("cd '" + std::string(PBD_VIEW_NODE_DIR) + "' && exec node client.js " + args + " 2>&1").c_str(), "r");
  }
  /// Waits for it to end; every line (non-JSON lines as {"raw": line}) and its exit code.
  std::pair<int, std::vector<json>> finish() {
    std::string out;
    char buf[4096];
    size_t n;
    while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
    const int st = ::pclose(p);
    std::vector<json> lines;
    std::istringstream in(out);
    std::string line;
    while (std::getline(in, line)) {
      try {
        lines.push_back(json::parse(line));
      } catch (...) {
        lines.push_back({{"raw", line}});
      }
    }
    return {WIFEXITED(st) ? WEXITSTATUS(st) : -1, lines};
  }
};
std::string dump(const std::vector<json>& lines) {
  std::string s;
  for (const auto& l : lines) s += l.dump().substr(0, 400) + "\n";
  return s;
}
const json* event(const std::vector<json>& lines, const std::string& ev, size_t nth = 0) {
  for (const auto& l : lines)
    if (l.value("event", "") == ev && nth-- == 0) return &l;
  return nullptr;
}

/// The channel id of `topic` in an advertise message, 0 if absent.
ChannelId channel_of(const json& adv, const std::string& topic) {
  for (const auto& c : adv["channels"])
    if (c["topic"] == topic) return c["id"].get<ChannelId>();
  return 0;
}

/// Writes ExampleSamples (fill_example_sample: seed 7, source "viewtest") on example/samples.
struct ExamplePublisher {
  std::shared_ptr<raw::Domain> d;
  std::unique_ptr<raw::Writer> w;
  uint64_t seq = 0;
  size_t payload;
  ExamplePublisher(int domain_id, size_t payload_bytes, int depth = 100) : payload(payload_bytes) {
    d = domain(domain_id, "view-test-publisher");
    raw::Qos q;
    q.reliable = true;
    w = d->writer("example/samples", TopicTraits<pbd::msg::ExampleSample>::type_name, false, q, depth);
  }
  bool write() {
    pbd::msg::ExampleSample s;
    pbd::examples::fill_example_sample(s, "viewtest", 7, seq, payload, 1000 + static_cast<int64_t>(seq));
    const bool ok = w->write(to_raw(s));
    if (ok) ++seq;
    return ok;
  }
};

/// Keeps publishing until destroyed (every 10 ms).
struct Ticker {
  std::atomic<bool> stop{false};
  std::thread t;
  explicit Ticker(std::function<void()> f) : t([this, f] {
      while (!stop) {
        f();
        std::this_thread::sleep_for(10ms);
      }
    }) {}
  ~Ticker() {
    stop = true;
    t.join();
  }
};

ServerOptions local_options(uint16_t port) {
  ServerOptions o;
  o.address = "127.0.0.1";
  o.port = port;
  if (std::getenv("PBD_TEST_VERBOSE")) o.log = [](const std::string& l) { std::fprintf(stderr, "%s\n", l.c_str()); };
  return o;
}

// ---- tests ----

TEST(ViewServer, FoxgloveClientDecodesWhatIsAdvertisedAndNothingIsReadUnwatched) {
  SKIP_WITHOUT_NODE();
  ExamplePublisher pub(37, 16);
  raw::Qos q;
  auto widget = pub.d->writer("acme/widget", "acme::Widget", false, q);   // a type this build does not know
  ViewServer server(domain(37, "view-test-server"), local_options(2001));
  ASSERT_TRUE(eventually([&] { return server.stats().core.channels == view_specs().size() + 1; }, 20s));
  std::this_thread::sleep_for(200ms);
  EXPECT_EQ(server.stats().readers, 0u) << "nothing is read before a client subscribes";
  EXPECT_EQ(server.stats().samples, 0u);

  std::mutex mu;
  Ticker tick([&] {
    std::lock_guard<std::mutex> lk(mu);
    pub.write();
  });
  NodeClient client("ws://127.0.0.1:2001 --topic example/samples --count 20 --print 20 --timeout 30");
  ASSERT_TRUE(eventually([&] { return server.stats().readers == 1; }, 20s));
  auto [rc, lines] = client.finish();
  ASSERT_EQ(rc, 0) << dump(lines);

  const json* info = event(lines, "serverInfo");
  ASSERT_TRUE(info) << dump(lines);
  EXPECT_EQ((*info)["name"], "pbd view");
  const json* adv = event(lines, "advertise");
  ASSERT_TRUE(adv);
  bool found = false;
  for (const auto& c : (*adv)["channels"]) {
    EXPECT_NE(c["topic"], "acme/widget") << "no schema: not advertised";
    if (c["topic"] == "example/samples") {
      found = true;
      EXPECT_EQ(c["encoding"], "cdr");
      EXPECT_EQ(c["schemaName"], "pbd::msg::ExampleSample");
      EXPECT_EQ(c["schemaEncoding"], "omgidl");
    }
  }
  EXPECT_TRUE(found) << dump(lines);
  // every message decoded by Foxglove's decoder is the sample written, field for field, in order
  int64_t last = -1;
  size_t decoded = 0;
  for (const auto& l : lines) {
    if (l.value("event", "") != "message") continue;
    const json& m = l["decoded"];
    const uint64_t seq = std::stoull(m["seq"].get<std::string>());   // uint64 as a bigint string
    pbd::msg::ExampleSample want;
    pbd::examples::fill_example_sample(want, "viewtest", 7, seq, 16, 1000 + static_cast<int64_t>(seq));
    EXPECT_EQ(m["source"], "viewtest");
    EXPECT_EQ(m["schema_version"], want.schema_version());
    EXPECT_EQ(m["stamp_ns"], std::to_string(want.stamp_ns()));
    ASSERT_EQ(m["values"].size(), want.values().size());
    for (size_t k = 0; k < want.values().size(); ++k) EXPECT_EQ(m["values"][k].get<double>(), want.values()[k]);
    ASSERT_EQ(m["payload"].size(), 16u);
    for (size_t k = 0; k < 16; ++k) EXPECT_EQ(m["payload"][k].get<int>(), want.payload()[k]);
    EXPECT_GT(static_cast<int64_t>(seq), last);
    last = static_cast<int64_t>(seq);
    ++decoded;
  }
  EXPECT_EQ(decoded, 20u);
  EXPECT_EQ((*event(lines, "done"))["failed"]["example/samples"], 0);
  // the client went: so does the reader
  EXPECT_TRUE(eventually([&] { return server.stats().readers == 0 && server.stats().core.clients == 0; }, 10s));
  (void)widget;
}

TEST(ViewServer, AClientThatNeverReadsDelaysNoneOfTheOthers) {
  SKIP_WITHOUT_NODE();
  constexpr int kSamples = 600;
  constexpr size_t kPayload = 32 * 1024;
  ExamplePublisher pub(38, kPayload, kSamples);
  // the components' own consumer of the topic
  auto consumer_domain = domain(38, "view-test-consumer");
  raw::Qos q;
  q.reliable = true;
  auto consumer = consumer_domain->reader("example/samples", TopicTraits<pbd::msg::ExampleSample>::type_name, false, q,
                                          kSamples);
  ServerOptions o = local_options(2002);
  o.core.queue_messages = 64;
  o.socket_budget_bytes = 256 * 1024;
  o.reader_depth = kSamples;
  ViewServer server(domain(38, "view-test-server"), o);
  ASSERT_TRUE(eventually([&] { return server.stats().core.channels == view_specs().size() + 1; }, 20s));

  MiniWs slow(2002, 4096);   // a small receive buffer, and it will stop reading after subscribing
  ASSERT_TRUE(slow.open()) << slow.response();
  auto adv = slow.next("advertise");
  while (adv && channel_of(*adv, "example/samples") == 0) adv = slow.next("advertise");
  ASSERT_TRUE(adv);
  slow.text(encode_subscribe({{1, channel_of(*adv, "example/samples")}}));
  NodeClient fast("ws://127.0.0.1:2002 --topic example/samples --count " + std::to_string(kSamples) +
                  " --print 0 --timeout 60");
  ASSERT_TRUE(eventually([&] {
    const auto cs = server.client_stats();
    return cs.size() == 2 && cs[0].subscriptions == 1 && cs[1].subscriptions == 1;
  }, 20s));
  ASSERT_TRUE(pub.w->wait_matched(2, 20s));   // the consumer and the server's reader
  for (int i = 0; i < kSamples; ++i) {
    ASSERT_TRUE(pub.write());
    std::this_thread::sleep_for(3ms);
  }
  // the consumer gets every sample
  size_t got = 0;
  raw::Sample s;
  ASSERT_TRUE(eventually([&] {
    while (consumer->take(s)) ++got;
    return got >= static_cast<size_t>(kSamples);
  }, 30s));
  EXPECT_EQ(got, static_cast<size_t>(kSamples));
  // the fast client gets every sample
  auto [rc, lines] = fast.finish();
  ASSERT_EQ(rc, 0) << dump(lines);
  EXPECT_EQ((*event(lines, "done"))["received"]["example/samples"], kSamples);
  // the server took every sample; the slow client lost some, counted, the fast one none
  const ServerStats st = server.stats();
  EXPECT_EQ(st.samples, static_cast<uint64_t>(kSamples));
  const auto cs = server.client_stats();
  ASSERT_GE(cs.size(), 1u);
  const ClientStats& sl = cs[0];
  EXPECT_GT(sl.dropped, 0u);
  EXPECT_EQ(sl.sent + sl.dropped + sl.queued, static_cast<uint64_t>(kSamples))
      << "sent " << sl.sent << " dropped " << sl.dropped << " queued " << sl.queued;
  EXPECT_EQ(st.core.dropped, sl.dropped) << "only the slow client lost messages";
  std::printf("slow client: %llu sent, %llu dropped, %zu queued of %d; fast client: all %d\n",
              static_cast<unsigned long long>(sl.sent), static_cast<unsigned long long>(sl.dropped), sl.queued,
              kSamples, kSamples);
}

TEST(ViewServer, MalformedInputGetsAStatusAndTheClientStaysServed) {
  ExamplePublisher pub(39, 8);
  ServerOptions o = local_options(2003);
  o.max_frame_bytes = 1 << 20;
  ViewServer server(domain(39, "view-test-server"), o);
  ASSERT_TRUE(eventually([&] { return server.stats().core.channels == view_specs().size() + 1; }, 20s));
  std::mutex mu;
  Ticker tick([&] {
    std::lock_guard<std::mutex> lk(mu);
    pub.write();
  });

  {   // without the subprotocol: refused at the handshake
    MiniWs plain(2003, 0, nullptr);
    EXPECT_FALSE(plain.open());
    EXPECT_NE(plain.response().find("400"), std::string::npos) << plain.response();
  }
  MiniWs c(2003);
  ASSERT_TRUE(c.open()) << c.response();
  ASSERT_TRUE(c.next("serverInfo"));
  auto adv = c.next("advertise");
  ASSERT_TRUE(adv);
  const ChannelId ch = channel_of(*adv, "example/samples");
  ASSERT_NE(ch, 0u);
  const std::vector<std::pair<std::string, std::string>> bad = {
      {"{\"op\": \"subscribe\", \"subscriptions\": [", "malformed JSON at byte"},
      {"{\"op\":\"frobnicate\"}", "unknown operation `frobnicate`"},
      {"{\"op\":\"advertise\",\"channels\":[]}", "operation `advertise` is not supported"},
      {encode_subscribe({{1, 4242}}), "channel 4242 is not advertised"},
      {"{\"op\":\"subscribe\",\"subscriptions\":[{\"id\":-5,\"channelId\":1}]}", "not an unsigned 32-bit integer (got -5)"},
      {std::string(200000, ' '), "message of 200000 bytes exceeds the limit of 65536"},
  };
  for (const auto& [msg, reason] : bad) {
    c.text(msg);
    const auto st = c.next("status");
    ASSERT_TRUE(st) << "no status for " << msg.substr(0, 60);
    EXPECT_EQ((*st)["level"], 2);
    EXPECT_NE((*st)["message"].get<std::string>().find(reason), std::string::npos) << (*st)["message"];
  }
  c.send(0x2, std::string("\x01\x00\x00\x00\x00hello", 10));   // a client-publish binary message
  auto st = c.next("status");
  ASSERT_TRUE(st);
  EXPECT_NE((*st)["message"].get<std::string>().find("binary client message (10 bytes, opcode 1)"), std::string::npos);
  EXPECT_EQ(server.client_stats().at(0).refused, bad.size() + 1);

  // still connected and served
  c.text(encode_subscribe({{7, ch}}));
  uint8_t code = 0;
  std::string payload;
  bool data = false;
  for (int i = 0; i < 100 && !data; ++i) {
    ASSERT_TRUE(c.frame(code, payload));
    if (code == 0x2) {
      MessageData m;
      ASSERT_TRUE(decode_message_data(reinterpret_cast<const uint8_t*>(payload.data()), payload.size(), m));
      EXPECT_EQ(m.subscription, 7u);
      data = true;
    }
  }
  EXPECT_TRUE(data);

  // WebSocket-level errors close that connection only (RFC 6455), the server serves the next client:
  // a frame over the limit (1009) and a text frame that is not UTF-8 (1007)
  c.text(std::string(2 << 20, 'x'));
  EXPECT_FALSE(c.next("never"));
  EXPECT_EQ(c.closed_code(), 1009);
  MiniWs utf(2003);
  ASSERT_TRUE(utf.open());
  ASSERT_TRUE(utf.next("serverInfo"));
  utf.text("{\"op\":\"\xff\xfe\"}");
  EXPECT_FALSE(utf.next("never"));
  EXPECT_EQ(utf.closed_code(), 1007);
  MiniWs again(2003);
  ASSERT_TRUE(again.open());
  EXPECT_TRUE(again.next("serverInfo"));
  EXPECT_TRUE(eventually([&] { return server.stats().core.clients == 1; }, 10s));
}

TEST(PbdView, ServesTheLabViewsNextToTheTopics) {
  SKIP_WITHOUT_NODE();
  // the lab's topics, published by the test: robot/state, demos/raw and models/ds (reliable, transient-local)
  auto d = domain(40, "view-test-lab");
  raw::Qos best;
  raw::Qos latched;
  latched.reliable = true;
  latched.transient_local = true;
  auto st_w = d->writer("robot/state", TopicTraits<pbd::msg::RobotState>::type_name, true, best);
  auto demo_w = d->writer("demos/raw", TopicTraits<pbd::msg::Demonstration>::type_name, true, latched, 10);
  auto model_w = d->writer("models/ds", TopicTraits<pbd::msg::DsModel>::type_name, true, latched, 10);
  const Eigen::Vector3d target(0.4, -0.3, 0.25);
  for (int i = 0; i < 3; ++i) {
    pbd::msg::Demonstration m;
    m.dataset("reach");
    m.index(i);
    m.frame("base");
    m.units("m");
    m.dim(3);
    m.length(50);
    for (int k = 0; k < 50; ++k) {
      const double s = 1.0 - k / 49.0;
      m.time_s().push_back(0.02 * k);
      m.positions().push_back(target.x() + 0.3 * s);
      m.positions().push_back(target.y() + (0.1 * i - 0.1) * s);
      m.positions().push_back(target.z() + 0.05 * s);   // three lines into the target: one plane
    }
    ASSERT_TRUE(demo_w->write(to_raw(m)));
  }
  ASSERT_TRUE(model_w->write(to_raw(pbd::lab::to_msg(pbd::test::linear_ds_model("reach", {target.x(), target.y(), target.z()}),
                                                      "reach", 1))));
  uint64_t seq = 0;
  std::mutex mu;
  Ticker tick([&] {
    std::lock_guard<std::mutex> lk(mu);
    pbd::msg::RobotState s;
    s.schema_version(TopicTraits<pbd::msg::RobotState>::schema_version);
    s.robot_id("ur10");
    s.seq(seq);
    s.tcp_pose().position().x(0.7 - 0.001 * static_cast<double>(seq));
    s.tcp_pose().position().z(0.25);
    st_w->write(to_raw(s));
    ++seq;
  });

  const std::string log = ::testing::TempDir() + "pbd_view_cli.log";
  const pid_t pid = ::fork();
  if (pid == 0) {
    FILE* f = std::freopen(log.c_str(), "w", stdout);
    (void)f;
    ::dup2(::fileno(stdout), 2);
    ::execl(PBD_CLI, PBD_CLI, "view", "--domain", "40", "--port", "2004", "--address", "127.0.0.1", nullptr);
    ::_exit(127);
  }
  auto slurp = [&] {
    std::ifstream f(log);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  };
  ASSERT_TRUE(eventually([&] { return slurp().find("serving domain 40 on ws://127.0.0.1:2004") != std::string::npos; }, 20s))
      << slurp();
  NodeClient client("ws://127.0.0.1:2004 --topic robot/state --topic view/tcp_path --topic view/demonstrations "
                    "--topic view/model --topic view/target --count 1 --print 1000 --settle 1 --timeout 40");
  auto [rc, lines] = client.finish();
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ASSERT_EQ(rc, 0) << dump(lines) << slurp();
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << slurp();
  EXPECT_NE(slurp().find("1 clients served"), std::string::npos) << slurp();

  std::map<std::string, json> first;   // the last message of each topic
  for (const auto& l : lines)
    if (l.value("event", "") == "message") first[l["topic"]] = l["decoded"];
  ASSERT_EQ(first.size(), 5u) << dump(lines);
  EXPECT_EQ(first["robot/state"]["robot_id"], "ur10");   // Foxglove's omgidl decoder on the live topic
  const double last_seq = std::stod(first["robot/state"]["seq"].get<std::string>());
  EXPECT_EQ(first["robot/state"]["tcp_pose"]["position"]["x"].get<double>(), 0.7 - 0.001 * last_seq);
  const json& demos = first["view/demonstrations"]["entities"];
  ASSERT_EQ(demos.size(), 3u);   // the transient-local demonstrations, all three
  EXPECT_EQ(demos[1]["id"], "demo/reach/1");
  EXPECT_EQ(demos[1]["lines"][0]["points"].size(), 50u);
  const json& model = first["view/model"]["entities"][0];
  EXPECT_EQ(model["id"], "model/reach");
  EXPECT_EQ(model["lines"].size(), 36u);   // the default 6 x 6 seeds
  for (const auto& l : model["lines"]) {   // each streamline ends at the attractor
    const json& p = l["points"].back();
    EXPECT_NEAR(std::hypot(p["x"].get<double>() - target.x(), p["y"].get<double>() - target.y(), p["z"].get<double>() - target.z()),
                0.0, 5e-3)
        << p.dump() << " " << l["points"].size() << " points";
  }
  EXPECT_EQ(first["view/target"]["entities"][0]["spheres"][0]["pose"]["position"]["x"], target.x());
  EXPECT_EQ(first["view/tcp_path"]["entities"][0]["id"], "tcp_path");
}

TEST(ViewServerComponent, ServesItsProcessesTopicsAndABusyPortIsAConfigurationError) {
  const std::string yaml =
      "name: view_component_test\ndds: { domain: 41, discovery: multicast, lease_announcement_s: 0.5 }\n"
      "machines: { local: { address: 127.0.0.1 } }\nprocesses:\n"
      "  - name: lab\n    machine: local\n    components:\n"
      "      - { type: example_source, name: source, params: { rate_hz: 50 } }\n"
      "      - { type: view_server, name: view, params: { address: 127.0.0.1, port: 2005, stats_period_s: 0 } }\n"
      "  - name: second\n    machine: local\n    components:\n"
      "      - { type: view_server, name: view2, params: { address: 127.0.0.1, port: 2005 } }\n";
  const Composition comp = load_composition_text(yaml, "view_component_test");
  ProcessHost host(comp, "lab", pbd::test::quiet_host_options());
  const StartReport r = host.start();
  ASSERT_TRUE(r.ok) << r.str();
  MiniWs c(2005);
  ASSERT_TRUE(c.open()) << c.response();
  ChannelId ch = 0;
  for (auto adv = c.next("advertise"); adv && !ch; adv = ch ? adv : c.next("advertise")) ch = channel_of(*adv, "example/samples");
  ASSERT_NE(ch, 0u) << "the topic of its own process is advertised";
  c.text(encode_subscribe({{3, ch}}));
  uint8_t code = 0;
  std::string payload;
  bool data = false;
  for (int i = 0; i < 100 && !data; ++i) {
    ASSERT_TRUE(c.frame(code, payload));
    data = code == 0x2;
  }
  EXPECT_TRUE(data);

  ProcessHost second(comp, "second", pbd::test::quiet_host_options());
  const StartReport r2 = second.start();
  EXPECT_FALSE(r2.ok);
  EXPECT_NE(r2.str().find("cannot listen on 127.0.0.1:2005"), std::string::npos) << r2.str();
  second.shutdown();
  host.shutdown();
}

}  // namespace
}  // namespace pbd::view
