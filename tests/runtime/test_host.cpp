// The process host: data flow, lifecycle enforcement, errors, durability, heartbeats, discovery, plugins.
#include "test_components.hpp"

#include <pbd/examples/example_sink.hpp>
#include <pbd/examples/example_source.hpp>

#include <gtest/gtest.h>

#include <unistd.h>

#include <fstream>
#include <sstream>

namespace pbd::test {
namespace {

std::string read_file(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

const ComponentStatusView* find_status(const std::vector<ComponentStatusView>& v, const std::string& name) {
  for (const auto& s : v) {
    if (s.name == name) {
      return &s;
    }
  }
  return nullptr;
}

TEST(Host, SourceToSinkInOneParticipant) {
  const std::string report = ::testing::TempDir() + "pbd_runtime_sink_report.yaml";
  std::remove(report.c_str());
  auto comp = make_composition(
      110, {make_process("p", {make_instance("example_sink", "sink",
                                             {{"expected_count", int64_t{200}}, {"seed", int64_t{7}},
                                              {"expected_source", std::string("src")}, {"report", report}}),
                               make_instance("example_source", "source",
                                             {{"rate_hz", 1000.0}, {"count", int64_t{200}}, {"seed", int64_t{7}},
                                              {"source", std::string("src")}, {"payload_bytes", int64_t{1000}},
                                              {"wait_for_readers", int64_t{1}}})})});
  ProcessHost host(comp, "p", quiet_options());
  ASSERT_TRUE(host.start().ok);
  auto* sink = dynamic_cast<examples::ExampleSink*>(host.component("sink"));
  ASSERT_NE(sink, nullptr);
  ASSERT_TRUE(wait_until([&] { return sink->summary().complete; })) << sink->summary().ok;
  const auto s = sink->summary();
  EXPECT_EQ(s.ok, 200u);
  EXPECT_EQ(s.bad, 0u);
  EXPECT_EQ(s.duplicates, 0u);
  // The sink may complete before the source's write() of the last sample has returned and counted it.
  EXPECT_TRUE(wait_until([&] { return find_status(host.status(), "source")->samples_out == 200u; }));
  EXPECT_EQ(find_status(host.status(), "sink")->samples_in, 200u);
  host.shutdown();
  const std::string text = read_file(report);
  EXPECT_NE(text.find("complete: true"), std::string::npos) << text;
  EXPECT_NE(text.find("ok: 200"), std::string::npos) << text;
  EXPECT_NE(text.find("missing: 0"), std::string::npos) << text;
}

TEST(Host, SinkDetectsAWrongSeed) {
  auto clock = std::make_shared<FakeClock>();
  auto comp = make_composition(
      111, {make_process("p", {make_instance("example_sink", "sink", {{"expected_count", int64_t{5}}, {"seed", int64_t{2}}}),
                               make_instance("example_source", "source", {{"count", int64_t{5}}, {"seed", int64_t{3}}})})});
  auto opts = quiet_options();
  opts.clock = clock;
  opts.min_level = Logger::Level::Error;
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  auto* source = dynamic_cast<examples::ExampleSource*>(host.component("source"));
  auto* sink = dynamic_cast<examples::ExampleSink*>(host.component("sink"));
  ASSERT_TRUE(wait_until([&] { return source->matched() == 1 && sink->matched() == 1; }));
  clock->advance(std::chrono::seconds(1));
  ASSERT_TRUE(wait_until([&] { return sink->summary().received == 5; })) << sink->summary().received;
  auto s = sink->summary();
  EXPECT_EQ(s.bad, 5u) << "received " << s.received << " ok " << s.ok;
  EXPECT_EQ(s.missing, 5u);
  EXPECT_NE(s.first_bad.find("seq 0: values[0]"), std::string::npos) << s.first_bad;
}

TEST(Lifecycle, WritesAndInputsAreRefusedUnlessActive) {
  auto comp = make_composition(112, {make_process("p", {make_instance("test_talker", "talker"),
                                                        make_instance("test_probe", "probe")})});
  ProcessHost host(comp, "p", quiet_options());
  auto* talker = dynamic_cast<TestTalker*>(host.component("talker"));
  auto* probe = dynamic_cast<TestProbe*>(host.component("probe"));
  EXPECT_EQ(probe->write_now(1), WriteResult::NotActive);    // unconfigured
  EXPECT_EQ(talker->say(1), WriteResult::NotActive);         // when_inactive, but not even configured

  ASSERT_TRUE(host.configure_all().ok);
  EXPECT_EQ(probe->write_now(2), WriteResult::NotActive);    // inactive
  EXPECT_EQ(talker->latch(2), WriteResult::NotActive);       // inactive, not declared when_inactive
  EXPECT_EQ(talker->say(2), WriteResult::Ok);                // declared when_inactive
  EXPECT_EQ(talker->say(3), WriteResult::Ok);
  // The probe has never been active: its input is not announced yet (no writer matches it), so nothing
  // reaches it, nothing is taken and refused, and nothing is replayed on activation.
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(probe->in_matched(), 0);
  EXPECT_EQ(probe->refused_in(), 0u);

  ASSERT_TRUE(host.activate_all().ok);
  ASSERT_TRUE(wait_until([&] { return probe->in_matched() == 1; }));
  EXPECT_EQ(probe->write_now(4), WriteResult::Ok);
  EXPECT_EQ(talker->say(5), WriteResult::Ok);
  ASSERT_TRUE(wait_until([&] { return probe->seqs().size() == 1; }));
  EXPECT_EQ(probe->seqs()[0], 5u);

  host.deactivate_all();
  EXPECT_EQ(probe->write_now(6), WriteResult::NotActive);
  EXPECT_EQ(talker->say(6), WriteResult::Ok);                // when_inactive: the talker still says
  EXPECT_EQ(talker->say(7), WriteResult::Ok);
  ASSERT_TRUE(wait_until([&] { return probe->refused_in() == 2; }));   // volatile: taken and counted
  const auto st = host.status();
  EXPECT_EQ(find_status(st, "probe")->state, LifecycleState::Inactive);
  EXPECT_EQ(find_status(st, "probe")->samples_refused, 2u);
  EXPECT_EQ(find_status(st, "probe")->writes_refused, 3u);
  EXPECT_EQ(find_status(st, "talker")->writes_refused, 2u);

  ASSERT_TRUE(host.activate_all().ok);
  EXPECT_EQ(talker->say(8), WriteResult::Ok);
  ASSERT_TRUE(wait_until([&] { return probe->seqs().size() == 2; }));
  EXPECT_EQ(probe->seqs(), (std::vector<uint64_t>{5, 8}));   // the refused samples are not replayed
}

// idl/README.md: writers set schema_version. The runtime stamps TopicTraits<T>::schema_version into the
// serialized sample when the sample says 0 (the caller's sample is const and stays untouched); a reader
// drops and counts a sample of any other version (its layout differs: it is never misread).
TEST(Host, WriterStampsSchemaVersionAndReadersDropOtherVersions) {
  auto comp = make_composition(131, {make_process("p", {make_instance("test_talker", "talker"),
                                                        make_instance("test_probe", "probe")})});
  ProcessHost host(comp, "p", quiet_options());
  auto* talker = dynamic_cast<TestTalker*>(host.component("talker"));
  auto* probe = dynamic_cast<TestProbe*>(host.component("probe"));
  ASSERT_TRUE(host.start().ok);
  EXPECT_EQ(talker->say_with_version(1, 0), WriteResult::Ok);
  EXPECT_EQ(talker->say_with_version(2, 7), WriteResult::Ok);   // a version this build cannot read
  EXPECT_EQ(talker->say_with_version(3, 0), WriteResult::Ok);
  ASSERT_TRUE(wait_until([&] { return probe->seqs().size() == 2; }));
  static_assert(TopicTraits<msg::ExampleSample>::schema_version != 0, "the test needs a non-zero version");
  EXPECT_EQ(probe->seqs(), (std::vector<uint64_t>{1, 3}));
  for (uint16_t v : probe->versions()) {
    EXPECT_EQ(v, TopicTraits<msg::ExampleSample>::schema_version);
  }
  EXPECT_EQ(find_status(host.status(), "probe")->samples_dropped, 1u);
}

TEST(Lifecycle, ActivationIsAllOrNothing) {
  auto comp = make_composition(113, {make_process("p", {make_instance("example_sink", "sink"),
                                                        make_instance("test_probe", "bad", {{"fail_activate", true}}),
                                                        make_instance("example_source", "source")})});
  auto opts = quiet_options();
  opts.min_level = Logger::Level::Error;
  std::vector<std::string> lines;
  std::mutex m;
  opts.log_sink = [&](Logger::Level level, const std::string& prefix, const std::string& msg) {
    std::lock_guard<std::mutex> lock(m);
    lines.push_back(prefix + " " + to_string(level) + ": " + msg);
  };
  auto& bad = comp.processes[0];
  bad.on_component_error = ErrorPolicy::Stay;   // this test is about start(), not recovery
  ProcessHost host(comp, "p", opts);
  const StartReport r = host.start();
  EXPECT_FALSE(r.ok);
  ASSERT_EQ(r.failures.size(), 1u);
  EXPECT_NE(r.failures[0].find("component `bad` (test_probe): activate failed: on_activate: activation refused"),
            std::string::npos)
      << r.str();
  const auto st = host.status();
  EXPECT_EQ(find_status(st, "sink")->state, LifecycleState::Inactive);   // activated, then deactivated again
  EXPECT_EQ(find_status(st, "bad")->state, LifecycleState::Error);
  EXPECT_EQ(find_status(st, "source")->state, LifecycleState::Inactive); // never activated
  bool logged = false;
  for (const auto& l : lines) {
    logged = logged || l.rfind("[p/bad] error: on_activate: activation refused", 0) == 0;
  }
  EXPECT_TRUE(logged);
}

TEST(Lifecycle, ExceptionInACallbackIsolatesTheComponentUnderStayPolicy) {
  auto comp = make_composition(
      114, {make_process("p", {make_instance("test_probe", "fragile", {{"throw_at", int64_t{3}}}),
                               make_instance("example_sink", "sink", {{"expected_count", int64_t{10}}}),
                               make_instance("example_source", "source",
                                             {{"rate_hz", 200.0}, {"count", int64_t{10}}, {"wait_for_readers", int64_t{2}}})})});
  comp.processes[0].on_component_error = ErrorPolicy::Stay;
  auto opts = quiet_options();
  opts.min_level = Logger::Level::Error;
  opts.log_sink = [](Logger::Level, const std::string&, const std::string&) {};
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  auto* sink = dynamic_cast<examples::ExampleSink*>(host.component("sink"));
  ASSERT_TRUE(wait_until([&] { return sink->summary().complete; }));
  const auto st = host.status();
  const auto* fragile = find_status(st, "fragile");
  EXPECT_EQ(fragile->state, LifecycleState::Error);
  EXPECT_NE(fragile->reason.find("probe refuses seq 3"), std::string::npos) << fragile->reason;
  EXPECT_EQ(fragile->errors, 1u);
  EXPECT_EQ(fragile->samples_in, 4u);          // 0..3; later samples are refused
  EXPECT_TRUE(host.any_error());
  EXPECT_EQ(find_status(st, "sink")->state, LifecycleState::Active);
}

TEST(Durability, LateJoinerGetsTheLatchedSampleOnActivation) {
  auto comp = make_composition(115, {make_process("early", {make_instance("test_talker", "talker")}),
                                     make_process("late", {make_instance("test_probe", "probe")})});
  ProcessHost early(comp, "early", quiet_options());
  ASSERT_TRUE(early.start().ok);
  auto* talker = dynamic_cast<TestTalker*>(early.component("talker"));
  ASSERT_EQ(talker->latch(7), WriteResult::Ok);
  ASSERT_EQ(talker->latch(8), WriteResult::Ok);   // keep-last 1: only this one is kept

  ProcessHost late(comp, "late", quiet_options());   // another participant, created afterwards
  auto* probe = dynamic_cast<TestProbe*>(late.component("probe"));
  // Not active yet: its latched input is not even announced, nothing reaches it before activation:
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(probe->latched_seqs().empty());
  ASSERT_TRUE(late.start().ok);
  ASSERT_TRUE(wait_until([&] { return !probe->latched_seqs().empty(); }));
  EXPECT_EQ(probe->latched_seqs(), std::vector<uint64_t>{8});
}

// A reliable keep-all stream loses nothing at start-up: the consumer's reader is announced (and so matched by
// the writer, which `wait_for_readers` waits for) only once its component is active. Before, the reader existed
// from the host's construction: a writer that had matched it sent samples that the not yet configured sink's
// input took and refused, lost for good (the flaky Faults.KilledProcessIsRestartedWhileOthersKeepExchanging:
// seq 0 missing when the consumer process was slow to activate). Here the window is stretched to 300 ms.
TEST(Host, ReliableStreamLosesNothingWhileTheConsumerIsStillStarting) {
  const std::string report = ::testing::TempDir() + "pbd_runtime_starting_sink_report.yaml";
  std::remove(report.c_str());
  auto comp = make_composition(
      149, {make_process("producer", {make_instance("example_source", "source",
                                                    {{"rate_hz", 500.0}, {"count", int64_t{100}}, {"seed", int64_t{5}},
                                                     {"wait_for_readers", int64_t{1}}})}),
            make_process("consumer", {make_instance("example_sink", "sink",
                                                    {{"expected_count", int64_t{100}}, {"seed", int64_t{5}},
                                                     {"expected_source", std::string("source")},
                                                     {"report", report}})})});
  ProcessHost producer(comp, "producer", quiet_options());
  ASSERT_TRUE(producer.start().ok);
  auto* source = dynamic_cast<examples::ExampleSource*>(producer.component("source"));
  ASSERT_NE(source, nullptr);

  ProcessHost consumer(comp, "consumer", quiet_options());   // constructed (readers exist), not started yet
  auto* sink = dynamic_cast<examples::ExampleSink*>(consumer.component("sink"));
  ASSERT_NE(sink, nullptr);
  std::this_thread::sleep_for(std::chrono::milliseconds(300));   // discovery has had time to match
  EXPECT_EQ(source->matched(), 0) << "the reader of a component that is not active is announced";
  EXPECT_EQ(find_status(consumer.status(), "sink")->samples_refused, 0u);

  ASSERT_TRUE(consumer.configure_all().ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));   // configured, not active: still not announced
  EXPECT_EQ(source->matched(), 0);
  ASSERT_TRUE(consumer.activate_all().ok);
  EXPECT_TRUE(wait_until([&] { return sink->summary().complete; }))
      << "ok " << sink->summary().ok << ", missing " << sink->summary().missing << ", refused "
      << find_status(consumer.status(), "sink")->samples_refused;
  const auto s = sink->summary();
  EXPECT_EQ(s.ok, 100u);
  EXPECT_EQ(s.duplicates, 0u);
  EXPECT_EQ(s.bad, 0u);
  EXPECT_EQ(find_status(consumer.status(), "sink")->samples_refused, 0u);
  consumer.shutdown();
  producer.shutdown();
}

TEST(Heartbeat, StatusCarriesStateCountersAndIdentity) {
  auto comp = make_composition(
      116, {make_process("work", {make_instance("example_sink", "sink", {{"expected_count", int64_t{5}}}),
                                  make_instance("example_source", "source",
                                                {{"rate_hz", 500.0}, {"count", int64_t{5}}, {"wait_for_readers", int64_t{1}}})}),
            make_process("monitor", {make_instance("test_status_probe", "status")})});
  ProcessHost monitor(comp, "monitor", quiet_options());
  ASSERT_TRUE(monitor.configure_all().ok);   // its input is declared when_inactive
  auto* status = dynamic_cast<StatusProbe*>(monitor.component("status"));
  ProcessHost work(comp, "work", quiet_options());
  ASSERT_TRUE(work.start().ok);
  auto* sink = dynamic_cast<examples::ExampleSink*>(work.component("sink"));
  ASSERT_TRUE(wait_until([&] { return sink->summary().complete; }));
  msg::ComponentHeartbeat s;
  ASSERT_TRUE(wait_until([&] { return status->get("sink", s) && s.samples_in() == 5; })) << s.samples_in();
  EXPECT_EQ(s.component_type(), "example_sink");
  EXPECT_EQ(s.process(), "work");
  EXPECT_EQ(s.machine(), "local");
  EXPECT_EQ(s.pid(), static_cast<int32_t>(::getpid()));
  EXPECT_EQ(s.state(), msg::LIFECYCLE_ACTIVE);
  EXPECT_EQ(s.schema_version(), msg::ComponentHeartbeat_SCHEMA_VERSION);
  EXPECT_GT(s.stamp_ns(), 0);
  ASSERT_TRUE(wait_until([&] { return status->get("source", s) && s.samples_out() == 5; }));
  work.shutdown();
  ASSERT_TRUE(wait_until([&] { return status->get("sink", s) && s.state() == msg::LIFECYCLE_FINALIZED; }));
}

TEST(Host, ConfigErrorsNameComponentTypeAndParameter) {
  auto comp = make_composition(117, {make_process("p", {make_instance("no_such_type", "x"),
                                                        make_instance("example_sink", "sink", {{"expected", int64_t{3}}})})});
  try {
    ProcessHost host(comp, "p", quiet_options());
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("component `x`: unknown component type `no_such_type` (known types: "), std::string::npos) << m;
    EXPECT_NE(m.find("component `sink` (example_sink): unknown parameter `expected` (parameters: expected_count"),
              std::string::npos)
        << m;
  }
  auto bad_kind = make_composition(117, {make_process("p", {make_instance("example_source", "s", {{"count", std::string("ten")}})})});
  EXPECT_THROW(ProcessHost(bad_kind, "p", quiet_options()), ConfigError);
  EXPECT_THROW(ProcessHost(bad_kind, "nope", quiet_options()), ConfigError);
}

TEST(Host, PluginComponentRunsInTheHost) {
  auto comp = make_composition(
      118, {make_process("p", {make_instance("test_probe", "probe", {}, {{"in", "plugin/echo"}}),
                               make_instance("test_plugin_echo", "echo", {{"tag", std::string("echoed")}}),
                               make_instance("example_source", "source", {{"rate_hz", 500.0}, {"count", int64_t{5}}})})});
  comp.plugins.push_back(PBD_TEST_PLUGIN);
  ProcessHost host(comp, "p", quiet_options());
  std::this_thread::sleep_for(std::chrono::milliseconds(300));   // local matching is asynchronous in Fast DDS
  ASSERT_TRUE(host.start().ok);
  auto* probe = dynamic_cast<TestProbe*>(host.component("probe"));
  ASSERT_TRUE(wait_until([&] { return probe->seqs().size() == 5; }));
  EXPECT_EQ(probe->seqs(), (std::vector<uint64_t>{0, 1, 2, 3, 4}));
}

TEST(Host, XmlProfilesOverridePortQos) {
  auto comp = make_composition(
      121, {make_process("p", {make_instance("example_sink", "sink", {{"expected_count", int64_t{300}}}),
                               make_instance("example_source", "source",
                                             {{"rate_hz", 5000.0}, {"count", int64_t{300}}, {"wait_for_readers", int64_t{1}}})})});
  comp.dds.qos_file = PBD_QOS_FILE;
  comp.processes[0].components[0].qos_profiles["in"] = "pbd.event_deep.reader";
  comp.processes[0].components[1].qos_profiles["out"] = "pbd.event_deep.writer";
  {
    ProcessHost host(comp, "p", quiet_options());
    ASSERT_TRUE(host.start().ok);
    auto* sink = dynamic_cast<examples::ExampleSink*>(host.component("sink"));
    EXPECT_TRUE(wait_until([&] { return sink->summary().complete; }));
  }
  comp.processes[0].components[0].qos_profiles["in"] = "pbd.no_such.reader";
  try {
    ProcessHost host(comp, "p", quiet_options());
    FAIL() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("component `sink` port `in`: no data reader profile `pbd.no_such.reader`"),
              std::string::npos)
        << e.what();
  }
  auto broken = comp;
  broken.dds.qos_file = "/nonexistent/qos.xml";
  EXPECT_THROW(make_participant_qos(broken, "local"), ConfigError);
}

