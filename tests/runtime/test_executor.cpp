// Executors: serialisation, inline vs queued delivery, FakeClock timers.
#include "test_components.hpp"

#include <pbd/examples/example_sink.hpp>
#include <pbd/examples/example_source.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <future>

namespace pbd::test {
namespace {

TEST(Executor, CallbacksOfOneComponentNeverOverlap) {
  // Two sources write from their own executor threads (intra-process delivery runs in the writer's
  // thread), and the probe's own 1 ms timer competes too: the probe must see one callback at a time.
  auto comp = make_composition(
      100, {make_process("p", {make_instance("test_probe", "probe", {{"work_us", int64_t{200}}, {"timer_ms", 1.0}}),
                               make_instance("example_source", "a", {{"rate_hz", 500.0}, {"count", int64_t{200}}}),
                               make_instance("example_source", "b", {{"rate_hz", 500.0}, {"count", int64_t{200}}})})});
  ProcessHost host(comp, "p", quiet_options());
  ASSERT_TRUE(host.start().ok);
  auto* probe = dynamic_cast<TestProbe*>(host.component("probe"));
  ASSERT_NE(probe, nullptr);
  EXPECT_TRUE(wait_until([&] { return probe->seqs().size() >= 300; }));
  EXPECT_EQ(probe->overlaps(), 0);
  EXPECT_GT(probe->ticks(), 0);
  host.shutdown();
}

TEST(Executor, QueuedByDefaultOnTheReadersOwnThread) {
  auto comp = make_composition(
      101, {make_process("p", {make_instance("test_probe", "writer", {}, {{"out", "test/relay"}}),
                               make_instance("test_probe", "reader", {}, {{"in", "test/relay"}})})});
  ProcessHost host(comp, "p", quiet_options());
  ASSERT_TRUE(host.start().ok);
  auto* writer = dynamic_cast<TestProbe*>(host.component("writer"));
  auto* reader = dynamic_cast<TestProbe*>(host.component("reader"));
  const auto reader_thread = reader->executor_thread();
  ASSERT_NE(writer->executor_thread(), reader_thread);
  for (uint64_t s = 0; s < 5; ++s) {
    writer->post_write(s);
  }
  ASSERT_TRUE(wait_until([&] { return reader->seqs().size() == 5; }));
  EXPECT_EQ(reader->seqs(), (std::vector<uint64_t>{0, 1, 2, 3, 4}));
  for (const auto& t : reader->threads()) {
    EXPECT_EQ(t, reader_thread);   // never on the writer's (or a Fast DDS) thread
  }
  host.shutdown();
}

TEST(Executor, InlineOptInWhenIdleQueuedWhenBusyInOrder) {
  auto comp = make_composition(
      105, {make_process("p", {make_instance("test_probe", "writer", {}, {{"out", "test/relay"}}),
                               make_instance("test_inline_probe", "reader", {}, {{"in", "test/relay"}})})});
  ProcessHost host(comp, "p", quiet_options());
  ASSERT_TRUE(host.start().ok);
  auto* writer = dynamic_cast<TestProbe*>(host.component("writer"));
  auto* reader = dynamic_cast<TestProbe*>(host.component("reader"));
  const auto writer_thread = writer->executor_thread();
  const auto reader_thread = reader->executor_thread();
  ASSERT_NE(writer_thread, reader_thread);
  // Matched first: a sample written before would reach the reader later, repaired on a Fast DDS thread.
  ASSERT_TRUE(wait_until([&] { return reader->in_matched() == 1 && writer->out_matched() == 1; }));

  // Idle reader: a sample is delivered inline, on the writer's thread, before write() returns. (Right
  // after matching, Fast DDS may still hand an early sample over on one of its own threads, or the
  // reader may still be working off an activation task: up to 10 samples, one at a time, until one is.)
  size_t n = 0;
  bool inline_seen = false;
  for (; n < 10 && !inline_seen; ++n) {
    writer->post_write(n);
    ASSERT_TRUE(wait_until([&] { return reader->seqs().size() == n + 1; }));
    reader->executor_thread();   // the reader is idle again
    inline_seen = reader->threads()[n] == writer_thread;
  }
  EXPECT_TRUE(inline_seen) << "no sample was delivered inline on the writer's thread";

  // Busy reader: samples are queued and delivered later, in order, on the reader's own thread.
  auto release = reader->block();
  for (uint64_t s = n; s < n + 5; ++s) {
    writer->post_write(s);
  }
  writer->executor_thread();   // the writer has written all five
  EXPECT_EQ(reader->seqs().size(), n);
  release();
  ASSERT_TRUE(wait_until([&] { return reader->seqs().size() == n + 5; }));
  std::vector<uint64_t> expected;
  for (uint64_t s = 0; s < n + 5; ++s) {
    expected.push_back(s);
  }
  EXPECT_EQ(reader->seqs(), expected);
  for (size_t i = n; i < n + 5; ++i) {
    EXPECT_EQ(reader->threads()[i], reader_thread);
  }
  host.shutdown();
}

TEST(Executor, SelfDeliveryIsQueuedNotReentrant) {
  // A component reading its own output: the delivery would re-enter it, so it is queued.
  auto comp = make_composition(102, {make_process("p", {make_instance("test_probe", "loop", {}, {{"out", "test/loop"},
                                                                                                  {"in", "test/loop"}})})});
  ProcessHost host(comp, "p", quiet_options());
  ASSERT_TRUE(host.start().ok);
  auto* loop = dynamic_cast<TestProbe*>(host.component("loop"));
  loop->post_write(42);
  ASSERT_TRUE(wait_until([&] { return loop->seqs().size() == 1; }));
  EXPECT_EQ(loop->seqs()[0], 42u);
  EXPECT_EQ(loop->overlaps(), 0);
  host.shutdown();
}

TEST(FakeClock, TimersFireDeterministicallyOnAdvance) {
  auto clock = std::make_shared<FakeClock>();
  auto comp = make_composition(103, {make_process("p", {make_instance("test_probe", "probe", {{"timer_ms", 100.0}})})});
  auto opts = quiet_options();
  opts.clock = clock;
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  auto* probe = dynamic_cast<TestProbe*>(host.component("probe"));
  EXPECT_EQ(probe->ticks(), 0);
  clock->advance(std::chrono::milliseconds(99));
  EXPECT_EQ(probe->ticks(), 0);
  clock->advance(std::chrono::milliseconds(1));
  EXPECT_EQ(probe->ticks(), 1);
  clock->advance(std::chrono::milliseconds(350));
  EXPECT_EQ(probe->ticks(), 4);

  // after() and cancel(), and the time a timer sees is its due time.
  std::vector<int64_t> seen;
  const int64_t t0 = clock->now_ns();
  TimerId once = 0, cancelled = 0;
  probe->post_fn([&] {
    once = probe->context().after(std::chrono::milliseconds(30), [&] { seen.push_back(clock->now_ns() - t0); });
    cancelled = probe->context().after(std::chrono::milliseconds(20), [&] { seen.push_back(-1); });
  });
  probe->executor_thread();   // the post ran
  probe->context().cancel(cancelled);
  clock->advance(std::chrono::milliseconds(100));
  EXPECT_EQ(seen, (std::vector<int64_t>{30'000'000}));
  EXPECT_EQ(probe->ticks(), 5);
  host.shutdown();
}

TEST(FakeClock, FlushWaitsForTheTasksQueuedBeforeIt) {
  // What a topic clock does before time goes back: the work queued on the old timeline runs on it first.
  auto clock = std::make_shared<FakeClock>();
  auto comp = make_composition(106, {make_process("p", {make_instance("test_probe", "probe", {})})});
  auto opts = quiet_options();
  opts.clock = clock;
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  auto* probe = dynamic_cast<TestProbe*>(host.component("probe"));
  std::promise<void> release;
  std::shared_future<void> released = release.get_future().share();
  std::atomic<bool> second_ran{false};
  probe->post_fn([released] { released.wait(); });   // a busy component
  probe->post_fn([&] { second_ran = true; });         // queued behind it
  EXPECT_FALSE(clock->flush(std::chrono::milliseconds(50))) << "the component is still busy";
  EXPECT_FALSE(second_ran.load());
  release.set_value();
  EXPECT_TRUE(clock->flush(std::chrono::milliseconds(5000)));
  EXPECT_TRUE(second_ran.load()) << "flush returned only after the task queued before it ran";
  host.shutdown();
  EXPECT_TRUE(clock->flush(std::chrono::milliseconds(50))) << "nothing left to wait for once the executors stopped";
}

TEST(FakeClock, SourceToSinkWithoutSleeping) {
  auto clock = std::make_shared<FakeClock>();
  auto comp = make_composition(
      104, {make_process("p", {make_instance("example_sink", "sink", {{"expected_count", int64_t{20}}}),
                               make_instance("example_source", "source",
                                             {{"rate_hz", 100.0}, {"count", int64_t{20}}, {"payload_bytes", int64_t{100}}})})});
  auto opts = quiet_options();
  opts.clock = clock;
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  auto* sink = dynamic_cast<examples::ExampleSink*>(host.component("sink"));
  auto* source = dynamic_cast<examples::ExampleSource*>(host.component("source"));
  // Matching of local endpoints is asynchronous in Fast DDS: a volatile reader misses what was
  // written before it matched. Wait for it (real time) before moving the fake time.
  ASSERT_TRUE(wait_until([&] { return source->matched() == 1 && sink->matched() == 1; }));
  clock->advance(std::chrono::milliseconds(100));   // exactly 10 ticks
  EXPECT_EQ(source->sent(), 10u);
  ASSERT_TRUE(wait_until([&] { return sink->summary().ok == 10; }));   // delivery itself is DDS's
  clock->advance(std::chrono::seconds(1));
  EXPECT_EQ(source->sent(), 20u);
  ASSERT_TRUE(wait_until([&] { return sink->summary().ok == 20; }));
  const auto s = sink->summary();
  EXPECT_EQ(s.ok, 20u);
  EXPECT_EQ(s.bad, 0u);
  EXPECT_TRUE(s.complete);
  host.shutdown();
}

}  // namespace
}  // namespace pbd::test
