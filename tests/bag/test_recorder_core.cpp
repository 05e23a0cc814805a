// pbd::bag::RecorderCore without DDS: selection, the file layout (schemas, channels, instance channel, times,
// sequences), unknown types with schema id 0, split by size and duration with the documented names, snapshot
// ring written on a trigger, start / pause / stop, drops of a full queue counted (and in the file), metadata.
#include "bag_test_util.hpp"

#include <pbd/bag/recorder_core.hpp>
#include <pbd/idl/idl_text.hpp>

#include <atomic>
#include <condition_variable>
#include <mutex>

namespace pbd::test {
namespace {

using bag::Command;
using bag::RecorderCore;
using bag::RecorderOptions;

constexpr int64_t kT0 = 1'700'000'000'000'000'000;   // log times of the tests [ns]

bag::TopicInfo state_topic() {
  bag::TopicInfo t;
  t.topic = "robot/state";
  t.type = "pbd::msg::RobotState";
  t.keyed = true;
  t.qos.reliable = false;
  t.qos.deadline_s = 0.25;
  return t;
}
bag::TopicInfo example_topic() {
  bag::TopicInfo t;
  t.topic = "example/samples";
  t.type = "pbd::msg::ExampleSample";
  t.keyed = false;
  t.qos.reliable = true;
  t.qos.transient_local = true;
  return t;
}

RecorderOptions options(const TempDir& d, const std::string& name) {
  RecorderOptions o;
  o.output = d.file(name);
  o.chunk_size = 4096;
  o.compression = mcap::Compression::Lz4;
  return o;
}

TEST(BagSelection, NamesRegexesAndExcludes) {
  bag::TopicFilter all;
  EXPECT_TRUE(all.matches("robot/state"));
  bag::TopicSelection s;
  s.topics = {"robot/state"};
  s.include = {"models/.*", "task/tar.et"};
  s.exclude = {".*/debug"};
  s.exclude_topics = {"models/old"};
  bag::TopicFilter f(s);
  EXPECT_TRUE(f.matches("robot/state"));
  EXPECT_FALSE(f.matches("robot/state2"));          // exact names are exact
  EXPECT_TRUE(f.matches("models/ds"));
  EXPECT_FALSE(f.matches("models/old"));
  EXPECT_FALSE(f.matches("models/debug"));          // excluded by regex
  EXPECT_TRUE(f.matches("task/target"));
  EXPECT_FALSE(f.matches("xmodels/ds"));            // a regex matches the whole name
  bag::TopicSelection only_exclude;
  only_exclude.exclude = {"kinect/.*"};
  bag::TopicFilter g(only_exclude);
  EXPECT_TRUE(g.matches("robot/state"));
  EXPECT_FALSE(g.matches("kinect/depth"));
  bag::TopicSelection bad;
  bad.include = {"robot/("};
  try {
    bag::TopicFilter h(bad);
    FAIL() << "a bad regex was accepted";
  } catch (const bag::Error& e) {
    EXPECT_NE(std::string(e.what()).find("`robot/(`"), std::string::npos) << e.what();
  }
}

TEST(BagSelection, FileNames) {
  RecorderOptions o;
  o.output = "/data/run.mcap";
  EXPECT_EQ(bag::file_name(o, 0), "/data/run.mcap");
  EXPECT_EQ(bag::file_name(o, 1), "/data/run_001.mcap");
  o.split_bytes = 1000;
  EXPECT_EQ(bag::file_name(o, 0), "/data/run_000.mcap");
  EXPECT_EQ(bag::file_name(o, 12), "/data/run_012.mcap");
  o.output = "/da.ta/run";
  EXPECT_EQ(bag::file_name(o, 2), "/da.ta/run_002");
}

TEST(BagRecorderCore, LayoutTimesKeysAndUnknownTypes) {
  TempDir d("layout");
  RecorderOptions o = options(d, "a.mcap");
  {
    RecorderCore core(o);
    const int st = core.add_topic(state_topic());
    const int ex = core.add_topic(example_topic());
    bag::TopicInfo unknown{"acme/widget", "acme::Widget", false, {}};
    const int un = core.add_topic(unknown);
    EXPECT_EQ(core.add_topic(state_topic()), st);   // the same topic again
    EXPECT_THROW(core.add_topic({"robot/state", "other::Type", true, {}}), bag::Error);
    bag::WriterInfo w;
    w.topic = "robot/state";
    w.type = "pbd::msg::RobotState";
    w.guid = "01.0f.aa|0.0.1.3";
    w.participant_name = "pbd/sim_lab/controller";
    w.host = "robot-pc";
    w.pid = "4242";
    core.add_writer(w);
    for (int i = 0; i < 20; ++i) {
      raw::Sample s = sample(100, static_cast<uint8_t>(i), kT0 + i * 1'000'000);
      s.has_key = true;
      s.key.fill(static_cast<uint8_t>(i % 2 + 1));
      ASSERT_TRUE(core.push(st, std::move(s)));
      ASSERT_TRUE(core.push(ex, sample(30, static_cast<uint8_t>(100 + i), kT0 + i * 1'000'000 + 500)));
    }
    raw::Sample disp;
    disp.kind = raw::Sample::Kind::Disposed;
    disp.has_key = true;
    disp.key.fill(2);
    disp.reception_time_ns = kT0 + 50'000'000;
    ASSERT_TRUE(core.push(st, std::move(disp)));
    ASSERT_TRUE(core.push(un, sample(7, 9, kT0 + 60'000'000)));
    core.close();
    const auto s = core.status();
    EXPECT_EQ(s.messages, 42u);
    EXPECT_EQ(s.dropped, 0u);
    ASSERT_EQ(s.files.size(), 1u);
    EXPECT_EQ(s.files[0], o.output);
  }
  const ReadBack rb = read_back(o.output);
  ASSERT_TRUE(rb.summary);
  // Contract types: omgidl schema = the IDL text of this build; unknown type: schema id 0, type in metadata.
  const auto* sc = rb.channel("robot/state");
  ASSERT_NE(sc, nullptr);
  ASSERT_NE(sc->schema_id, 0);
  const auto& schema = rb.schemas.at(sc->schema_id);
  EXPECT_EQ(schema.name, "pbd::msg::RobotState");
  EXPECT_EQ(schema.encoding, "omgidl");
  EXPECT_EQ(std::string(schema.data.begin(), schema.data.end()), pbd::idl::idl_text("pbd::msg::RobotState"));
  EXPECT_EQ(sc->message_encoding, "cdr");
  const auto info = bag::topic_info("robot/state", sc->metadata, "test");
  EXPECT_TRUE(info.keyed);
  EXPECT_DOUBLE_EQ(info.qos.deadline_s, 0.25);
  const auto* uc = rb.channel("acme/widget");
  ASSERT_NE(uc, nullptr);
  EXPECT_EQ(uc->schema_id, 0);
  EXPECT_EQ(uc->metadata.at(bag::kKeyType), "acme::Widget");
  const auto ex_info = bag::topic_info("example/samples", rb.channel("example/samples")->metadata, "test");
  EXPECT_TRUE(ex_info.qos.reliable);
  EXPECT_TRUE(ex_info.qos.transient_local);
  // Bytes, times and sequences.
  const auto states = rb.on("robot/state");
  ASSERT_EQ(states.size(), 20u);
  for (size_t i = 0; i < states.size(); ++i) {
    EXPECT_EQ(states[i].sequence, i + 1);
    EXPECT_EQ(states[i].data, payload(100, static_cast<uint8_t>(i)));
    EXPECT_EQ(states[i].log_time, static_cast<uint64_t>(kT0 + static_cast<int64_t>(i) * 1'000'000));
    EXPECT_EQ(states[i].publish_time, states[i].log_time - 1000);
  }
  // Instance channel: one record per sample, same sequence; the dispose exists only there.
  const auto inst = rb.on(bag::instance_topic("robot/state"));
  ASSERT_EQ(inst.size(), 21u);
  for (size_t i = 0; i < inst.size(); ++i) {
    bag::InstanceRecord r;
    ASSERT_TRUE(bag::decode_instance(inst[i].data.data(), inst[i].data.size(), r));
    EXPECT_EQ(inst[i].sequence, i + 1);
    if (i < 20) {
      EXPECT_EQ(r.kind, raw::Sample::Kind::Data);
      EXPECT_EQ(r.key[0], i % 2 + 1);
      EXPECT_EQ(inst[i].log_time, states[i].log_time);
    } else {
      EXPECT_EQ(r.kind, raw::Sample::Kind::Disposed);
      EXPECT_EQ(r.key[5], 2);
    }
  }
  EXPECT_EQ(rb.on("acme/widget").at(0).data, payload(7, 9));
  // Metadata: recording, writer, drops (zeros listed), end.
  ASSERT_NE(rb.meta(bag::kMetaRecording), nullptr);
  EXPECT_EQ(rb.meta(bag::kMetaRecording)->metadata.at("compression"), "lz4");
  const auto* w = rb.meta(bag::kMetaWriter);
  ASSERT_NE(w, nullptr);
  EXPECT_EQ(w->metadata.at("host"), "robot-pc");
  EXPECT_EQ(w->metadata.at("participant_name"), "pbd/sim_lab/controller");
  const auto* dr = rb.meta(bag::kMetaDropped);
  ASSERT_NE(dr, nullptr);
  EXPECT_EQ(dr->metadata.at("robot/state"), "reader=0 queue=0");
  EXPECT_EQ(dr->metadata.size(), 3u);
  // An existing file is refused.
  EXPECT_THROW(RecorderCore again(o), bag::Error);
}

TEST(BagRecorderCore, SplitBySizeAndDuration) {
  TempDir d("split");
  RecorderOptions o = options(d, "s.mcap");
  o.split_bytes = 20000;
  o.compression = mcap::Compression::None;   // the test payloads compress well
  {
    RecorderCore core(o);
    const int t = core.add_topic(example_topic());
    for (int i = 0; i < 200; ++i) ASSERT_TRUE(core.push(t, sample(500, static_cast<uint8_t>(i), kT0 + i * 1000)));
    core.close();
    const auto s = core.status();
    ASSERT_GE(s.files.size(), 4u);
    uint64_t total = 0;
    for (size_t k = 0; k < s.files.size(); ++k) {
      EXPECT_EQ(s.files[k], d.file("s_" + std::string(k < 10 ? "00" : "0") + std::to_string(k) + ".mcap"));
      const ReadBack rb = read_back(s.files[k]);
      ASSERT_TRUE(rb.summary) << s.files[k];
      const auto m = rb.on("example/samples");
      ASSERT_FALSE(m.empty());
      EXPECT_EQ(m.front().sequence, 1u);   // every file is complete in itself
      total += m.size();
      EXPECT_LT(std::filesystem::file_size(s.files[k]), 20000u + 8000u) << s.files[k];
    }
    EXPECT_EQ(total, 200u);
  }
  RecorderOptions od = options(d, "t.mcap");
  od.split_duration_ns = 1'000'000'000;
  RecorderCore core(od);
  const int t = core.add_topic(example_topic());
  for (int i = 0; i < 35; ++i) ASSERT_TRUE(core.push(t, sample(10, 1, kT0 + int64_t{i} * 100'000'000)));   // 3.4 s
  core.close();
  const auto s = core.status();
  ASSERT_EQ(s.files.size(), 4u);   // [0, 1) s, [1, 2), [2, 3), [3, 3.4]
  EXPECT_EQ(read_back(s.files[0]).on("example/samples").size(), 10u);
  EXPECT_EQ(read_back(s.files[3]).on("example/samples").size(), 5u);
}

TEST(BagRecorderCore, SnapshotWritesTheRingOnTrigger) {
  TempDir d("snap");
  RecorderOptions o = options(d, "snap.mcap");
  o.snapshot = true;
  o.snapshot_duration_ns = 1'000'000'000;
  RecorderCore core(o);
  const int t = core.add_topic(example_topic());
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(core.push(t, sample(10, static_cast<uint8_t>(i), kT0 + int64_t{i} * 100'000'000)));
  core.drain();
  EXPECT_EQ(core.status().files.size(), 0u);   // nothing written before the trigger
  core.command(Command::Snapshot, "trigger-1");
  core.drain();
  auto s = core.status();
  ASSERT_EQ(s.files.size(), 1u);
  EXPECT_EQ(s.files[0], d.file("snap_000.mcap"));
  EXPECT_EQ(s.last_request_id, "trigger-1");
  const auto m = read_back(s.files[0]).on("example/samples");
  ASSERT_EQ(m.size(), 11u);   // the last second: log times 4.0 .. 4.9 s + the one at exactly 1 s before
  EXPECT_EQ(m.back().data, payload(10, 49));
  EXPECT_EQ(m.front().data, payload(10, 39));
  EXPECT_EQ(s.state, bag::RecorderState::Snapshot);
  // The ring was emptied: the next snapshot holds only what came after.
  for (int i = 50; i < 53; ++i) ASSERT_TRUE(core.push(t, sample(10, static_cast<uint8_t>(i), kT0 + int64_t{i} * 100'000'000)));
  core.command(Command::Snapshot);
  core.close();
  s = core.status();
  ASSERT_EQ(s.files.size(), 2u);
  EXPECT_EQ(read_back(s.files[1]).on("example/samples").size(), 3u);
  EXPECT_EQ(s.topics.at(0).paused, 50u - 11u);   // evicted from the ring: not written, not dropped
  EXPECT_EQ(s.dropped, 0u);
}

TEST(BagRecorderCore, StartPauseStopCommands) {
  TempDir d("cmds");
  RecorderOptions o = options(d, "c.mcap");
  o.start_stopped = true;
  RecorderCore core(o);
  const int t = core.add_topic(example_topic());
  auto push = [&](int i) { ASSERT_TRUE(core.push(t, sample(10, static_cast<uint8_t>(i), kT0 + i * 1000))); };
  push(0);                              // stopped: not written
  core.command(Command::Start, "go");
  push(1);
  push(2);
  core.command(Command::Pause);
  push(3);                              // paused: not written
  core.command(Command::Start);
  push(4);
  core.command(Command::Stop);
  push(5);                              // stopped
  core.drain();
  auto s = core.status();
  EXPECT_EQ(s.state, bag::RecorderState::Stopped);
  ASSERT_EQ(s.files.size(), 1u);
  EXPECT_EQ(s.files[0], o.output);
  core.command(Command::Start);         // a new file: the next name
  push(6);
  core.command(Command::Split);
  push(7);
  core.close();
  s = core.status();
  ASSERT_EQ(s.files.size(), 3u);
  EXPECT_EQ(s.files[1], d.file("c_001.mcap"));
  EXPECT_EQ(s.files[2], d.file("c_002.mcap"));
  const auto first = read_back(s.files[0]).on("example/samples");
  ASSERT_EQ(first.size(), 3u);
  EXPECT_EQ(first[0].data, payload(10, 1));
  EXPECT_EQ(first[1].data, payload(10, 2));
  EXPECT_EQ(first[2].data, payload(10, 4));
  EXPECT_EQ(read_back(s.files[1]).on("example/samples").at(0).data, payload(10, 6));
  EXPECT_EQ(read_back(s.files[2]).on("example/samples").at(0).data, payload(10, 7));
  EXPECT_EQ(s.topics.at(0).paused, 3u);
  EXPECT_EQ(s.topics.at(0).written, 5u);
}

TEST(BagRecorderCore, FullQueueDropsAreCountedAndWrittenDown) {
  TempDir d("drops");
  RecorderOptions o = options(d, "q.mcap");
  o.queue_messages = 8;
  // The writer thread is held until released: pushes beyond 8 are refused, deterministically.
  std::mutex mu;
  std::condition_variable cv;
  bool release = false;
  std::atomic<int> batches{0};
  o.writer_hook = [&] {
    if (batches++ == 0) return;   // the first pass (empty queue) goes through
    std::unique_lock<std::mutex> l(mu);
    cv.wait(l, [&] { return release; });
  };
  RecorderCore core(o);
  const int t = core.add_topic(example_topic());
  ASSERT_TRUE(eventually([&] { return batches.load() >= 2; }));   // the writer waits in the hook
  int accepted = 0;
  for (int i = 0; i < 30; ++i) accepted += core.push(t, sample(10, static_cast<uint8_t>(i), kT0 + i * 1000)) ? 1 : 0;
  EXPECT_EQ(accepted, 8);
  core.set_dropped_reader(t, 5);
  {
    std::lock_guard<std::mutex> l(mu);
    release = true;
  }
  cv.notify_all();
  core.close();
  const auto s = core.status();
  EXPECT_EQ(s.topics.at(0).dropped_queue, 22u);
  EXPECT_EQ(s.topics.at(0).dropped_reader, 5u);
  EXPECT_EQ(s.topics.at(0).written, 8u);
  EXPECT_EQ(s.dropped, 27u);
  EXPECT_NE(bag::summary_text(s).find("example/samples"), std::string::npos);
  const ReadBack rb = read_back(o.output);
  EXPECT_EQ(rb.on("example/samples").size(), 8u);
  ASSERT_NE(rb.meta(bag::kMetaDropped), nullptr);
  EXPECT_EQ(rb.meta(bag::kMetaDropped)->metadata.at("example/samples"), "reader=5 queue=22");
  EXPECT_EQ(rb.meta(bag::kMetaRecordingEnd)->metadata.at("dropped_total"), "27");
}

TEST(BagRecorderCore, KilledFileReadsUpToItsLastChunk) {
  // What SIGKILL leaves: the file as it is on disk before close (the writer flushes every closed chunk).
  TempDir d("kill");
  RecorderOptions o = options(d, "k.mcap");
  o.chunk_size = 2000;
  RecorderCore core(o);
  const int t = core.add_topic(example_topic());
  for (int i = 0; i < 100; ++i) ASSERT_TRUE(core.push(t, sample(100, static_cast<uint8_t>(i), kT0 + i * 1000)));
  core.drain();
  const std::string copy = d.file("copy.mcap");
  std::filesystem::copy_file(o.output, copy);   // the bytes a kill at this moment leaves
  core.close();
  const ReadBack rb = read_back(copy);
  EXPECT_FALSE(rb.summary);
  const auto m = rb.on("example/samples");
  EXPECT_GE(m.size(), 80u);   // every closed chunk (~19 messages each); at most the open one is lost
  for (size_t i = 0; i < m.size(); ++i) EXPECT_EQ(m[i].data, payload(100, static_cast<uint8_t>(i)));
  const std::string fixed = d.file("fixed.mcap");
  const auto rep = mcap::recover(copy, fixed);
  EXPECT_EQ(rep.messages, m.size());
  EXPECT_TRUE(read_back(fixed).summary);
}

}  // namespace
}  // namespace pbd::test
