// The injector's core on a scripted executor timeline (fake clock, 8 ms steps): executions, entries fired by time and
// by progress, the operator's restart after an expected stop, restoring a jumped target, and the verdicts.
#include <pbd/perturb/injector.hpp>

#include <gtest/gtest.h>

#include <cmath>

using namespace pbd::perturb;

namespace {
constexpr int64_t kMs = 1000000;

/// A scripted executor: a straight path from (0, 0, 0) to the target (0.1, 0, 0) at 0.1 m/s while running.
struct Timeline {
  Injector inj;
  int64_t t = 0;
  Vec3 x{};
  std::vector<Action> actions;
  std::vector<double> target{0.1, 0, 0};
  explicit Timeline(const std::string& schedule) : inj(parse_schedule(schedule, "t.yaml")) {
    std::vector<Vec3> demo;
    for (int i = 0; i <= 250; ++i) demo.push_back({0.0004 * i, 0, 0});   // every sample of the path is on it
    inj.set_demonstrations(demo);
  }
  void status(ExecState s) { inj.on_status(t, s, target); }
  /// Steps `n` times 8 ms, moving toward the target when `moving`, feeding the TCP and ticking.
  void step(int n, bool moving) {
    for (int i = 0; i < n; ++i) {
      t += 8 * kMs;
      if (moving) x[0] = std::min(0.1, x[0] + 0.0008);
      inj.on_tcp(t, x);
      for (const Action& a : inj.tick(t)) actions.push_back(a);
    }
  }
  void start() {
    x = {0, 0, 0};
    status(ExecState::Checking);
    step(5, false);
    status(ExecState::Running);
  }
  void converge_and_stop() {
    status(ExecState::Converged);
    step(10, false);
    status(ExecState::Idle);
    step(1, false);   // what the end of the execution asks for comes with the next tick
  }
  int count(Action::Type ty) const {
    int n = 0;
    for (const Action& a : actions) n += a.type == ty;
    return n;
  }
};
}  // namespace

TEST(Injector, EntriesFireOncePerExecutionAtTheirTimeOrProgress) {
  Timeline tl(R"(events:
  - { name: early, kind: push, at: { time_s: 0.2 }, displacement: [0, 0.01, 0] }
  - { name: mid, execution: 1, kind: target_jump, at: { progress: 0.5 }, offset: [0, 0.02, 0] }
)");
  tl.start();
  tl.step(130, true);   // reaches the target after 125 steps
  tl.converge_and_stop();
  tl.start();
  tl.step(130, true);
  tl.converge_and_stop();
  std::vector<const Action*> fired;
  for (const Action& a : tl.actions)
    if (a.type == Action::Type::Fire) fired.push_back(&a);
  ASSERT_EQ(fired.size(), 3u);   // early in both executions, mid in the second only
  EXPECT_EQ(fired[0]->event->name, "early");
  EXPECT_EQ(fired[0]->execution, 0u);
  EXPECT_NEAR(fired[0]->execution_time_s, 0.2, 0.008);
  EXPECT_EQ(fired[1]->event->name, "early");
  EXPECT_EQ(fired[1]->execution, 1u);
  EXPECT_EQ(fired[2]->event->name, "mid");
  EXPECT_NEAR(fired[2]->progress, 0.5, 0.01);
  EXPECT_DOUBLE_EQ(fired[2]->target[1], 0.02);   // the jump: target + offset
  EXPECT_EQ(tl.count(Action::Type::RestoreTarget), 1);   // the second execution jumped: the target goes back
  EXPECT_EQ(tl.count(Action::Type::EndExecution), 2);
  ASSERT_EQ(tl.inj.results().size(), 2u);
  const ExecutionResult& r = tl.inj.results()[1];
  EXPECT_EQ(r.scenario, "early+mid");
  EXPECT_TRUE(r.converged);
  EXPECT_TRUE(r.as_expected) << r.verdict;
  EXPECT_NEAR(r.time_to_converge_s, 1.04, 0.01);   // 130 steps of 8 ms
  EXPECT_NEAR(r.max_deviation_m, 0.0, 1e-9);       // the path is the demonstration
  EXPECT_NEAR(r.final_error_m, 0.0, 1e-9);
}

