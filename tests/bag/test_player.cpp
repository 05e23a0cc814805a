// pbd::bag::Player, the DDS-free scheduling core of `pbd replay`, on a fake clock: when each recorded sample
// and each replay-clock tick is due at rate 1, 2 and 0.5, a loop (the clock goes back once, the caller's time
// never bursts), start offset and duration, start paused and step, topic filter and remap, command topics
// withheld without publish_commands, keyed instances and disposes paired from the instance channel, and
// damaged files (not MCAP, truncated, a corrupt chunk) refused with the file and the offset.
#include "player_test_util.hpp"

#include <pbd/bag/player.hpp>

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <memory>
#include <random>
#include <unistd.h>

namespace pbd::bag {
namespace {

constexpr int64_t kT0 = 1'700'000'000'000'000'000;   // recording start [ns]
constexpr int64_t kMs = 1'000'000;

struct Event {
  bool tick = false;
  int64_t at = 0;          // caller time when emitted
  int64_t time = 0;        // replay time
  std::string topic;       // published name
  raw::Sample::Kind kind = raw::Sample::Kind::Data;
  uint32_t value = 0;      // payload tag
  bool has_key = false;
  raw::KeyHash key{};
  uint32_t loop = 0;
};

struct Sink : PlayerSink {
  int64_t now = 0;
  std::vector<Event> events;
  bool sample(const PlayerEvent& e) override {
    Event x;
    x.at = now;
    x.time = e.time_ns;
    x.topic = e.topic->out_topic;
    x.kind = e.sample->kind;
    if (e.sample->cdr.size() >= 8) {
      for (int i = 0; i < 4; ++i) x.value |= uint32_t(e.sample->cdr[4 + i]) << (8 * i);
    }
    x.has_key = e.sample->has_key;
    x.key = e.sample->key;
    x.loop = e.loop;
    events.push_back(x);
    return true;
  }
  void clock(int64_t t) override {
    Event x;
    x.tick = true;
    x.at = now;
    x.time = t;
    events.push_back(x);
  }
  std::vector<Event> samples() const {
    std::vector<Event> s;
    for (const auto& e : events) if (!e.tick) s.push_back(e);
    return s;
  }
  std::vector<Event> ticks() const {
    std::vector<Event> s;
    for (const auto& e : events) if (e.tick) s.push_back(e);
    return s;
  }
};

/// Runs the player to its end on a fake clock that jumps to each due time (at most `max_events`).
void run(Player& p, Sink& sink, int64_t start = 0, size_t max_events = 100000) {
  sink.now = start;
  p.start(start);
  while (!p.done() && sink.events.size() < max_events) {
    const int64_t due = p.next_due();
    if (due == Player::kNever) break;
    ASSERT_GE(due, sink.now) << "due times never go back";
    sink.now = due;
    p.poll(sink.now, sink);
  }
}

class PlayerCore : public ::testing::Test {
protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("pbd_player_core_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
    path_ = (dir_ / "run.mcap").string();
    // a: 10 samples every 10 ms from 0; b: every 10 ms from 5 ms; robot/cmd_twist; keyed k (instances 1, 2,
    // then 1 disposed, 2 unregistered).
    mcap::WriterOptions wo = test::RecordingWriter::default_options();
    wo.chunk_size = 512;   // several chunks
    test::RecordingWriter w(path_, wo);
    const uint16_t a = w.topic(test::topic_of("a", "pbd::msg::ExampleSample", false, true));
    const uint16_t b = w.topic(test::topic_of("b", "pbd::msg::ExampleSample"));
    const uint16_t cmd = w.topic(test::topic_of("robot/cmd_twist", "pbd::msg::TwistCommand"));
    const uint16_t k = w.topic(test::topic_of("k", "pbd::msg::ComponentHeartbeat", true, true, true));
    for (int i = 0; i < 10; ++i) {
      w.data(a, kT0 + i * 10 * kMs, test::payload(100 + i));
      w.data(b, kT0 + i * 10 * kMs + 5 * kMs, test::payload(200 + i));
      w.data(cmd, kT0 + i * 10 * kMs + 1 * kMs, test::payload(300 + i));
    }
    key1_.fill(1);
    key2_.fill(2);
    w.keyed(k, kT0 + 2 * kMs, raw::Sample::Kind::Data, key1_, test::payload(401));
    w.keyed(k, kT0 + 3 * kMs, raw::Sample::Kind::Data, key2_, test::payload(402));
    w.keyed(k, kT0 + 52 * kMs, raw::Sample::Kind::Disposed, key1_);
    w.keyed(k, kT0 + 53 * kMs, raw::Sample::Kind::Unregistered, key2_);
    w.close();
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  PlayerOptions only(std::vector<std::string> topics) {
    PlayerOptions o;
    o.topics = std::move(topics);
    return o;
  }
  std::filesystem::path dir_;
  std::string path_;
  raw::KeyHash key1_{}, key2_{};
};

TEST_F(PlayerCore, RateOneReplaysRecordedTimingWithATickAtEverySample) {
  PlayerOptions o = only({"a", "b"});
  o.clock_period_s = 0.004;
  Player p(path_, o);
  Sink s;
  run(p, s, 5'000);
  const auto samples = s.samples();
  ASSERT_EQ(samples.size(), 20u);
  for (size_t i = 0; i < samples.size(); ++i) {
    EXPECT_EQ(samples[i].at - 5'000, samples[i].time - kT0) << i;   // due exactly at its recorded offset
    if (i) {
      EXPECT_GT(samples[i].time, samples[i - 1].time);   // log_time order across topics
    }
  }
  EXPECT_EQ(samples[0].topic, "a");
  EXPECT_EQ(samples[1].topic, "b");
  // every sample is preceded by a tick at its own log_time; the clock never goes back in one pass
  int64_t last = 0;
  for (size_t i = 0; i < s.events.size(); ++i) {
    if (s.events[i].tick) {
      EXPECT_GT(s.events[i].time, last);
      last = s.events[i].time;
    } else {
      EXPECT_EQ(last, s.events[i].time) << "sample " << i << " has its tick first";
    }
  }
  // between samples ticks come every 4 ms of replay time (grid from the window start)
  const auto ticks = s.ticks();
  EXPECT_EQ(ticks.front().time, kT0);
  for (const auto& t : ticks) {
    const int64_t off = t.time - kT0;
    EXPECT_TRUE(off % (4 * kMs) == 0 || off % (5 * kMs) == 0) << off;
  }
  EXPECT_EQ(p.stats().samples, 20u);
  EXPECT_EQ(p.stats().ticks, ticks.size());
}

TEST_F(PlayerCore, RateTwoAndHalfScaleTheCallersTime) {
  for (double rate : {2.0, 0.5}) {
    PlayerOptions o = only({"a"});
    o.rate = rate;
    Player p(path_, o);
    Sink s;
    run(p, s);
    const auto samples = s.samples();
    ASSERT_EQ(samples.size(), 10u);
    for (const auto& e : samples) {
      EXPECT_EQ(e.at, static_cast<int64_t>(static_cast<double>(e.time - kT0) / rate)) << "rate " << rate;
    }
    EXPECT_EQ(samples.back().at, static_cast<int64_t>(90 * kMs / rate));
  }
}

TEST_F(PlayerCore, LoopGoesBackToTheStartOnceWithoutABurst) {
  PlayerOptions o = only({"a"});
  o.loop = true;
  o.clock_period_s = 0.002;
  Player p(path_, o);
  Sink s;
  run(p, s, 0, 3 * 60);   // a little over two passes
  const auto samples = s.samples();
  ASSERT_GE(samples.size(), 20u);
  EXPECT_GE(p.stats().loops, 2u);
  for (size_t i = 0; i < 20; ++i) {
    EXPECT_EQ(samples[i].value, 100 + i % 10);
    EXPECT_EQ(samples[i].loop, i / 10);
    EXPECT_EQ(samples[i].time, kT0 + static_cast<int64_t>(i % 10) * 10 * kMs);   // recorded times again
  }
  // the window is the recording's [first, last + 1 ns) (b@95 ms is the last message): the second pass starts
  // then and keeps the recorded spacing — the caller's time never bunches events up
  const int64_t end = p.window_end_ns();
  EXPECT_EQ(end, kT0 + 95 * kMs + 1);
  EXPECT_EQ(samples[10].at - samples[9].at, end - samples[9].time);
  for (size_t i = 11; i < 20; ++i) EXPECT_EQ(samples[i].at - samples[i - 1].at, 10 * kMs);
  // what a clock follower sees: ticks rising within a pass, exactly one step back per loop, to the start
  int backs = 0;
  const auto ticks = s.ticks();
  for (size_t i = 1; i < ticks.size(); ++i) {
    if (ticks[i].time < ticks[i - 1].time) {
      ++backs;
      EXPECT_EQ(ticks[i].time, kT0);
      EXPECT_EQ(ticks[i - 1].time, kT0 + 94 * kMs);              // the last grid tick before the end
      EXPECT_EQ(ticks[i].at, ticks[i - 1].at + (end - ticks[i - 1].time));   // due at the end of the pass
    } else {
      EXPECT_LE(ticks[i].time - ticks[i - 1].time, 2 * kMs);   // never a jump forward past the grid
    }
  }
  EXPECT_EQ(backs, static_cast<int>(p.stats().loops));
}

TEST_F(PlayerCore, StartOffsetAndDurationCutTheWindow) {
  PlayerOptions o = only({"a", "b"});
  o.start_offset_s = 0.02;
  o.duration_s = 0.03;
  Player p(path_, o);
  EXPECT_EQ(p.window_begin_ns(), kT0 + 20 * kMs);
  EXPECT_EQ(p.window_end_ns(), kT0 + 50 * kMs);
  Sink s;
  run(p, s);
  const auto samples = s.samples();
  std::vector<uint32_t> values;
  for (const auto& e : samples) values.push_back(e.value);
  EXPECT_EQ(values, (std::vector<uint32_t>{102, 202, 103, 203, 104, 204}));
  EXPECT_EQ(samples.front().at, 0);                // the window's start is due at once
  EXPECT_EQ(samples.back().at, 25 * kMs);          // b@45 ms
  EXPECT_EQ(s.ticks().front().time, kT0 + 20 * kMs);
  o.start_offset_s = 1.0;   // past the end
  try {
    Player bad(path_, o);
    FAIL() << "an offset past the end is refused";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("past the recording's end"), std::string::npos) << e.what();
  }
}

TEST_F(PlayerCore, StartPausedThenStepEmitsOneSampleAtATime) {
  PlayerOptions o = only({"a", "b"});
  o.start_paused = true;
  Player p(path_, o);
  Sink s;
  p.start(0);
  EXPECT_TRUE(p.paused());
  EXPECT_EQ(p.next_due(), Player::kNever);
  EXPECT_EQ(p.poll(1'000'000'000, s), 0u);
  EXPECT_TRUE(s.events.empty());
  for (uint32_t i = 0; i < 3; ++i) {
    const size_t before = s.samples().size();
    s.now = 1000 * (i + 1);
    ASSERT_TRUE(p.step(s.now, s));
    ASSERT_EQ(s.samples().size(), before + 1);
    EXPECT_EQ(s.events.size() >= 2 ? s.events[s.events.size() - 2].tick : false, true) << "its tick first";
    EXPECT_EQ(s.events[s.events.size() - 2].time, s.events.back().time);
    EXPECT_EQ(p.replay_time(s.now + 1'000'000'000), s.events.back().time) << "stays paused at the sample";
  }
  EXPECT_EQ(s.samples()[0].value, 100u);
  EXPECT_EQ(s.samples()[1].value, 200u);
  EXPECT_EQ(s.samples()[2].value, 101u);   // a@10 ms
  // resume: from the sample stepped to, with the recorded spacing from the resume time
  s.now = 50'000;
  p.resume(s.now);
  while (s.samples().size() < 4) {
    s.now = p.next_due();
    p.poll(s.now, s);
  }
  EXPECT_EQ(s.samples()[3].value, 201u);   // b@15 ms: 5 ms after a@10 ms
  EXPECT_EQ(s.samples()[3].at, 50'000 + 5 * kMs);
  p.pause(s.now + 1);
  EXPECT_EQ(p.next_due(), Player::kNever);
}

TEST_F(PlayerCore, TopicFilterExcludeAndRemap) {
  PlayerOptions o;
  o.exclude = {"b", "k"};
  o.remap = {{"a", "replay/a"}};
  Player p(path_, o);
  ASSERT_EQ(p.topics().size(), 1u);
  EXPECT_EQ(p.topics()[0].info.topic, "a");
  EXPECT_EQ(p.topics()[0].out_topic, "replay/a");
  EXPECT_TRUE(p.topics()[0].info.qos.reliable);
  EXPECT_EQ(p.topics()[0].recorded, 10u);
  Sink s;
  run(p, s);
  for (const auto& e : s.samples()) EXPECT_EQ(e.topic, "replay/a");
  EXPECT_EQ(s.samples().size(), 10u);
  try {
    Player bad(path_, only({"nope"}));
    FAIL();
  } catch (const Error& e) {
    const std::string w = e.what();
    EXPECT_NE(w.find("topic `nope` is not in the recording"), std::string::npos) << w;
    EXPECT_NE(w.find(path_), std::string::npos) << w;
  }
  o = PlayerOptions{};
  o.remap = {{"a", ""}};
  EXPECT_THROW(Player(path_, o), Error);
  o = PlayerOptions{};
  o.rate = 0;
  try {
    Player bad(path_, o);
    FAIL();
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("rate = 0"), std::string::npos) << e.what();
  }
}

TEST(CommandTopics, TheSetThatMovesARobot) {
  for (const char* t : {"robot/cmd_twist", "robot/cmd_joint_velocity", "robot/control", "executor/control", "sim/hand",
                        "perturbation/events", "lab2/robot/cmd_twist", "cell/a/robot/control"}) {
    EXPECT_TRUE(is_command_topic(t)) << t;
  }
  for (const char* t : {"robot/state", "models/ds", "task/target", "safety/status", "executor/status", "robot/cmd",
                        "robot/cmd_twist/extra", "xrobot/control", "robot/controls", "system/clock"}) {
    EXPECT_FALSE(is_command_topic(t)) << t;
  }
}

TEST_F(PlayerCore, CommandTopicsAreWithheldUnlessAsked) {
  {
    Player p(path_, PlayerOptions{});
    for (const auto& t : p.topics()) EXPECT_NE(t.info.topic, "robot/cmd_twist");
    bool said = false;
    for (const auto& s : p.skipped()) said |= s.find("`robot/cmd_twist`: command topic") != std::string::npos;
    EXPECT_TRUE(said);
    Sink s;
    run(p, s);
    for (const auto& e : s.samples()) EXPECT_NE(e.topic, "robot/cmd_twist");
  }
  {   // remapping onto a command topic is a command topic too
    PlayerOptions o = only({"a"});
    o.remap = {{"a", "robot/control"}};
    EXPECT_THROW(Player(path_, o), Error);
    o.publish_commands = true;
    Player p(path_, o);
    EXPECT_EQ(p.topics()[0].out_topic, "robot/control");
  }
  {
    PlayerOptions o = only({"robot/cmd_twist"});
    o.publish_commands = true;
    Player p(path_, o);
    Sink s;
    run(p, s);
    EXPECT_EQ(s.samples().size(), 10u);
  }
}

TEST_F(PlayerCore, KeyedSamplesCarryTheRecordedInstancesAndDisposes) {
  Player p(path_, only({"k"}));
  ASSERT_EQ(p.topics().size(), 1u);
  EXPECT_TRUE(p.topics()[0].info.keyed);
  EXPECT_NE(p.topics()[0].instance_channel_id, 0);
  Sink s;
  run(p, s);
  const auto e = s.samples();
  ASSERT_EQ(e.size(), 4u);
  EXPECT_EQ(e[0].kind, raw::Sample::Kind::Data);
  EXPECT_EQ(e[0].value, 401u);
  EXPECT_EQ(e[0].key, key1_);
  EXPECT_EQ(e[1].key, key2_);
  EXPECT_EQ(e[2].kind, raw::Sample::Kind::Disposed);
  EXPECT_EQ(e[2].key, key1_);
  EXPECT_EQ(e[2].time, kT0 + 52 * kMs);
  EXPECT_EQ(e[3].kind, raw::Sample::Kind::Unregistered);
  EXPECT_EQ(e[3].key, key2_);
  for (const auto& x : e) EXPECT_TRUE(x.has_key);
  EXPECT_EQ(p.stats().disposes, 1u);
  EXPECT_EQ(p.stats().unregisters, 1u);
}

TEST_F(PlayerCore, DamagedFilesAreRefusedNamingFileAndOffset) {
  const std::string junk = (dir_ / "junk.mcap").string();
  std::ofstream(junk) << "this is not an MCAP file at all, not even close";
  try {
    Player p(junk, PlayerOptions{});
    FAIL();
  } catch (const mcap::Error& e) {
    EXPECT_NE(std::string(e.what()).find("junk.mcap"), std::string::npos) << e.what();
  }
  // truncated at random offsets: refused at open (no summary), naming recover
  const auto full = std::filesystem::file_size(path_);
  std::mt19937 rng(11);
  for (int i = 0; i < 8; ++i) {
    const std::string cut = (dir_ / ("cut" + std::to_string(i) + ".mcap")).string();
    std::filesystem::copy_file(path_, cut, std::filesystem::copy_options::overwrite_existing);
    std::filesystem::resize_file(cut, std::uniform_int_distribution<uint64_t>(0, full - 1)(rng));
    try {
      Player p(cut, PlayerOptions{});
      FAIL() << "a truncated file opened";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("pbd bag recover"), std::string::npos) << e.what();
    } catch (const mcap::Error& e) {
      EXPECT_NE(std::string(e.what()).find("cut"), std::string::npos) << e.what();   // too short to be MCAP
    }
  }
  // a corrupt chunk (one payload byte flipped: its CRC fails) opens, then the replay stops at it with the offset
  mcap::Reader r(path_);
  ASSERT_GE(r.summary().chunk_indexes.size(), 2u);
  const auto& ci = r.summary().chunk_indexes[1];
  const std::string bad = (dir_ / "bad.mcap").string();
  std::filesystem::copy_file(path_, bad, std::filesystem::copy_options::overwrite_existing);
  {
    std::fstream f(bad, std::ios::in | std::ios::out | std::ios::binary);
    const auto at = static_cast<std::streamoff>(ci.chunk_start_offset + ci.chunk_length - 20);
    f.seekg(at);
    char c = 0;
    f.read(&c, 1);
    c = static_cast<char>(c ^ 0x5A);
    f.seekp(at);
    f.write(&c, 1);
  }
  PlayerOptions o;
  o.window_s = 0.005;   // read in small windows: the damage is met mid-replay
  Player p(bad, o);
  Sink s;
  try {
    run(p, s);
    FAIL() << "a corrupt chunk was replayed";
  } catch (const mcap::Error& e) {
    EXPECT_EQ(e.offset(), ci.chunk_start_offset) << e.what();
    EXPECT_NE(std::string(e.what()).find("bad.mcap"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(p.done());
  EXPECT_FALSE(s.samples().empty()) << "what came before the damage was replayed";
}

TEST_F(PlayerCore, RandomlyDamagedFilesNeverCrashTheReplay) {
  // 300 copies with 1..8 random bytes overwritten (seeded): each either refuses to open or stops with an error naming
  // the file, or replays to its end — never a crash, a hang or an unbounded allocation.
  std::ifstream in(path_, std::ios::binary);
  const std::vector<char> good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::mt19937 rng(2026);
  const std::string bad = (dir_ / "fuzz.mcap").string();
  int refused = 0, stopped = 0, played = 0;
  for (int i = 0; i < 300; ++i) {
    std::vector<char> b = good;
    const int n = std::uniform_int_distribution<int>(1, 8)(rng);
    for (int k = 0; k < n; ++k) {
      b[std::uniform_int_distribution<size_t>(0, b.size() - 1)(rng)] = static_cast<char>(rng());
    }
    std::ofstream(bad, std::ios::binary | std::ios::trunc).write(b.data(), static_cast<std::streamsize>(b.size()));
    std::unique_ptr<Player> p;
    try {
      PlayerOptions o;
      o.publish_commands = true;
      o.window_s = 0.02;
      p = std::make_unique<Player>(bad, o);
    } catch (const mcap::Error& e) {
      EXPECT_NE(std::string(e.what()).find("fuzz.mcap"), std::string::npos) << e.what();
      ++refused;
      continue;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("fuzz.mcap"), std::string::npos) << e.what();
      ++refused;
      continue;
    }
    Sink s;
    try {
      run(*p, s, 0, 10000);
      EXPECT_TRUE(p->done()) << "copy " << i << " ended";
      ++played;
    } catch (const mcap::Error& e) {
      EXPECT_NE(std::string(e.what()).find("fuzz.mcap"), std::string::npos) << e.what();
      ++stopped;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find("fuzz.mcap"), std::string::npos) << e.what();
      ++stopped;
    }
  }
  std::printf("damaged copies: %d refused at open, %d stopped with an error, %d played\n", refused, stopped, played);
  EXPECT_GT(refused + stopped, 0);
}

}  // namespace
}  // namespace pbd::bag
