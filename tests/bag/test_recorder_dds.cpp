// pbd::bag::Recorder over DDS (domains 11–14, 18, 19): live contract topics (keyed RobotState, unkeyed ExampleEvent)
// and a type this build does not know (a raw writer with a made-up type name) read back with equal bytes, keys,
// QoS and times, and the writer's host; include / exclude / regex; remote start / pause / stop through
// recording/control with recording/status; drops of a full writer-thread queue counted and in the file;
// historical samples of a transient-local writer are not counted as drops; a reader history overflow counted
// from the writer's sequence gaps; more instances than Fast DDS's
// default resource limits.
#include "bag_test_util.hpp"

#include <pbd/bag/recorder.hpp>
#include <pbd/msg/Example.h>
#include <pbd/msg/ExamplePubSubTypes.h>
#include <pbd/msg/Recording.h>
#include <pbd/msg/RecordingPubSubTypes.h>
#include <pbd/msg/Robot.h>
#include <pbd/msg/RobotPubSubTypes.h>
#include <pbd/topic_traits.hpp>

#include <fastdds/rtps/common/SerializedPayload.h>

#include <atomic>
#include <condition_variable>
#include <cstring>
#include <mutex>

#include <unistd.h>

namespace pbd::test {
namespace {

using namespace std::chrono_literals;

Composition domain_composition(int domain) { return local_composition("bag-test", domain, "localhost"); }

int64_t wall_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}



pbd::msg::RobotState state(const std::string& robot, uint64_t seq) {
  pbd::msg::RobotState s;
  s.schema_version(TopicTraits<pbd::msg::RobotState>::schema_version);
  s.robot_id(robot);
  s.seq(seq);
  s.controller_time_s(0.002 * static_cast<double>(seq));
  s.tcp_pose().position().x(0.1 * static_cast<double>(seq));
  return s;
}

bag::DdsRecorderOptions recorder_options(const TempDir& d, const std::string& name) {
  bag::DdsRecorderOptions o;
  o.core.output = d.file(name);
  o.core.compression = mcap::Compression::Zstd;
  o.core.chunk_size = 16384;
  o.core.recorder_name = "test-recorder";
  return o;
}

TEST(BagRecorderDds, LiveTopicsReadBackEqual) {
  TempDir d("live");
  auto peer = std::make_shared<raw::Domain>(domain_composition(11), "localhost", "bag-test-writers", false);
  raw::Qos state_qos;
  state_qos.deadline_s = 0.5;
  raw::Qos event_qos;
  event_qos.reliable = true;
  raw::Qos widget_qos;
  widget_qos.reliable = true;
  widget_qos.exclusive_ownership = true;
  widget_qos.ownership_strength = 7;
  auto w_state = peer->writer("robot/state", "pbd::msg::RobotState", true, state_qos, 100);
  auto w_event = peer->writer("example/events", "pbd::msg::ExampleEvent", false, event_qos, 100);
  auto w_widget = peer->writer("acme/widget", "acme::Widget", false, widget_qos, 100);

  auto rd = std::make_shared<raw::Domain>(domain_composition(11), "localhost", "bag-test-recorder");
  bag::Recorder rec(rd, recorder_options(d, "live.mcap"));
  ASSERT_TRUE(eventually([&] { return rec.topics() == 3; })) << rec.topics();
  ASSERT_TRUE(w_state->wait_matched(1, 10s));
  ASSERT_TRUE(w_event->wait_matched(1, 10s));
  ASSERT_TRUE(w_widget->wait_matched(1, 10s));

  std::vector<raw::Sample> states, events, widgets;
  const int64_t t_begin = wall_ns();
  for (int i = 0; i < 40; ++i) {
    raw::Sample s = to_raw(state(i % 2 ? "ur10-b" : "ur10-a", static_cast<uint64_t>(i)));
    s.source_time_ns = t_begin + i * 1000;
    ASSERT_TRUE(w_state->write(s));
    states.push_back(s);
    pbd::msg::ExampleEvent e;
    e.schema_version(TopicTraits<pbd::msg::ExampleEvent>::schema_version);
    e.seq(static_cast<uint64_t>(i));
    e.text("event " + std::to_string(i));
    raw::Sample se = to_raw(e);
    se.source_time_ns = t_begin + i * 1000 + 1;
    ASSERT_TRUE(w_event->write(se));
    events.push_back(se);
    if (i < 5) {
      raw::Sample sw;
      sw.cdr = payload(13 + static_cast<size_t>(i), static_cast<uint8_t>(i));
      sw.source_time_ns = t_begin + i * 1000 + 2;
      ASSERT_TRUE(w_widget->write(sw));
      widgets.push_back(sw);
    }
    std::this_thread::sleep_for(2ms);   // best-effort robot/state: no burst beyond the reader's depth
  }
  raw::Sample disp;
  disp.kind = raw::Sample::Kind::Disposed;
  disp.has_key = true;
  disp.key = states[0].key;
  disp.source_time_ns = t_begin + 99'000;
  ASSERT_TRUE(w_state->write(disp));
  ASSERT_TRUE(eventually([&] {
    const auto s = rec.status();
    uint64_t n = 0;
    for (const auto& t : s.topics) n += t.received;
    return n >= 40 + 40 + 5 + 1;
  })) << bag::summary_text(rec.status());
  const int64_t t_end = wall_ns();
  rec.close();
  const auto st = rec.status();
  EXPECT_EQ(st.dropped, 0u) << bag::summary_text(st);

  const ReadBack rb = read_back(d.file("live.mcap"));
  ASSERT_TRUE(rb.summary);
  // robot/state: bytes, keys (instance channel), times, QoS, schema.
  const auto got = rb.on("robot/state");
  ASSERT_EQ(got.size(), states.size());
  const auto inst = rb.on(bag::instance_topic("robot/state"));
  ASSERT_EQ(inst.size(), states.size() + 1);
  std::map<uint32_t, bag::InstanceRecord> by_seq;
  for (const auto& m : inst) ASSERT_TRUE(bag::decode_instance(m.data.data(), m.data.size(), by_seq[m.sequence]));
  // Every written sample exactly once, with its source time and instance key (the order across the two
  // instances may differ from the writing order: a reader takes them per instance).
  std::map<std::vector<uint8_t>, size_t> index_of;
  for (size_t i = 0; i < states.size(); ++i) index_of[states[i].cdr] = i;
  std::set<size_t> seen;
  for (size_t i = 0; i < got.size(); ++i) {
    auto it = index_of.find(got[i].data);
    ASSERT_NE(it, index_of.end()) << "recorded bytes that were never written, message " << i;
    const size_t k = it->second;
    EXPECT_TRUE(seen.insert(k).second) << "sample " << k << " twice";
    EXPECT_EQ(got[i].publish_time, static_cast<uint64_t>(states[k].source_time_ns));
    EXPECT_GE(got[i].log_time, static_cast<uint64_t>(t_begin));
    EXPECT_LE(got[i].log_time, static_cast<uint64_t>(t_end));
    EXPECT_EQ(by_seq[got[i].sequence].key, states[k].key) << i;
    EXPECT_EQ(by_seq[got[i].sequence].kind, raw::Sample::Kind::Data);
  }
  // (pbd::raw disposes with Fast DDS's own source time: the time of the dispose)
  EXPECT_GE(inst.back().publish_time, static_cast<uint64_t>(t_begin));
  EXPECT_LE(inst.back().publish_time, static_cast<uint64_t>(t_end));
  bag::InstanceRecord last;
  ASSERT_TRUE(bag::decode_instance(inst.back().data.data(), inst.back().data.size(), last));
  EXPECT_EQ(last.kind, raw::Sample::Kind::Disposed);
  EXPECT_EQ(last.key, states[0].key);
  const auto* sc = rb.channel("robot/state");
  const auto si = bag::topic_info("robot/state", sc->metadata, "test");
  EXPECT_TRUE(si.keyed);
  EXPECT_FALSE(si.qos.reliable);
  EXPECT_DOUBLE_EQ(si.qos.deadline_s, 0.5);
  EXPECT_EQ(rb.schemas.at(sc->schema_id).name, "pbd::msg::RobotState");
  // example/events (unkeyed contract type): bytes and publish times; no instance channel.
  const auto ev = rb.on("example/events");
  ASSERT_EQ(ev.size(), events.size());
  for (size_t i = 0; i < ev.size(); ++i) {
    EXPECT_EQ(ev[i].data, events[i].cdr);
    EXPECT_EQ(ev[i].publish_time, static_cast<uint64_t>(events[i].source_time_ns));
  }
  EXPECT_EQ(rb.channel(bag::instance_topic("example/events")), nullptr);
  EXPECT_TRUE(bag::topic_info("example/events", rb.channel("example/events")->metadata, "t").qos.reliable);
  // acme/widget: unknown type, schema id 0, bytes as written, QoS kept.
  const auto* wc = rb.channel("acme/widget");
  ASSERT_NE(wc, nullptr);
  EXPECT_EQ(wc->schema_id, 0);
  const auto wi = bag::topic_info("acme/widget", wc->metadata, "test");
  EXPECT_EQ(wi.type, "acme::Widget");
  EXPECT_TRUE(wi.qos.exclusive_ownership);
  EXPECT_EQ(wi.qos.ownership_strength, 7);
  const auto wm = rb.on("acme/widget");
  ASSERT_EQ(wm.size(), widgets.size());
  for (size_t i = 0; i < wm.size(); ++i) EXPECT_EQ(wm[i].data, widgets[i].cdr);
  // The writers and the host their participant announced.
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  int writers = 0;
  for (const auto& m : rb.metadata) {
    if (m.name != bag::kMetaWriter) continue;
    ++writers;
    EXPECT_EQ(m.metadata.at("host"), host);
    EXPECT_EQ(m.metadata.at("participant_name"), "bag-test-writers");
    EXPECT_EQ(m.metadata.at("pid"), std::to_string(::getpid()));
  }
  EXPECT_EQ(writers, 3);
  EXPECT_EQ(rb.meta(bag::kMetaDropped)->metadata.at("robot/state"), "reader=0 queue=0");
  w_state.reset();
  w_event.reset();
  w_widget.reset();
}

TEST(BagRecorderDds, IncludeExcludeAndRegex) {
  TempDir d("select");
  auto peer = std::make_shared<raw::Domain>(domain_composition(12), "localhost", "bag-test-writers", false);
  raw::Qos q;
  q.reliable = true;
  std::vector<std::unique_ptr<raw::Writer>> ws;
  for (const char* t : {"a/one", "a/two", "b/three", "b/four"}) ws.push_back(peer->writer(t, "acme::Blob", false, q, 10));
  auto rd = std::make_shared<raw::Domain>(domain_composition(12), "localhost", "bag-test-recorder");
  auto o = recorder_options(d, "sel.mcap");
  o.selection.topics = {"b/three"};
  o.selection.include = {"a/.*"};
  o.selection.exclude = {".*/two"};
  bag::Recorder rec(rd, o);
  ASSERT_TRUE(eventually([&] { return rec.topics() == 2; }));
  std::this_thread::sleep_for(300ms);   // b/four and a/two are discovered too, and must stay unrecorded
  EXPECT_EQ(rec.topics(), 2u);
  ASSERT_TRUE(ws[0]->wait_matched(1, 10s));
  ASSERT_TRUE(ws[2]->wait_matched(1, 10s));
  for (auto& w : ws) {
    raw::Sample s;
    s.cdr = payload(4, 1);
    ASSERT_TRUE(w->write(s));
  }
  ASSERT_TRUE(eventually([&] { return rec.status().topics.size() == 2 && rec.status().topics[0].received == 1 &&
                                      rec.status().topics[1].received == 1; }));
  rec.close();
  const ReadBack rb = read_back(d.file("sel.mcap"));
  std::set<std::string> topics;
  for (const auto& [id, c] : rb.channels) topics.insert(c.topic);
  EXPECT_EQ(topics, (std::set<std::string>{"a/one", "b/three"}));
}

struct ControlPeer {
  std::shared_ptr<raw::Domain> d;
  std::unique_ptr<raw::Writer> control;
  std::unique_ptr<raw::Reader> status;
  explicit ControlPeer(int domain) {
    d = std::make_shared<raw::Domain>(domain_composition(domain), "localhost", "bag-test-control", false);
    raw::Qos q;
    q.reliable = true;
    control = d->writer("recording/control", "pbd::msg::RecordingControl", false, q, 10);
    raw::Qos sq;
    sq.reliable = true;
    sq.transient_local = true;
    status = d->reader("recording/status", "pbd::msg::RecordingStatus", true, sq, 10);
  }
  void send(pbd::msg::RecordingCommand c, const std::string& recorder, const std::string& id) {
    pbd::msg::RecordingControl m;
    m.schema_version(TopicTraits<pbd::msg::RecordingControl>::schema_version);
    m.recorder(recorder);
    m.command(c);
    m.request_id(id);
    ASSERT_TRUE(control->write(to_raw(m)));
  }
  /// The newest status seen so far.
  pbd::msg::RecordingStatus last;
  bool any = false;
  void poll() {
    raw::Sample s;
    while (status->take(s)) {
      if (s.kind != raw::Sample::Kind::Data) continue;
      pbd::msg::RecordingStatus m;
      if (from_bytes(s.cdr, m)) {
        last = m;
        any = true;
      }
    }
  }
};

TEST(BagRecorderDds, ControlTopicStartPauseStop) {
  TempDir d("control");
  ControlPeer ctl(13);
  raw::Qos q;
  q.reliable = true;
  auto w = ctl.d->writer("example/data", "acme::Blob", false, q, 100);
  auto rd = std::make_shared<raw::Domain>(domain_composition(13), "localhost", "bag-test-recorder");
  auto o = recorder_options(d, "ctl.mcap");
  o.core.start_stopped = true;
  o.status_period_s = 0.2;
  bag::Recorder rec(rd, o);
  // example/data and recording/control (the peer's control writer is a topic like any other).
  ASSERT_TRUE(eventually([&] { return rec.topics() == 2; }));
  ASSERT_TRUE(w->wait_matched(1, 10s));
  ASSERT_TRUE(ctl.control->wait_matched(2, 10s));
  auto write = [&](int n, uint8_t seed) {
    for (int i = 0; i < n; ++i) {
      raw::Sample s;
      s.cdr = payload(8, static_cast<uint8_t>(seed + i));
      ASSERT_TRUE(w->write(s));
    }
  };
  auto topic = [&] {
    for (const auto& t : rec.status().topics) {
      if (t.topic == "example/data") return t;
    }
    return bag::TopicStats{};
  };
  write(3, 0);   // stopped: taken, not written
  ASSERT_TRUE(eventually([&] { return topic().paused == 3; }));
  ctl.send(pbd::msg::RECORDING_START, "someone-else", "not-for-us");   // another recorder's command
  ctl.send(pbd::msg::RECORDING_START, "test-recorder", "go");
  ASSERT_TRUE(eventually([&] { return rec.status().state == bag::RecorderState::Recording; }));
  EXPECT_EQ(rec.status().last_request_id, "go");
  write(10, 10);
  ASSERT_TRUE(eventually([&] { return topic().written == 10; }));
  ctl.send(pbd::msg::RECORDING_PAUSE, "", "pause");   // empty: every recorder
  ASSERT_TRUE(eventually([&] { return rec.status().state == bag::RecorderState::Paused; }));
  write(4, 50);
  ASSERT_TRUE(eventually([&] { return topic().paused == 7; }));
  ctl.send(pbd::msg::RECORDING_START, "", "resume");
  ASSERT_TRUE(eventually([&] { return rec.status().state == bag::RecorderState::Recording; }));
  write(2, 80);
  ASSERT_TRUE(eventually([&] { return topic().written == 12; }));
  ctl.send(pbd::msg::RECORDING_STOP, "test-recorder", "stop");
  ASSERT_TRUE(eventually([&] { return rec.status().files.size() == 1; }));
  // recording/status followed it.
  ASSERT_TRUE(eventually([&] {
    ctl.poll();
    return ctl.any && ctl.last.state() == pbd::msg::RECORDING_STATE_STOPPED && ctl.last.files() == 1;
  }));
  EXPECT_EQ(ctl.last.recorder(), "test-recorder");
  EXPECT_EQ(ctl.last.topics()[0].messages(), 12u);
  ASSERT_EQ(ctl.last.topics().size(), 2u);
  EXPECT_EQ(ctl.last.topics()[0].topic(), "example/data");
  EXPECT_EQ(ctl.last.topics()[0].paused(), 7u);
  EXPECT_EQ(ctl.last.topics()[1].topic(), "recording/control");
  EXPECT_EQ(ctl.last.last_request_id(), "stop");
  rec.close();
  const auto m = read_back(d.file("ctl.mcap")).on("example/data");
  ASSERT_EQ(m.size(), 12u);
  EXPECT_EQ(m[0].data, payload(8, 10));
  EXPECT_EQ(m[9].data, payload(8, 19));
  EXPECT_EQ(m[10].data, payload(8, 80));
}

TEST(BagRecorderDds, FullQueueDropsCountedHistoryIsNot) {
  TempDir d("ddsdrops");
  auto peer = std::make_shared<raw::Domain>(domain_composition(14), "localhost", "bag-test-writers", false);
  raw::Qos q;
  q.reliable = true;
  q.transient_local = true;
  auto w = peer->writer("data/latched", "acme::Blob", false, q, 5);
  for (int i = 0; i < 20; ++i) {   // before the recorder exists: it gets the last 5 (seq 16..20) as history
    raw::Sample s;
    s.cdr = payload(8, static_cast<uint8_t>(i));
    ASSERT_TRUE(w->write(s));
  }
  std::this_thread::sleep_for(20ms);   // the history's source times are before the recorder's reader
  auto rd = std::make_shared<raw::Domain>(domain_composition(14), "localhost", "bag-test-recorder");
  auto o = recorder_options(d, "drops.mcap");
  o.core.queue_messages = 10;
  std::mutex mu;
  std::condition_variable cv;
  bool hold = false, release = false;
  o.core.writer_hook = [&] {
    std::unique_lock<std::mutex> l(mu);
    cv.wait(l, [&] { return !hold || release; });
  };
  bag::Recorder rec(rd, o);
  ASSERT_TRUE(eventually([&] { return rec.status().topics.size() == 1 && rec.status().topics[0].written == 5; }));
  {
    std::lock_guard<std::mutex> l(mu);
    hold = true;   // from the writer thread's next batch on
  }
  std::this_thread::sleep_for(300ms);   // the writer thread is in the hook now (it polls every 100 ms)
  for (int i = 20; i < 60; ++i) {
    raw::Sample s;
    s.cdr = payload(8, static_cast<uint8_t>(i));
    ASSERT_TRUE(w->write(s));
  }
  ASSERT_TRUE(eventually([&] { return rec.status().topics[0].received == 45; })) << bag::summary_text(rec.status());
  {
    std::lock_guard<std::mutex> l(mu);
    release = true;
  }
  cv.notify_all();
  rec.close();
  const auto s = rec.status();
  EXPECT_EQ(s.topics[0].dropped_queue, 30u) << bag::summary_text(s);
  EXPECT_EQ(s.topics[0].dropped_reader, 0u) << "historical samples 1..15 are not drops";
  EXPECT_EQ(s.topics[0].written, 15u);
  const ReadBack rb = read_back(d.file("drops.mcap"));
  EXPECT_EQ(rb.on("data/latched").size(), 15u);
  EXPECT_EQ(rb.meta(bag::kMetaDropped)->metadata.at("data/latched"), "reader=0 queue=30");
  w.reset();
}

TEST(BagRecorderDds, ReaderHistoryOverflowIsCountedFromSequenceGaps) {
  // The recorder's reader (KEEP_LAST 1) is held while the writer sends 19 samples: 18 are overwritten in its
  // history before they are taken, and the gap in the writer's sequence numbers counts them.
  TempDir d("gaps");
  auto peer = std::make_shared<raw::Domain>(domain_composition(19), "localhost", "bag-test-writers", false);
  raw::Qos q;
  q.reliable = true;
  auto w = peer->writer("data/fast", "acme::Blob", false, q, 100);
  auto rd = std::make_shared<raw::Domain>(domain_composition(19), "localhost", "bag-test-recorder");
  auto o = recorder_options(d, "gaps.mcap");
  o.reader_depth = 1;
  o.control = false;
  std::mutex mu;
  std::condition_variable cv;
  bool hold = false;
  std::atomic<bool> held{false};
  o.reader_hook = [&](const std::string& topic) {
    if (topic != "data/fast") return;
    std::unique_lock<std::mutex> l(mu);
    if (hold) held = true;
    cv.wait(l, [&] { return !hold; });
  };
  bag::Recorder rec(rd, o);
  ASSERT_TRUE(w->wait_matched(1, 10s));
  auto write = [&](uint8_t i) {
    raw::Sample s;
    s.cdr = payload(8, i);
    ASSERT_TRUE(w->write(s));
  };
  auto received = [&] { return rec.status().topics.empty() ? 0 : rec.status().topics[0].received; };
  write(1);
  ASSERT_TRUE(eventually([&] { return received() == 1; }));
  {
    std::lock_guard<std::mutex> l(mu);
    hold = true;
  }
  write(2);                                              // wakes the reader thread into the hook
  ASSERT_TRUE(eventually([&] { return held.load(); }));
  for (uint8_t i = 3; i <= 20; ++i) write(i);           // the history keeps only the last (20)
  std::this_thread::sleep_for(200ms);                    // delivered (reliable, one host)
  {
    std::lock_guard<std::mutex> l(mu);
    hold = false;
  }
  cv.notify_all();
  ASSERT_TRUE(eventually([&] { return received() == 2; }));
  write(21);
  ASSERT_TRUE(eventually([&] { return received() == 3; }));
  rec.close();
  const auto s = rec.status();
  EXPECT_EQ(s.topics[0].dropped_reader, 18u) << bag::summary_text(s);   // 2..19
  EXPECT_EQ(s.topics[0].dropped_queue, 0u);
  const ReadBack rb = read_back(d.file("gaps.mcap"));
  const auto m = rb.on("data/fast");
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[1].data, payload(8, 20));
  EXPECT_EQ(rb.meta(bag::kMetaDropped)->metadata.at("data/fast"), "reader=18 queue=0");
  w.reset();
}