TEST(Discovery, UnicastBetweenTwoParticipants) {
  auto comp = make_composition(
      119, {make_process("a", {make_instance("example_source", "source",
                                             {{"rate_hz", 50.0}, {"count", int64_t{20}}, {"wait_for_readers", int64_t{1}}})}),
            make_process("b", {make_instance("example_sink", "sink", {{"expected_count", int64_t{20}}})})});
  comp.dds.discovery = DiscoveryMode::Unicast;
  const auto qos = make_participant_qos(comp, "local");
  EXPECT_FALSE(qos.wire_protocol().builtin.initialPeersList.empty());
  EXPECT_EQ(qos.wire_protocol().builtin.metatrafficUnicastLocatorList.size(), 1u);
  EXPECT_TRUE(qos.wire_protocol().builtin.metatrafficMulticastLocatorList.empty());
  ProcessHost b(comp, "b", quiet_options());
  ASSERT_TRUE(b.start().ok);
  ProcessHost a(comp, "a", quiet_options());
  ASSERT_TRUE(a.start().ok);
  auto* sink = dynamic_cast<examples::ExampleSink*>(b.component("sink"));
  EXPECT_TRUE(wait_until([&] { return sink->summary().complete; }, std::chrono::seconds(15))) << sink->summary().ok;
}