TEST(Injector, ARideThroughThatStopsIsNotAsExpected) {
  Timeline tl("events:\n  - { name: d, kind: delay, at: { time_s: 0.1 }, topic: robot/state, delay_s: 0.15, duration_s: 0.5 }\n");
  tl.start();
  tl.step(20, true);
  tl.status(ExecState::Stale);
  tl.step(100, false);
  tl.inj.finish(tl.t);
  ASSERT_EQ(tl.inj.results().size(), 1u);
  const ExecutionResult& r = tl.inj.results()[0];
  EXPECT_FALSE(r.as_expected);
  EXPECT_EQ(r.verdict, "did not converge");
  EXPECT_EQ(r.stops, 1);
  EXPECT_EQ(tl.count(Action::Type::Restart), 0);   // ride_through: no operator restart
}

TEST(Injector, AnExpectedStopIsRestartedByTheOperatorAndTheRunGoesOn) {
  Timeline tl(R"(events:
  - { name: d, kind: delay, at: { time_s: 0.1 }, topic: robot/state, delay_s: 0.15, duration_s: 0.3,
      expect: stop_until_started, restart_after_s: 1.0 }
)");
  tl.start();
  tl.step(25, true);   // fires at 0.1 s
  tl.status(ExecState::Stale);
  const int64_t stopped = tl.t;
  tl.step(3, true);    // the arm still coasts a little
  tl.step(130, false);
  ASSERT_EQ(tl.count(Action::Type::Restart), 1);
  EXPECT_TRUE(tl.inj.in_execution());
  tl.status(ExecState::Checking);   // the restart: the same execution
  tl.step(5, false);
  tl.status(ExecState::Running);
  tl.step(110, true);
  tl.converge_and_stop();
  ASSERT_EQ(tl.inj.results().size(), 1u);
  const ExecutionResult& r = tl.inj.results()[0];
  EXPECT_TRUE(r.as_expected) << r.verdict;
  EXPECT_TRUE(r.stable);
  EXPECT_EQ(r.stops, 1);
  EXPECT_EQ(r.restarts, 1);
  EXPECT_NEAR(r.stopped_motion_m, 0.0, 1e-12);
  EXPECT_GT(r.time_to_reconverge_s, 0.8);   // from the restart, 1 s after the stop
  EXPECT_LT(r.time_to_reconverge_s, 1.0);
  (void)stopped;
}

TEST(Injector, AnExpectedStopThatMovesOrRunsBeforeTheRestartIsNotAsExpected) {
  const char* sched = R"(events:
  - { name: s, kind: stall, at: { time_s: 0.1 }, topic: robot/state, duration_s: 0.3, expect: stop_until_started }
)";
  {   // the arm keeps moving while stopped
    Timeline tl(sched);
    tl.start();
    tl.step(25, true);
    tl.status(ExecState::Stale);
    tl.step(130, true);
    tl.status(ExecState::Checking);
    tl.status(ExecState::Running);
    tl.converge_and_stop();
    ASSERT_EQ(tl.inj.results().size(), 1u);
    EXPECT_FALSE(tl.inj.results()[0].as_expected);
    EXPECT_NE(tl.inj.results()[0].verdict.find("the arm moved"), std::string::npos) << tl.inj.results()[0].verdict;
  }
  {   // it runs again before anyone started it
    Timeline tl(sched);
    tl.start();
    tl.step(25, true);
    tl.status(ExecState::Stale);
    tl.step(10, false);
    tl.status(ExecState::Running);
    tl.step(130, true);
    tl.converge_and_stop();
    EXPECT_EQ(tl.inj.results()[0].verdict, "ran again before it was started");
  }
  {   // it never stops
    Timeline tl(sched);
    tl.start();
    tl.step(130, true);
    tl.converge_and_stop();
    EXPECT_EQ(tl.inj.results()[0].verdict, "never stopped (expected: stop until started)");
  }
}

