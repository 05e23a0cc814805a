// The runtime for real components: recovery, motion arming, bounded queues, timers and loops, clocks
// (monotonic, topic/lockstep), staleness, fd watches, SIGPIPE, real-time settings. DDS domains 132..149.
#include "test_components.hpp"

#include <pbd/examples/example_sink.hpp>
#include <pbd/examples/example_source.hpp>

#include <gtest/gtest.h>

#include <fastdds/dds/domain/DomainParticipant.hpp>
#include <fastdds/dds/domain/DomainParticipantFactory.hpp>

#include <pthread.h>
#include <sched.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cstring>

namespace pbd::test {
namespace {

const ComponentStatusView* find(const std::vector<ComponentStatusView>& v, const std::string& name) {
  for (const auto& s : v) {
    if (s.name == name) {
      return &s;
    }
  }
  return nullptr;
}

HostOptions silent() {
  auto o = quiet_options();
  if (!std::getenv("PBD_TEST_VERBOSE")) {
    o.log_sink = [](Logger::Level, const std::string&, const std::string&) {};
  }
  return o;
}

// ---------------------------------------------------------------------------------------------------
// Failure and recovery

TEST(Recovery, ThrowingComponentRecoversWhileItsNeighbourKeepsReceiving) {
  auto comp = make_composition(
      132, {make_process("p", {make_instance("test_probe", "fragile", {{"throw_at", int64_t{3}}}),
                               make_instance("example_sink", "sink", {{"expected_count", int64_t{60}}}),
                               make_instance("example_source", "source",
                                             {{"rate_hz", 100.0}, {"count", int64_t{60}}, {"wait_for_readers", int64_t{2}}})})});
  comp.processes[0].recovery.backoff_initial_s = 0.05;
  std::atomic<int> fatal{0};
  auto opts = silent();
  opts.on_fatal = [&](const std::string&) { fatal.fetch_add(1); };
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  auto* sink = dynamic_cast<examples::ExampleSink*>(host.component("sink"));
  auto* fragile = dynamic_cast<TestProbe*>(host.component("fragile"));
  ASSERT_TRUE(wait_until([&] { return sink->summary().complete; }));
  ASSERT_TRUE(wait_until([&] { return find(host.status(), "fragile")->recoveries == 1; }));
  const auto st = host.status();
  const auto* f = find(st, "fragile");
  EXPECT_EQ(f->state, LifecycleState::Active);
  EXPECT_EQ(f->errors, 1u);
  EXPECT_EQ(fragile->configures(), 2);   // configured again by the recovery
  // It received samples after its recovery (the stream went on: seqs after 3).
  ASSERT_TRUE(wait_until([&] { return !fragile->seqs().empty() && fragile->seqs().back() > 10; }));
  EXPECT_EQ(find(st, "sink")->state, LifecycleState::Active);
  EXPECT_EQ(find(st, "sink")->errors, 0u);
  EXPECT_EQ(fatal.load(), 0);
  EXPECT_EQ(host.error_count(), 1u);
}

TEST(Recovery, RecoveredCommandingComponentStaysIdleUntilStarted) {
  auto comp = make_composition(133, {make_process("p", {make_instance("test_commander", "cmd"),
                                                        make_instance("test_talker", "talker", {},
                                                                      {{"out", "test/start"}}),
                                                        make_instance("test_talker", "crasher", {},
                                                                      {{"out", "test/crash"}})})});
  comp.processes[0].recovery.backoff_initial_s = 0.05;
  ProcessHost host(comp, "p", silent());
  ASSERT_TRUE(host.start().ok);
  auto* cmd = dynamic_cast<TestCommander*>(host.component("cmd"));
  auto* start = dynamic_cast<TestTalker*>(host.component("talker"));
  auto* crash = dynamic_cast<TestTalker*>(host.component("crasher"));

  // Active but not started: it tries to command and is refused.
  ASSERT_TRUE(wait_until([&] { return cmd->not_armed() >= 5; }));
  EXPECT_EQ(cmd->ok(), 0);
  ASSERT_EQ(start->say(1), WriteResult::Ok);
  ASSERT_TRUE(wait_until([&] { return cmd->ok() >= 5; }));
  EXPECT_TRUE(find(host.status(), "cmd")->motion_armed);

  // It fails and is recovered: active again, but disarmed — motion only after a new explicit start.
  ASSERT_EQ(crash->say(2), WriteResult::Ok);
  ASSERT_TRUE(wait_until([&] { return find(host.status(), "cmd")->recoveries == 1; }));
  const int ok_after_recovery = cmd->ok();
  const int refused_before = cmd->not_armed();
  ASSERT_TRUE(wait_until([&] { return cmd->not_armed() >= refused_before + 10; }));
  EXPECT_EQ(cmd->ok(), ok_after_recovery) << "a recovered commanding component moved by itself";
  EXPECT_FALSE(find(host.status(), "cmd")->motion_armed);
  ASSERT_EQ(start->say(3), WriteResult::Ok);
  ASSERT_TRUE(wait_until([&] { return cmd->ok() >= ok_after_recovery + 5; }));
}

TEST(Recovery, ExitPolicyAndExhaustedRecoveriesAskTheProcessToExit) {
  for (const auto policy : {ErrorPolicy::Exit, ErrorPolicy::Recover}) {
    // Recover with max_attempts 0: the first error already exhausts the recoveries.
    auto comp = make_composition(134, {make_process("p", {make_instance("test_probe", "probe"),
                                                          make_instance("test_talker", "talker")})});
    comp.processes[0].on_component_error = policy;
    comp.processes[0].recovery.max_attempts = 0;
    std::mutex m;
    std::vector<std::string> why;
    auto opts = silent();
    opts.on_fatal = [&](const std::string& w) {
      std::lock_guard<std::mutex> lock(m);
      why.push_back(w);
    };
    ProcessHost host(comp, "p", opts);
    ASSERT_TRUE(host.start().ok);
    dynamic_cast<TestProbe*>(host.component("probe"))->context().fail("broken on purpose");
    ASSERT_TRUE(wait_until([&] {
      std::lock_guard<std::mutex> lock(m);
      return !why.empty();
    }));
    std::lock_guard<std::mutex> lock(m);
    ASSERT_EQ(why.size(), 1u);
    EXPECT_NE(why[0].find("component `probe` (test_probe)"), std::string::npos) << why[0];
    EXPECT_NE(why[0].find("broken on purpose"), std::string::npos) << why[0];
    EXPECT_NE(why[0].find(policy == ErrorPolicy::Exit ? "on_component_error: exit" : "gave up after 0 recoveries"),
              std::string::npos)
        << why[0];
  }
}

TEST(Lifecycle, ExceptionsInDeactivateAndShutdownAreCaughtAndReported) {
  auto comp = make_composition(135, {make_process("p", {make_instance("test_probe", "d", {{"throw_deactivate", true}}),
                                                        make_instance("test_probe", "s", {{"throw_shutdown", true}})})});
  comp.processes[0].on_component_error = ErrorPolicy::Stay;
  std::mutex m;
  std::vector<std::string> errors;
  auto opts = silent();
  opts.log_sink = [&](Logger::Level level, const std::string& prefix, const std::string& msg) {
    if (level == Logger::Level::Error) {
      std::lock_guard<std::mutex> lock(m);
      errors.push_back(prefix + " " + msg);
    }
  };
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  host.deactivate_all();
  const auto st = host.status();
  const auto* d = find(st, "d");
  EXPECT_EQ(d->state, LifecycleState::Error);
  EXPECT_NE(d->reason.find("on_deactivate: deactivation refused"), std::string::npos) << d->reason;
  host.shutdown();
  EXPECT_EQ(host.error_count(), 0u);   // the cores are gone after shutdown; the log has both
  std::lock_guard<std::mutex> lock(m);
  bool deact = false, shut = false;
  for (const auto& e : errors) {
    deact = deact || e.find("[p/d] on_deactivate: deactivation refused") != std::string::npos;
    shut = shut || e.find("[p/s] on_shutdown: shutdown refused") != std::string::npos;
  }
  EXPECT_TRUE(deact);
  EXPECT_TRUE(shut);
}

// ---------------------------------------------------------------------------------------------------
// Bounded queues

TEST(Executor, PostQueueIsBoundedAndPostedTasksNeverRunInError) {
  auto comp = make_composition(136, {make_process("p", {make_instance("test_probe", "probe")})});
  comp.processes[0].on_component_error = ErrorPolicy::Stay;
  ProcessHost host(comp, "p", silent());
  ASSERT_TRUE(host.start().ok);
  auto* probe = dynamic_cast<TestProbe*>(host.component("probe"));
  Context& ctx = probe->context();
  auto release = probe->block();
  std::atomic<int> ran{0};
  int accepted = 0;
  for (int i = 0; i < 10005; ++i) {
    accepted += ctx.post([&] { ran.fetch_add(1); }) ? 1 : 0;
  }
  EXPECT_EQ(accepted, 10000);
  EXPECT_EQ(find(host.status(), "probe")->posts_dropped, 5u);
  ctx.fail("stop here");          // queued tasks are dropped, new ones refused
  EXPECT_FALSE(ctx.post([&] { ran.fetch_add(1); }));
  release();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(ran.load(), 0);
  EXPECT_EQ(find(host.status(), "probe")->posts_dropped, 10006u);
}

TEST(Input, BestEffortOverflowIsCountedNeverSilent) {
  // A keep-last-1 best-effort state input of a busy component: its queue holds depth × 8 samples for a
  // keyed type (8 here); when full the newest wins and every sample it replaced is counted as dropped
  // (input, system/heartbeat): nothing is lost without a count.
  auto comp = make_composition(137, {make_process("p", {make_instance("test_talker", "talker"),
                                                        make_instance("test_probe", "probe")})});
  ProcessHost host(comp, "p", silent());
  ASSERT_TRUE(host.start().ok);
  auto* talker = dynamic_cast<TestTalker*>(host.component("talker"));
  auto* probe = dynamic_cast<TestProbe*>(host.component("probe"));
  auto release = probe->block();
  for (uint64_t s = 1; s <= 20; ++s) {
    ASSERT_EQ(talker->state(s), WriteResult::Ok);   // same participant: taken before write() returns
  }
  release();
  ASSERT_TRUE(wait_until([&] { return probe->state_seqs().size() == 8; }));
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(probe->state_seqs(), (std::vector<uint64_t>{13, 14, 15, 16, 17, 18, 19, 20}));
  EXPECT_EQ(probe->state_dropped(), 12u);
  EXPECT_EQ(find(host.status(), "probe")->samples_dropped, 12u);
}

// ---------------------------------------------------------------------------------------------------
// Timers and loops

TEST(Timers, TimerCancelledInsideACallbackNeverFiresAgain) {
  auto comp = make_composition(138, {make_process("p", {make_instance("test_probe", "probe")})});
  ProcessHost host(comp, "p", silent());
  ASSERT_TRUE(host.start().ok);
  Context& ctx = dynamic_cast<TestProbe*>(host.component("probe"))->context();
  std::atomic<bool> cancelled{false};
  std::atomic<int> after_cancel{0}, fired{0};
  // B fires every millisecond on the executor thread; the loop (its own thread, serialised with the
  // executor) cancels B and then stays inside the component for 30 ms, while the executor has B due.
  const TimerId b = ctx.every(std::chrono::milliseconds(1), [&] {
    fired.fetch_add(1);
    if (cancelled.load()) {
      after_cancel.fetch_add(1);
    }
  });
  TimerId loop = 0;
  std::atomic<int> loops{0};
  loop = ctx.loop(std::chrono::milliseconds(50), [&] {
    if (loops.fetch_add(1) == 0) {
      ctx.cancel(b);
      cancelled.store(true);
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
    }
  });
  ASSERT_TRUE(wait_until([&] { return loops.load() >= 3; }));
  EXPECT_GT(fired.load(), 0);
  EXPECT_EQ(after_cancel.load(), 0) << "timer B ran after cancel() had returned";
  // A loop that cancels itself: it never runs again.
  std::atomic<int> self_runs{0};
  TimerId self = 0;
  std::atomic<bool> self_set{false};
  self = ctx.loop(std::chrono::milliseconds(2), [&] {
    self_runs.fetch_add(1);
    while (!self_set.load()) {
    }
    ctx.cancel(self);
  });
  self_set.store(true);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(self_runs.load(), 1);
  ctx.cancel(loop);
}

TEST(Timers, FakeClockOneShotCancelledByAnEarlierTimerNeverFires) {
  auto clock = std::make_shared<FakeClock>();
  auto comp = make_composition(139, {make_process("p", {make_instance("test_probe", "probe")})});
  auto opts = silent();
  opts.clock = clock;
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  Context& ctx = dynamic_cast<TestProbe*>(host.component("probe"))->context();
  int b_runs = 0, a_runs = 0;
  TimerId b = 0;
  ctx.after(std::chrono::milliseconds(10), [&] {
    ++a_runs;
    ctx.cancel(b);
  });
  b = ctx.after(std::chrono::milliseconds(10), [&] { ++b_runs; });   // same due time, after A
  clock->advance(std::chrono::milliseconds(20));
  EXPECT_EQ(a_runs, 1);
  EXPECT_EQ(b_runs, 0);
}

/// A system clock whose wall time the test can step (NTP, an operator): timers must not care.
class SteppableWallClock : public SystemClock {
public:
  int64_t now_ns() const override { return SystemClock::now_ns() + offset.load(); }
  std::atomic<int64_t> offset{0};
};

TEST(Clock, WallClockStepDoesNotDelayTimersOrLoops) {
  auto clock = std::make_shared<SteppableWallClock>();
  auto comp = make_composition(140, {make_process("p", {make_instance("test_probe", "probe")})});
  auto opts = silent();
  opts.clock = clock;
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  Context& ctx = dynamic_cast<TestProbe*>(host.component("probe"))->context();
  std::atomic<int> timer{0}, loop{0};
  ctx.every(std::chrono::milliseconds(10), [&] { timer.fetch_add(1); });
  const TimerId l = ctx.loop(std::chrono::milliseconds(10), [&] { loop.fetch_add(1); });
  ASSERT_TRUE(wait_until([&] { return timer.load() >= 3 && loop.load() >= 3; }));
  clock->offset.store(-3600LL * 1'000'000'000);   // the wall clock jumps back one hour
  const int t0 = timer.load(), l0 = loop.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_GE(timer.load() - t0, 15) << "a timer stalled after a wall-clock step";
  EXPECT_GE(loop.load() - l0, 15) << "a loop stalled after a wall-clock step";
  clock->offset.store(3600LL * 1'000'000'000);    // and forward: no burst of catch-up calls
  const int t1 = timer.load();
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_LE(timer.load() - t1, 15);
  ctx.cancel(l);
}

TEST(Loop, FixedRateLoopCountsOverrunsAndSkipsPassedDeadlines) {
  auto comp = make_composition(141, {make_process("p", {make_instance("test_probe", "probe")})});
  ProcessHost host(comp, "p", silent());
  ASSERT_TRUE(host.start().ok);
  Context& ctx = dynamic_cast<TestProbe*>(host.component("probe"))->context();
  std::atomic<int> n{0};
  // Every 4th iteration takes 25 ms of a 10 ms period: an overrun that passes two deadlines.
  const TimerId l = ctx.loop(std::chrono::milliseconds(10), [&] {
    if (n.fetch_add(1) % 4 == 3) {
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
    }
  });
  ASSERT_TRUE(wait_until([&] { return n.load() >= 12; }));
  ctx.cancel(l);
  const LoopStats s = ctx.loop_stats(l);
  EXPECT_GE(s.iterations, 12u);
  EXPECT_GE(s.overruns, 3u);
  EXPECT_GE(s.skipped, 6u);                // each forced overrun (25 ms past a 10 ms deadline) skips two deadlines
  EXPECT_EQ(s.period_ns, 10'000'000);
  EXPECT_GT(s.late_max_ns, 0);
  EXPECT_LT(s.late_p50_ns, 5'000'000);    // not late by whole periods: the passed deadlines were skipped
  EXPECT_EQ(find(host.status(), "probe")->loop.iterations, 0u);   // cancelled: no loop left to report
}

// A process on a topic clock follows the time a publisher sends; in lockstep the publisher waits for its
// acknowledgement, so the loop runs exactly once per period of published time, at exactly those times.
TEST(Clock, TopicClockProcessRunsALoopInLockstep) {
  auto comp = make_composition(142, {make_process("follower", {make_instance("test_probe", "probe")})});
  comp.processes[0].clock.kind = ClockKind::Topic;
  ProcessHost host(comp, "follower", silent());
  ASSERT_EQ(host.clock().kind(), ClockKind::Topic);
  ASSERT_TRUE(host.start().ok);
  Context& ctx = dynamic_cast<TestProbe*>(host.component("probe"))->context();
  std::mutex m;
  std::vector<int64_t> times;
  const TimerId l = ctx.loop(std::chrono::milliseconds(10), [&] {
    std::lock_guard<std::mutex> lock(m);
    times.push_back(ctx.clock().now_ns());
  });

  auto* participant = create_participant(comp, "local", "test-clock-master");
  {
    ClockPublisher clock(participant, "test");
    ASSERT_TRUE(wait_until([&] { return clock.followers() == 1; }));
    const int64_t t0 = 1'800'000'000'000'000'000;
    // The first tick re-bases the follower's timeline (its loop is due 10 ms after t0), then 100 ticks
    // of 10 ms each: exactly 100 iterations. (Matching is not symmetric in time: t0 is published again
    // until the follower has acknowledged it; a repeated t0 changes nothing.)
    int first = 0;
    for (int i = 0; i < 50 && first == 0; ++i) {
      first = clock.publish(t0, true, std::chrono::milliseconds(200));
    }
    ASSERT_EQ(first, 1);
    for (int k = 1; k <= 100; ++k) {
      ASSERT_EQ(clock.publish(t0 + k * 10'000'000), 1) << "tick " << k << " was not acknowledged";
    }
    std::lock_guard<std::mutex> lock(m);
    ASSERT_EQ(times.size(), 100u);
    for (size_t i = 0; i < times.size(); ++i) {
      EXPECT_EQ(times[i], t0 + static_cast<int64_t>(i + 1) * 10'000'000) << "iteration " << i;
    }
    EXPECT_EQ(host.clock().now_ns(), t0 + 100 * 10'000'000);
  }
  ctx.cancel(l);
  host.shutdown();
  participant->delete_contained_entities();
  eprosima::fastdds::dds::DomainParticipantFactory::get_instance()->delete_participant(participant);
}

// ---------------------------------------------------------------------------------------------------
// Staleness

TEST(Staleness, StaleInputIsReportedWithinOnePeriodAndFreshAgainOnTheNextSample) {
  auto clock = std::make_shared<FakeClock>();
  auto comp = make_composition(143, {make_process("p", {make_instance("test_stale_probe", "probe"),
                                                        make_instance("test_talker", "talker")})});
  auto opts = silent();
  opts.clock = clock;
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  auto* probe = dynamic_cast<TestStaleProbe*>(host.component("probe"));
  auto* talker = dynamic_cast<TestTalker*>(host.component("talker"));
  using std::chrono::milliseconds;
  // No sample at all: stale once max_age (100 ms) after activation.
  clock->advance(milliseconds(99));
  EXPECT_EQ(probe->stale(), 0);
  clock->advance(milliseconds(1));
  EXPECT_EQ(probe->stale(), 1);
  EXPECT_EQ(find(host.status(), "probe")->stale_inputs, 1u);
  // A sample: fresh again (before its callback).
  ASSERT_EQ(talker->say(1), WriteResult::Ok);
  ASSERT_TRUE(wait_until([&] { return probe->received() == 1; }));
  EXPECT_EQ(probe->fresh(), 1);
  EXPECT_TRUE(probe->input_fresh());
  // Samples within max_age keep it fresh...
  for (int i = 0; i < 5; ++i) {
    clock->advance(milliseconds(60));
    ASSERT_EQ(talker->say(2 + static_cast<uint64_t>(i)), WriteResult::Ok);
    ASSERT_TRUE(wait_until([&] { return probe->received() == 2 + static_cast<uint64_t>(i); }));
  }
  EXPECT_EQ(probe->stale(), 1);
  // ... and when they stop, it is stale exactly max_age after the last one.
  clock->advance(milliseconds(99));
  EXPECT_EQ(probe->stale(), 1);
  clock->advance(milliseconds(1));
  EXPECT_EQ(probe->stale(), 2);
  EXPECT_FALSE(probe->input_fresh());
  clock->advance(milliseconds(500));
  EXPECT_EQ(probe->stale(), 2);   // reported once per outage
  // Deactivated: no staleness reports; activated again: one report if nothing comes (no leaked watchdogs).
  for (int cycle = 0; cycle < 3; ++cycle) {
    host.deactivate_all();
    clock->advance(milliseconds(300));
    EXPECT_EQ(probe->stale(), 2 + cycle);
    ASSERT_TRUE(host.activate_all().ok);
    clock->advance(milliseconds(100));
    EXPECT_EQ(probe->stale(), 3 + cycle);
  }
}

// Lock order of a stepped clock: timers are added from callbacks while the clock advances on another
// thread (a topic clock ticking fast) — it must never deadlock.
TEST(Clock, TimersAddedWhileAFakeClockAdvancesDoNotDeadlock) {
  auto clock = std::make_shared<FakeClock>();
  auto comp = make_composition(148, {make_process("p", {make_instance("test_probe", "probe")})});
  auto opts = silent();
  opts.clock = clock;
  ProcessHost host(comp, "p", opts);
  ASSERT_TRUE(host.start().ok);
  Context& ctx = dynamic_cast<TestProbe*>(host.component("probe"))->context();
  std::atomic<bool> stop{false};
  std::atomic<int> fired{0};
  ctx.every(std::chrono::milliseconds(1), [&] { fired.fetch_add(1); });
  std::thread adder([&] {
    for (int i = 0; i < 2000 && !stop.load(); ++i) {
      ctx.post([&] { ctx.after(std::chrono::milliseconds(1), [&] { fired.fetch_add(1); }); });
      ctx.after(std::chrono::microseconds(500), [] {});
    }
  });
  for (int i = 0; i < 2000; ++i) {
    clock->advance(std::chrono::microseconds(250));
  }
  stop.store(true);
  adder.join();
  EXPECT_GT(fired.load(), 400);
}

// ---------------------------------------------------------------------------------------------------
// File descriptors and SIGPIPE

TEST(FdWatch, ReadableSocketRunsOnTheExecutorAndSigpipeCannotKillTheProcess) {
  auto comp = make_composition(144, {make_process("p", {make_instance("test_probe", "probe")})});
  ProcessHost host(comp, "p", silent());
  ASSERT_TRUE(host.start().ok);
  auto* probe = dynamic_cast<TestProbe*>(host.component("probe"));
  Context& ctx = probe->context();
  const auto executor = probe->executor_thread();
  int sv[2];
  ASSERT_EQ(socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
  std::mutex m;
  std::string got;
  std::vector<std::thread::id> threads;
  const TimerId w = ctx.watch_fd(sv[0], FdReadable, [&](uint32_t) {
    char buf[64];
    const ssize_t n = ::read(sv[0], buf, sizeof buf);
    std::lock_guard<std::mutex> lock(m);
    if (n > 0) {
      got.append(buf, static_cast<size_t>(n));
    }
    threads.push_back(std::this_thread::get_id());
  });
  ASSERT_EQ(::write(sv[1], "hello", 5), 5);
  ASSERT_TRUE(wait_until([&] {
    std::lock_guard<std::mutex> lock(m);
    return got == "hello";
  }));
  ASSERT_EQ(::write(sv[1], " again", 6), 6);
  ASSERT_TRUE(wait_until([&] {
    std::lock_guard<std::mutex> lock(m);
    return got == "hello again";
  }));
  {
    std::lock_guard<std::mutex> lock(m);
    for (const auto& t : threads) {
      EXPECT_EQ(t, executor);
    }
  }
  ctx.cancel(w);
  ASSERT_EQ(::write(sv[1], "!", 1), 1);
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  {
    std::lock_guard<std::mutex> lock(m);
    EXPECT_EQ(got, "hello again");   // not watched any more
  }
  // Writing to a socket whose peer is gone: EPIPE, not death by SIGPIPE.
  ::close(sv[0]);
  const ssize_t n = ::write(sv[1], "x", 1);
  EXPECT_EQ(n, -1);
  EXPECT_EQ(errno, EPIPE);
  ::close(sv[1]);
}

// ---------------------------------------------------------------------------------------------------
// Real-time settings

TEST(Realtime, LoopThreadsRunSchedFifoWhenPermittedAndTheSettingIsRefusedOtherwise) {
  if (geteuid() != 0) {
    GTEST_SKIP() << "needs root (CAP_SYS_NICE) to set SCHED_FIFO; CI runs as root";
  }
  auto comp = make_composition(145, {make_process("p", {make_instance("test_probe", "probe")})});
  comp.processes[0].realtime.priority = 10;
  {
    ProcessHost host(comp, "p", silent());
    ASSERT_TRUE(host.start().ok);
    Context& ctx = dynamic_cast<TestProbe*>(host.component("probe"))->context();
    std::atomic<int> policy{-1}, prio{-1};
    const TimerId l = ctx.loop(std::chrono::milliseconds(5), [&] {
      sched_param sp{};
      int pol = 0;
      pthread_getschedparam(pthread_self(), &pol, &sp);
      policy.store(pol);
      prio.store(sp.sched_priority);
    });
    ASSERT_TRUE(wait_until([&] { return policy.load() != -1; }));
    EXPECT_EQ(policy.load(), SCHED_FIFO);
    EXPECT_EQ(prio.load(), 10);
    ctx.cancel(l);
  }
  // Without the privilege (a child that drops root): refused at construction, with the reason and the fix.
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    if (setgid(65534) != 0 || setuid(65534) != 0) {
      _exit(3);
    }
    try {
      ProcessHost host(comp, "p", silent());
      _exit(1);   // accepted: wrong
    } catch (const ConfigError& e) {
      const std::string w = e.what();
      _exit(w.find("realtime.priority 10: SCHED_FIFO was refused") != std::string::npos &&
                    w.find("CAP_SYS_NICE") != std::string::npos
                ? 0
                : 2);
    } catch (...) {
      _exit(4);
    }
  }
  int status = 0;
  ASSERT_EQ(waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0) << "1: accepted without privilege, 2: wrong message, 3: could not drop root";
}

TEST(Realtime, UnknownCpuIsRefusedNamingTheKey) {
  auto comp = make_composition(146, {make_process("p", {make_instance("test_probe", "probe")})});
  comp.processes[0].realtime.cpus = {0, 4096 - 1};
  try {
    ProcessHost host(comp, "p", silent());
    FAIL() << "an unknown CPU was accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("realtime.cpus: CPU 4095 does not exist"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------------------------------------------
// Heartbeats carry the new figures

TEST(Heartbeat, StatusCarriesClockLoopAndRecoveryFigures) {
  auto comp = make_composition(147, {make_process("p", {make_instance("test_probe", "probe"),
                                                        make_instance("test_status_probe", "status")})});
  ProcessHost host(comp, "p", silent());
  ASSERT_TRUE(host.start().ok);
  Context& ctx = dynamic_cast<TestProbe*>(host.component("probe"))->context();
  ctx.loop(std::chrono::milliseconds(5), [] {});
  auto* status = dynamic_cast<StatusProbe*>(host.component("status"));
  msg::ComponentHeartbeat s;
  ASSERT_TRUE(wait_until([&] { return status->get("probe", s) && s.loop_iterations() >= 20; }));
  EXPECT_EQ(s.schema_version(), msg::ComponentHeartbeat_SCHEMA_VERSION);
  EXPECT_EQ(s.clock(), msg::CLOCK_SYSTEM);
  EXPECT_DOUBLE_EQ(s.loop_period_s(), 0.005);
  EXPECT_GT(s.loop_late_max_s(), 0.0);     // measured lateness reaches the heartbeat
  EXPECT_LT(s.loop_late_p50_s(), 0.005);   // not late by a whole period at the median
  EXPECT_FALSE(s.motion_armed());
  EXPECT_EQ(s.recoveries(), 0u);
}

}  // namespace
}  // namespace pbd::test