TEST(Discovery, ServerModeIsAClientOfTheDefaultServerPrefix) {
  auto comp = make_composition(120, {});
  comp.dds.discovery = DiscoveryMode::Server;
  comp.dds.server_machine = "local";
  comp.dds.server_port = 11999;
  const auto qos = make_participant_qos(comp, "local");
  const auto& d = qos.wire_protocol().builtin.discovery_config;
  EXPECT_EQ(d.discoveryProtocol, eprosima::fastrtps::rtps::DiscoveryProtocol_t::CLIENT);
  ASSERT_EQ(d.m_DiscoveryServers.size(), 1u);
  std::ostringstream prefix;
  prefix << d.m_DiscoveryServers.front().guidPrefix;
  EXPECT_EQ(prefix.str(), "44.53.00.5f.45.50.52.4f.53.49.4d.41");
  EXPECT_EQ(d.m_DiscoveryServers.front().metatrafficUnicastLocatorList.begin()->port, 11999u);
  EXPECT_EQ(make_participant_qos(comp, "local", "cli", true).wire_protocol().builtin.discovery_config.discoveryProtocol,
            eprosima::fastrtps::rtps::DiscoveryProtocol_t::SUPER_CLIENT);
  EXPECT_DOUBLE_EQ(d.leaseDuration_announcementperiod.to_ns() * 1e-9, 0.5);
}

}  // namespace
}  // namespace pbd::test