TEST(Injector, AnEntryThatNeverFiredAndADeviationBoundAreReported) {
  Timeline tl(R"(events:
  - { name: late, execution: 0, kind: push, at: { time_s: 5 }, displacement: [0, 0.01, 0] }
  - { name: p, execution: 1, kind: push, at: { progress: 0.5 }, displacement: [0, 0.01, 0], max_deviation_m: 0.005 }
)");
  tl.start();
  tl.step(130, true);
  tl.converge_and_stop();   // converged before 5 s: `late` never fired
  tl.start();
  tl.step(63, true);
  tl.x[1] = 0.01;           // the push moved the tool 10 mm sideways
  tl.step(20, true);
  tl.x[1] = 0;
  tl.step(60, true);
  tl.converge_and_stop();
  ASSERT_EQ(tl.inj.results().size(), 2u);
  EXPECT_EQ(tl.inj.results()[0].verdict, "not fired: late");
  EXPECT_EQ(tl.inj.results()[0].scenario, "baseline");
  const ExecutionResult& r = tl.inj.results()[1];
  EXPECT_EQ(r.verdict, "deviation 10.0 mm above the bound 5.0 mm");
  EXPECT_NEAR(r.max_deviation_m, 0.01, 1e-9);
  // the first execution converged without perturbations... but an entry was due in it, so it is no baseline path
  EXPECT_TRUE(std::isnan(r.max_deviation_baseline_m));
}

TEST(Injector, TheBaselinePathAndTheSeparationHookAreMeasured) {
  Timeline tl("events:\n  - { name: p, execution: 1, kind: push, at: { progress: 0.5 }, displacement: [0, 0.01, 0] }\n");
  tl.start();
  tl.step(130, true);
  tl.converge_and_stop();
  tl.start();
  tl.step(60, true);
  tl.inj.on_separation(tl.t, 0.8);
  tl.x[1] = 0.004;
  tl.step(1, true);
  tl.inj.on_separation(tl.t, 0.5);   // closest while the tool moves at 0.1 m/s along x (and 4 mm sideways)
  tl.step(1, true);
  tl.inj.on_separation(tl.t, 0.9);
  tl.x[1] = 0;
  tl.step(80, true);
  tl.converge_and_stop();
  const ExecutionResult& r = tl.inj.results()[1];
  EXPECT_NEAR(r.max_deviation_baseline_m, 0.004, 1e-9);
  EXPECT_DOUBLE_EQ(r.min_separation_m, 0.5);
  EXPECT_NEAR(r.speed_at_closest_mps, std::hypot(0.0008, 0.004) / 0.008, 1e-6);
  EXPECT_TRUE(std::isnan(tl.inj.results()[0].min_separation_m));   // no safety monitor: no figure
  const std::string md = results_markdown(tl.inj.results());
  EXPECT_NE(md.find("| 1 | p | yes | yes |"), std::string::npos) << md;
  EXPECT_NE(results_csv(tl.inj.results()).find("1,p,1,1,1,"), std::string::npos);
}

// A person scenario: the safety monitor holds the arm (HELD_BY_SAFETY, not a stop) while the person is near; it
// resumes by itself and converges: ridden through, re-converged counted from the end of the person's walk.
TEST(Injector, APersonHoldingTheArmIsRiddenThroughAndTheSeparationIsReported) {
  Timeline tl("events:\n  - { name: person_walk_in, execution: 0, kind: person, at: { time_s: 0.0 }, duration_s: 1.0 }\n");
  tl.start();
  tl.step(1, true);
  ASSERT_EQ(tl.count(Action::Type::Fire), 1);
  EXPECT_EQ(tl.actions[0].event->kind, Kind::Person);
  tl.step(20, true);
  tl.inj.on_separation(tl.t, 1.2);   // approaching: the arm still moves at 0.1 m/s
  tl.status(ExecState::Held);
  tl.step(1, false);
  tl.inj.on_separation(tl.t, 0.7);   // closest: held, the TCP still
  tl.step(60, false);
  tl.inj.on_separation(tl.t, 1.5);
  tl.status(ExecState::Running);     // resumed after the dwell (t = 0.66 s; the walk ends at 1.0 s)
  tl.step(200, true);
  tl.converge_and_stop();
  const ExecutionResult& r = tl.inj.results().at(0);
  EXPECT_TRUE(r.stable);
  EXPECT_TRUE(r.as_expected) << r.verdict;
  EXPECT_EQ(r.stops, 0);
  EXPECT_DOUBLE_EQ(r.min_separation_m, 0.7);
  EXPECT_DOUBLE_EQ(r.speed_at_closest_mps, 0.0);
  // converged 8 ms after the 125th moving step after resuming (x reaches 0.1 m), i.e. at 5 + 1 + 20 + 1 + 60 + 200 steps
  EXPECT_GT(r.time_to_reconverge_s, 0.0);
  EXPECT_LT(r.time_to_reconverge_s, r.time_to_converge_s - 1.0 + 1e-9);
}