TEST(BagRecorderDds, ManyInstancesOfAKeyedTopic) {
  // More instances than Fast DDS's default resource limits (10) allow: every one is published and recorded.
  TempDir d("instances");
  auto peer = std::make_shared<raw::Domain>(domain_composition(18), "localhost", "bag-test-writers", false);
  raw::Qos q;
  q.reliable = true;
  auto w = peer->writer("robot/state", "pbd::msg::RobotState", true, q, 10);
  auto rd = std::make_shared<raw::Domain>(domain_composition(18), "localhost", "bag-test-recorder");
  bag::Recorder rec(rd, recorder_options(d, "many.mcap"));
  ASSERT_TRUE(w->wait_matched(1, 10s));
  std::set<raw::KeyHash> keys;
  for (int i = 0; i < 40; ++i) {
    raw::Sample s = to_raw(state("robot-" + std::to_string(i), static_cast<uint64_t>(i)));
    keys.insert(s.key);
    ASSERT_TRUE(w->write(s)) << "instance " << i;
  }
  ASSERT_TRUE(eventually([&] { return !rec.status().topics.empty() && rec.status().topics[0].received == 40; }))
      << bag::summary_text(rec.status());
  rec.close();
  EXPECT_EQ(rec.status().dropped, 0u);
  std::set<raw::KeyHash> recorded;
  for (const auto& m : read_back(d.file("many.mcap")).on(bag::instance_topic("robot/state"))) {
    bag::InstanceRecord r;
    ASSERT_TRUE(bag::decode_instance(m.data.data(), m.data.size(), r));
    recorded.insert(r.key);
  }
  EXPECT_EQ(recorded, keys);
  w.reset();
}

}  // namespace
}  // namespace pbd::test
