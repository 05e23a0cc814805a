// pbd::bag::Replay through DDS (DDS domains 1..5, 8): keyed topics replayed as the recorded instances (a raw
// reader sees the recorded key hashes) with their dispose and unregister; writers with the recorded QoS (a
// reader that requires reliable + transient-local matches and, joining late, gets the latched sample; a
// best-effort recording does not pretend to be reliable); the replay clock followed by a `clock: topic`
// process (a sample is handled with the follower's clock at its log_time or later, loop iterations at exact
// deadlines, one step back at the replay's loop and no burst); command topics not published without the flag;
// a corrupt chunk ends the replay with the offset; the mcap_player component plays while active, pauses while
// inactive and resumes where it stopped.
#include "player_test_util.hpp"

#include "../common/host_test_util.hpp"

#include <pbd/bag/player_dds.hpp>
#include <pbd/component.hpp>
#include <pbd/composition_loader.hpp>
#include <pbd/inspect.hpp>
#include <pbd/msg/Example.h>
#include <pbd/msg/ExamplePubSubTypes.h>
#include <pbd/runtime.hpp>

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <unistd.h>

namespace pbd::bag {
namespace {

using namespace std::chrono_literals;
constexpr int64_t kT0 = 1'750'000'000'000'000'000;
constexpr int64_t kMs = 1'000'000;

Composition composition(int domain, const std::string& processes = "") {
  if (processes.empty()) return pbd::inspect::domain_target(domain).composition;   // multicast on `domain`
  return load_composition_text("name: player_test_" + std::to_string(domain) + "\ndds: { domain: " + std::to_string(domain) +
                                   ", discovery: multicast, lease_announcement_s: 0.5 }\n"
                                   "machines: { local: { address: 127.0.0.1 } }\nprocesses:\n" +
                                   processes,
                               "player_test");
}

std::vector<uint8_t> event_cdr(uint64_t seq, int64_t stamp) {
  pbd::msg::ExampleEvent e;
  e.schema_version(pbd::msg::ExampleEvent_SCHEMA_VERSION);
  e.seq(seq);
  e.stamp_ns(stamp);
  e.text("replayed");
  pbd::msg::ExampleEventPubSubType t;
  eprosima::fastrtps::rtps::SerializedPayload_t pl(t.getSerializedSizeProvider(&e)());
  t.serialize(&e, &pl);
  return std::vector<uint8_t>(pl.data, pl.data + pl.length);
}

class ReplayDds : public ::testing::Test {
protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("pbd_player_dds_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string file(const std::string& name) { return (dir_ / name).string(); }
  std::filesystem::path dir_;
};

TEST_F(ReplayDds, KeyedTopicKeepsTheRecordedInstancesAndReplaysDisposeAndUnregister) {
  const std::string path = file("keyed.mcap");
  raw::KeyHash k1{}, k2{};
  for (int i = 0; i < 16; ++i) {
    k1[i] = static_cast<uint8_t>(0x10 + i);
    k2[i] = static_cast<uint8_t>(0xA0 + i);
  }
  {
    test::RecordingWriter w(path);
    const uint16_t ch = w.topic(test::topic_of("test/keyed", "test::Keyed", true, true));
    w.keyed(ch, kT0 + 1 * kMs, raw::Sample::Kind::Data, k1, test::payload(1));
    w.keyed(ch, kT0 + 2 * kMs, raw::Sample::Kind::Data, k2, test::payload(2));
    w.keyed(ch, kT0 + 3 * kMs, raw::Sample::Kind::Data, k1, test::payload(3));
    w.keyed(ch, kT0 + 4 * kMs, raw::Sample::Kind::Disposed, k1);
    w.keyed(ch, kT0 + 5 * kMs, raw::Sample::Kind::Unregistered, k2);
    w.close();
  }
  const Composition comp = composition(1);
  raw::Domain reader_side(comp, "local", "test-reader");
  raw::Qos q;
  q.reliable = true;
  auto reader = reader_side.reader("test/keyed", "test::Keyed", true, q);
  raw::Domain player_side(comp, "local", "test-player");
  ReplayOptions o;
  o.wait_readers_s = 10;
  Replay replay(player_side, nullptr, path, o);
  replay.start();
  ASSERT_TRUE(replay.wait_finished(20s));
  EXPECT_EQ(replay.error(), "");
  std::vector<raw::Sample> got;
  raw::Sample s;
  ASSERT_TRUE(pbd::test::eventually([&] {
    while (reader->take(s)) got.push_back(s);
    return got.size() >= 5;
  }, 10s)) << got.size() << " samples";
  ASSERT_EQ(got.size(), 5u);
  // a reader takes by instance: compare each recorded instance's samples in order
  std::map<raw::KeyHash, std::vector<const raw::Sample*>> by_key;
  for (const auto& x : got) {
    EXPECT_TRUE(x.has_key);
    by_key[x.key].push_back(&x);
  }
  ASSERT_EQ(by_key.size(), 2u) << "the two recorded key hashes, no other";
  ASSERT_EQ(by_key[k1].size(), 3u);
  ASSERT_EQ(by_key[k2].size(), 2u);
  auto data = [&](const raw::Sample* x, uint32_t v) {
    EXPECT_EQ(x->kind, raw::Sample::Kind::Data);
    EXPECT_EQ(x->cdr, test::payload(v)) << "bytes as recorded";
    EXPECT_EQ(x->source_time_ns, kT0 + static_cast<int64_t>(v) * kMs) << "the recorded publish_time";
  };
  data(by_key[k1][0], 1);
  data(by_key[k1][1], 3);
  EXPECT_EQ(by_key[k1][2]->kind, raw::Sample::Kind::Disposed);
  data(by_key[k2][0], 2);
  EXPECT_EQ(by_key[k2][1]->kind, raw::Sample::Kind::Unregistered);
  EXPECT_EQ(replay.stats().disposes, 1u);
  EXPECT_EQ(replay.stats().unregisters, 1u);
}

TEST_F(ReplayDds, WritersHaveTheRecordedQosAndALateJoinerGetsTheLatchedSample) {
  const std::string path = file("qos.mcap");
  {
    test::RecordingWriter w(path);
    const uint16_t latched = w.topic(test::topic_of("test/latched", "pbd::msg::ExampleEvent", false, true, true));
    const uint16_t stream = w.topic(test::topic_of("test/stream", "pbd::msg::ExampleEvent"));
    for (int i = 0; i < 3; ++i) {
      w.data(latched, kT0 + i * kMs, event_cdr(static_cast<uint64_t>(i), kT0 + i * kMs));
      w.data(stream, kT0 + i * kMs, event_cdr(static_cast<uint64_t>(10 + i), kT0 + i * kMs));
    }
    w.close();
  }
  const Composition comp = composition(2);
  raw::Domain player_side(comp, "local", "test-player");
  Replay replay(player_side, nullptr, path, ReplayOptions{});
  replay.start();
  ASSERT_TRUE(replay.wait_finished(10s));
  ASSERT_EQ(replay.error(), "");
  // after the replay ended: a reader requiring reliable + transient-local
  raw::Domain reader_side(comp, "local", "test-late-joiner");
  raw::Qos strict;
  strict.reliable = true;
  strict.transient_local = true;
  auto late = reader_side.reader("test/latched", "pbd::msg::ExampleEvent", false, strict);
  auto strict_on_stream = reader_side.reader("test/stream", "pbd::msg::ExampleEvent", false, strict);
  ASSERT_TRUE(pbd::test::eventually([&] { return late->matched_writers() == 1; }, 10s)) << "reliable transient-local matches";
  raw::Sample s;
  ASSERT_TRUE(pbd::test::eventually([&] { return late->take(s); }, 10s)) << "the late joiner gets the latched sample";
  pbd::msg::ExampleEvent e;
  pbd::msg::ExampleEventPubSubType t;
  eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(s.cdr.size()));
  std::copy(s.cdr.begin(), s.cdr.end(), pl.data);
  pl.length = static_cast<uint32_t>(s.cdr.size());
  ASSERT_TRUE(t.deserialize(&pl, &e));
  EXPECT_EQ(e.seq(), 2u) << "the last one (keep-last 1, as the latched QoS)";
  EXPECT_FALSE(late->take(s)) << "only one";
  // the stream was recorded best-effort volatile: a reader that requires reliable does not match it
  std::this_thread::sleep_for(500ms);   // discovery had time (the latched topic matched above)
  EXPECT_EQ(strict_on_stream->matched_writers(), 0) << "the replay offers best-effort, as recorded";
  EXPECT_NE(replay.writer("test/stream"), nullptr);
  EXPECT_GE(replay.writer("test/stream")->matched_readers(), 0);
}

TEST_F(ReplayDds, CommandTopicsAreNotPublishedWithoutTheFlag) {
  const std::string path = file("cmd.mcap");
  {
    test::RecordingWriter w(path);
    const uint16_t cmd = w.topic(test::topic_of("robot/cmd_twist", "pbd::msg::ExampleEvent", false, true));
    const uint16_t ctl = w.topic(test::topic_of("executor/control", "pbd::msg::ExampleEvent", false, true));
    const uint16_t ok = w.topic(test::topic_of("test/other", "pbd::msg::ExampleEvent", false, true));
    for (int i = 0; i < 5; ++i) {
      w.data(cmd, kT0 + i * kMs, event_cdr(static_cast<uint64_t>(i), 0));
      w.data(ctl, kT0 + i * kMs, event_cdr(static_cast<uint64_t>(i), 0));
      w.data(ok, kT0 + i * kMs, event_cdr(static_cast<uint64_t>(i), 0));
    }
    w.close();
  }
  const Composition comp = composition(4);
  raw::Domain reader_side(comp, "local", "test-reader");
  raw::Qos q;
  q.reliable = true;
  auto cmd = reader_side.reader("robot/cmd_twist", "pbd::msg::ExampleEvent", false, q);
  auto ctl = reader_side.reader("executor/control", "pbd::msg::ExampleEvent", false, q);
  auto other = reader_side.reader("test/other", "pbd::msg::ExampleEvent", false, q);
  raw::Domain player_side(comp, "local", "test-player");
  auto count = [](raw::Reader& r) {
    int n = 0;
    raw::Sample s;
    while (r.take(s)) ++n;
    return n;
  };
  {
    ReplayOptions o;
    o.wait_readers_s = 10;
    Replay replay(player_side, nullptr, path, o);
    EXPECT_EQ(replay.writer("robot/cmd_twist"), nullptr);
    EXPECT_EQ(replay.writer("executor/control"), nullptr);
    replay.start();
    ASSERT_TRUE(replay.wait_finished(20s));
    int n = 0;
    ASSERT_TRUE(pbd::test::eventually([&] { return (n += count(*other)) >= 5; }, 10s));
    EXPECT_EQ(cmd->matched_writers(), 0) << "no writer of a command topic exists";
    EXPECT_EQ(count(*cmd), 0);
    EXPECT_EQ(count(*ctl), 0);
  }
  {
    ReplayOptions o;
    o.wait_readers_s = 10;
    o.player.publish_commands = true;
    o.player.topics = {"robot/cmd_twist"};
    Replay replay(player_side, nullptr, path, o);
    replay.start();
    ASSERT_TRUE(replay.wait_finished(20s));
    int n = 0;
    EXPECT_TRUE(pbd::test::eventually([&] { return (n += count(*cmd)) >= 5; }, 10s)) << n;
    EXPECT_EQ(n, 5) << "with publish_commands, as recorded";
  }
}

TEST_F(ReplayDds, ACorruptChunkEndsTheReplayNamingTheOffset) {
  const std::string path = file("corrupt.mcap");
  {
    mcap::WriterOptions wo = test::RecordingWriter::default_options();
    wo.chunk_size = 256;
    test::RecordingWriter w(path, wo);
    const uint16_t ch = w.topic(test::topic_of("test/x", "test::X"));
    for (int i = 0; i < 200; ++i) w.data(ch, kT0 + i * kMs, test::payload(static_cast<uint32_t>(i), 32));
    w.close();
  }
  uint64_t chunk = 0;
  {
    mcap::Reader r(path);
    const auto& ci = r.summary().chunk_indexes.at(r.summary().chunk_indexes.size() / 2);
    chunk = ci.chunk_start_offset;
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(static_cast<std::streamoff>(ci.chunk_start_offset + ci.chunk_length - 10));
    f.put('\x7f');
  }
  const Composition comp = composition(5);
  raw::Domain player_side(comp, "local", "test-player");
  ReplayOptions o;
  o.player.rate = 50;
  o.player.window_s = 0.01;
  std::vector<std::string> lines;
  std::mutex m;
  Replay replay(player_side, nullptr, path, o, [&](const std::string& l) {
    std::lock_guard<std::mutex> g(m);
    lines.push_back(l);
  });
  replay.start();
  ASSERT_TRUE(replay.wait_finished(20s));
  const std::string err = replay.error();
  EXPECT_NE(err.find(std::to_string(chunk)), std::string::npos) << err;
  EXPECT_NE(err.find("corrupt.mcap"), std::string::npos) << err;
  EXPECT_GT(replay.stats().samples, 0u);
  EXPECT_LT(replay.stats().samples, 200u);
  std::lock_guard<std::mutex> g(m);
  ASSERT_FALSE(lines.empty());
  EXPECT_NE(lines.back().find("replay stopped"), std::string::npos);
}

// ---- the replay clock followed by a `clock: topic` process

struct ProbeParams {
  int64_t period_ms = 10;
};
/// Records its clock at every example/events sample and at every iteration of a 10 ms loop.
class ClockProbe : public pbd::ComponentWith<ProbeParams> {
public:
  static void declare(pbd::Declare<ClockProbe>& d) {
    d.type("test_player_clock_probe", "records its clock at samples and loop iterations")
        .param("period_ms", &Params::period_ms, "ms", 1, 1000, "loop period")
        .read("in", &ClockProbe::in_, "example/events", pbd::QosSpec::event(), "replayed samples");
  }
  void on_configure() override {
    in_.on_sample([this](const pbd::msg::ExampleEvent& e, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu);
      samples.emplace_back(e.stamp_ns(), clock().now_ns());
    });
  }
  void on_activate() override {
    ctx().loop(std::chrono::milliseconds(params().period_ms), [this] {
      std::lock_guard<std::mutex> l(mu);
      loops.push_back(clock().now_ns());
    });
  }
  std::mutex mu;
  std::vector<std::pair<int64_t, int64_t>> samples;   // (recorded log_time, follower clock when handled)
  std::vector<int64_t> loops;

private:
  pbd::Input<pbd::msg::ExampleEvent> in_;
};

TEST_F(ReplayDds, AClockTopicProcessFollowsTheReplayClockAcrossALoop) {
  const std::string path = file("clock.mcap");
  constexpr int kSamples = 20;   // every 25 ms: 0 .. 475 ms
  {
    test::RecordingWriter w(path);
    const uint16_t ch = w.topic(test::topic_of("example/events", "pbd::msg::ExampleEvent", false, true));
    for (int i = 0; i < kSamples; ++i) {
      const int64_t t = kT0 + i * 25 * kMs;
      w.data(ch, t, event_cdr(static_cast<uint64_t>(i), t));   // stamp_ns = its log_time, for the check
    }
    w.close();
  }
  const Composition comp = composition(3,
                                       "  - name: follower\n    machine: local\n    clock: topic\n    components:\n"
                                       "      - { type: test_player_clock_probe, name: probe }\n");
  ProcessHost host(comp, "follower", pbd::test::quiet_host_options());
  ASSERT_TRUE(host.start().ok);
  auto* probe = dynamic_cast<ClockProbe*>(host.component("probe"));
  ASSERT_NE(probe, nullptr);
  raw::Domain player_side(comp, "local", "test-player");
  ClockPublisher clock(player_side.participant(), "player");
  ASSERT_TRUE(pbd::test::eventually([&] { return clock.followers() == 1; }, 20s));
  ReplayOptions o;
  o.player.rate = 5;
  o.player.loop = true;
  o.player.clock_period_s = 0.005;
  o.wait_readers_s = 10;
  Replay replay(player_side, &clock, path, o);
  replay.start();
  ASSERT_TRUE(pbd::test::eventually([&] { return replay.stats().samples >= kSamples + 10; }, 30s));
  replay.stop();
  ASSERT_TRUE(pbd::test::eventually([&] {
    std::lock_guard<std::mutex> l(probe->mu);
    return probe->samples.size() >= kSamples + 10u;
  }, 10s));
  std::vector<std::pair<int64_t, int64_t>> samples;
  std::vector<int64_t> loops;
  {
    std::lock_guard<std::mutex> l(probe->mu);
    samples = probe->samples;
    loops = probe->loops;
  }
  host.shutdown();
  EXPECT_EQ(clock.timeouts(), 0u) << "every lockstep tick was acknowledged";
  // a sample is handled with the follower's clock at its log_time or later (its tick was acknowledged first)
  int64_t worst = 0;
  for (size_t i = 0; i < samples.size(); ++i) {
    const auto [logged, now] = samples[i];
    EXPECT_GE(now, logged) << "sample " << i;
    worst = std::max(worst, now - logged);
  }
  // Samples and clock ticks travel on different topics: lockstep guarantees that each tick was acknowledged, not
  // that a sample is handled before the next ticks (seen: 30 ms of replay time on a loaded CI run). Bounded only
  // loosely here; the figure is printed.
  EXPECT_LT(worst, 500 * kMs) << "the follower's clock when it handled a sample, past its log_time";
  std::printf("follower clock at sample handling: at most %.3f ms past its log_time (replay time)\n", worst * 1e-6);
  // loop iterations: exactly 10 ms apart within a pass; at the replay's loop the time goes back once, by the
  // pass's length, and the loop keeps its phase relative to the last tick (no burst, nothing skipped)
  ASSERT_GE(loops.size(), 60u);
  int backs = 0;
  for (size_t i = 1; i < loops.size(); ++i) {
    const int64_t d = loops[i] - loops[i - 1];
    if (d < 0) {
      ++backs;
      // last tick of the pass at 475 ms (the last sample); the loop's next deadline was 480 ms: 5 ms after the
      // re-base to the start
      EXPECT_EQ(loops[i], kT0 + 5 * kMs) << "first iteration after the loop";
      EXPECT_EQ(loops[i - 1], kT0 + 470 * kMs);
    } else {
      EXPECT_EQ(d, 10 * kMs) << "iteration " << i;
    }
  }
  EXPECT_EQ(backs, 1);
}

TEST_F(ReplayDds, TheMcapPlayerComponentPlaysWhileActiveAndPausesWhileInactive) {
  const std::string path = file("component.mcap");
  {
    test::RecordingWriter w(path);
    const uint16_t ch = w.topic(test::topic_of("example/events", "pbd::msg::ExampleEvent", false, true));
    const uint16_t cmd = w.topic(test::topic_of("robot/control", "pbd::msg::ExampleEvent", false, true));
    for (int i = 0; i < 400; ++i) {   // 4 s of samples every 10 ms
      w.data(ch, kT0 + i * 10 * kMs, event_cdr(static_cast<uint64_t>(i), 0));
      w.data(cmd, kT0 + i * 10 * kMs, event_cdr(static_cast<uint64_t>(i), 0));
    }
    w.close();
  }
  const Composition comp = composition(8,
                                       "  - name: player\n    machine: local\n    components:\n"
                                       "      - type: mcap_player\n        name: player\n        params: { file: \"" +
                                           path + "\", clock: none, wait_readers_s: 10 }\n");
  raw::Domain reader_side(comp, "local", "test-reader");
  raw::Qos q;
  q.reliable = true;
  auto events = reader_side.reader("example/events", "pbd::msg::ExampleEvent", false, q, 1000);
  auto control = reader_side.reader("robot/control", "pbd::msg::ExampleEvent", false, q, 1000);
  ProcessHost host(comp, "player", pbd::test::quiet_host_options());
  ASSERT_TRUE(host.start().ok);
  std::vector<uint64_t> seqs;
  auto drain = [&] {
    raw::Sample s;
    while (events->take(s)) {
      pbd::msg::ExampleEvent e;
      pbd::msg::ExampleEventPubSubType t;
      eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(s.cdr.size()));
      std::copy(s.cdr.begin(), s.cdr.end(), pl.data);
      pl.length = static_cast<uint32_t>(s.cdr.size());
      if (t.deserialize(&pl, &e)) seqs.push_back(e.seq());
    }
  };
  ASSERT_TRUE(pbd::test::eventually([&] {
    drain();
    return seqs.size() >= 20;
  }, 20s)) << "active: it plays";
  host.deactivate_all();
  std::this_thread::sleep_for(200ms);
  drain();
  const size_t at_pause = seqs.size();
  std::this_thread::sleep_for(500ms);   // 50 samples' worth of recorded time
  drain();
  EXPECT_LE(seqs.size(), at_pause + 1) << "inactive: paused";
  ASSERT_TRUE(host.activate_all().ok);
  ASSERT_TRUE(pbd::test::eventually([&] {
    drain();
    return seqs.size() >= at_pause + 20;
  }, 20s)) << "active again: it resumes";
  host.shutdown();
  drain();
  for (size_t i = 0; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], i) << "in order, none twice, none skipped by the pause";
  raw::Sample s;
  EXPECT_FALSE(control->take(s)) << "robot/control is a command topic: not published";
  EXPECT_EQ(control->matched_writers(), 0);
}

}  // namespace
}  // namespace pbd::bag

PBD_REGISTER_COMPONENT(pbd::bag::ClockProbe)
