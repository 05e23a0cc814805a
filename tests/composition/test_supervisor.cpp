// The supervisor state machine, with a fake clock and a fake spawner (no fork, no sleep).
#include <pbd/launcher.hpp>

#include <gtest/gtest.h>

#include <map>

using namespace pbd;
using namespace pbd::launch;

namespace {

class FakeClock : public MonotonicClock {
public:
  double t = 1000.0;   ///< current time [s]
  double now_s() const override { return t; }
};

/// Records every spawn and signal; pids count up from 100.
class FakeSpawner : public Spawner {
public:
  struct Call {
    std::string what;   // "spawn", "term", "kill"
    size_t index;       // process index
    int pid;            // pid involved
    double t;           // clock time of the call
  };
  explicit FakeSpawner(const FakeClock& c) : clock(c) {}
  const FakeClock& clock;
  std::vector<Call> calls;
  std::map<int, size_t> index_of;     // pid → process index
  std::vector<size_t> fail_spawn;     // indices whose spawn fails
  int next_pid = 100;

  int spawn(size_t index, int, std::string& error) override {
    if (std::find(fail_spawn.begin(), fail_spawn.end(), index) != fail_spawn.end()) {
      error = "no such program";
      calls.push_back({"spawn-failed", index, 0, clock.t});
      return -1;
    }
    const int pid = next_pid++;
    index_of[pid] = index;
    calls.push_back({"spawn", index, pid, clock.t});
    return pid;
  }
  void signal(int pid, bool kill) override { calls.push_back({kill ? "kill" : "term", index_of[pid], pid, clock.t}); }
  std::vector<Call> of(const std::string& what) const {
    std::vector<Call> out;
    for (const auto& c : calls) {
      if (c.what == what) out.push_back(c);
    }
    return out;
  }
};

RestartPolicy policy(RestartPolicy::When when, int max_restarts = 3, double window = 60, double init = 0.5,
                     double max = 2.0) {
  RestartPolicy p;
  p.when = when;
  p.max_restarts = max_restarts;
  p.window_s = window;
  p.backoff_initial_s = init;
  p.backoff_max_s = max;
  return p;
}

const ExitStatus kCrash{false, 3};
const ExitStatus kOk{false, 0};
const ExitStatus kSigterm{true, 15};

}  // namespace

TEST(Supervisor, BackoffDoublesUpToTheMaximum) {
  const auto p = policy(RestartPolicy::When::OnFailure, 10, 60, 0.5, 2.0);
  EXPECT_DOUBLE_EQ(Supervisor::backoff_s(p, 0), 0.5);
  EXPECT_DOUBLE_EQ(Supervisor::backoff_s(p, 1), 1.0);
  EXPECT_DOUBLE_EQ(Supervisor::backoff_s(p, 2), 2.0);
  EXPECT_DOUBLE_EQ(Supervisor::backoff_s(p, 3), 2.0);
}

TEST(Supervisor, RestartsWithExponentialBackoffThenGivesUp) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({{"worker", policy(RestartPolicy::When::OnFailure, 3, 60, 0.5, 2.0), false}}, sp, clock);
  std::vector<std::string> events;
  sup.on_event = [&](const std::string& e) { events.push_back(e); };
  sup.start();
  ASSERT_EQ(sp.of("spawn").size(), 1u);
  const double delays[] = {0.5, 1.0, 2.0};
  for (int r = 0; r < 3; ++r) {
    const int pid = sp.of("spawn").back().pid;
    sup.on_exit(pid, kCrash);
    EXPECT_EQ(sup.status()[0].state, ProcState::Backoff);
    EXPECT_NEAR(sup.poll(), delays[r], 1e-9);   // time to the restart
    clock.t += delays[r] - 0.01;
    sup.poll();
    EXPECT_EQ(sp.of("spawn").size(), static_cast<size_t>(r + 1)) << "restarted too early";
    clock.t += 0.01;
    sup.poll();
    ASSERT_EQ(sp.of("spawn").size(), static_cast<size_t>(r + 2));
    EXPECT_EQ(sup.status()[0].state, ProcState::Running);
    EXPECT_EQ(sup.status()[0].restarts, r + 1);
  }
  // The fourth crash within the window: given up.
  sup.on_exit(sp.of("spawn").back().pid, kCrash);
  EXPECT_EQ(sup.status()[0].state, ProcState::Failed);
  EXPECT_NE(sup.status()[0].failure.find("gave up after 3 restarts within 60 s"), std::string::npos)
      << sup.status()[0].failure;
  EXPECT_TRUE(sup.finished());
  EXPECT_TRUE(sup.failed());
  EXPECT_EQ(sup.exit_code(), 1);
  EXPECT_LT(sup.poll(), 0);
}

TEST(Supervisor, RestartsOutsideTheWindowDoNotCount) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({{"worker", policy(RestartPolicy::When::OnFailure, 2, 10, 1.0, 8.0), false}}, sp, clock);
  sup.start();
  for (int k = 0; k < 6; ++k) {
    sup.on_exit(sp.of("spawn").back().pid, kCrash);
    ASSERT_EQ(sup.status()[0].state, ProcState::Backoff) << "crash " << k;
    EXPECT_NEAR(sup.poll(), 1.0, 1e-9) << "a quiet window resets the backoff";
    clock.t += 1.0;
    sup.poll();
    clock.t += 20.0;   // runs well beyond the window before the next crash
  }
  EXPECT_EQ(sup.status()[0].restarts, 6);
  EXPECT_FALSE(sup.failed());
}

TEST(Supervisor, NeverPolicyFailsOnCrashAndEndsOnSuccess) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({{"a", policy(RestartPolicy::When::Never), false}, {"b", policy(RestartPolicy::When::Never), false}},
                 sp, clock);
  sup.start();
  ASSERT_EQ(sp.of("spawn").size(), 2u);
  sup.on_exit(sp.of("spawn")[0].pid, kOk);
  EXPECT_EQ(sup.status()[0].state, ProcState::Exited);
  EXPECT_FALSE(sup.finished());
  sup.on_exit(sp.of("spawn")[1].pid, kCrash);
  EXPECT_EQ(sup.status()[1].state, ProcState::Failed);
  EXPECT_NE(sup.status()[1].failure.find("exit code 3"), std::string::npos);
  sup.poll();
  EXPECT_EQ(sp.of("spawn").size(), 2u) << "never restarted";
  EXPECT_TRUE(sup.finished());
  EXPECT_EQ(sup.exit_code(), 1);
}

TEST(Supervisor, OnFailureDoesNotRestartACleanExitButAlwaysDoes) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({{"once", policy(RestartPolicy::When::OnFailure), false},
                  {"forever", policy(RestartPolicy::When::Always), false}},
                 sp, clock);
  sup.start();
  sup.on_exit(sp.of("spawn")[0].pid, kOk);
  sup.on_exit(sp.of("spawn")[1].pid, kOk);
  EXPECT_EQ(sup.status()[0].state, ProcState::Exited);
  EXPECT_EQ(sup.status()[1].state, ProcState::Backoff);
  clock.t += 1;
  sup.poll();
  EXPECT_EQ(sp.of("spawn").size(), 3u);
  EXPECT_EQ(sp.of("spawn").back().index, 1u);
}

TEST(Supervisor, OrderedShutdownStopsInReverseStartOrderOneByOne) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({{"server", policy(RestartPolicy::When::Always), true},
                  {"a", policy(RestartPolicy::When::OnFailure), false},
                  {"b", policy(RestartPolicy::When::OnFailure), false},
                  {"c", policy(RestartPolicy::When::OnFailure), false}},
                 sp, clock, 5.0);
  sup.start();
  sup.shutdown("test");
  // Only the last started is signalled first; the next one only after it has exited.
  ASSERT_EQ(sp.of("term").size(), 1u);
  EXPECT_EQ(sp.of("term")[0].index, 3u);
  sup.on_exit(sp.of("term")[0].pid, kSigterm);
  ASSERT_EQ(sp.of("term").size(), 2u);
  EXPECT_EQ(sp.of("term")[1].index, 2u);
  sup.on_exit(sp.of("term")[1].pid, kOk);
  ASSERT_EQ(sp.of("term").size(), 3u);
  EXPECT_EQ(sp.of("term")[2].index, 1u);
  // `a` ignores SIGTERM: SIGKILL after the timeout, then the server (stopped last).
  EXPECT_NEAR(sup.poll(), 5.0, 1e-9);
  clock.t += 5.0;
  sup.poll();
  ASSERT_EQ(sp.of("kill").size(), 1u);
  EXPECT_EQ(sp.of("kill")[0].index, 1u);
  EXPECT_EQ(sp.of("term").size(), 3u);
  sup.on_exit(sp.of("kill")[0].pid, ExitStatus{true, 9});
  ASSERT_EQ(sp.of("term").size(), 4u);
  EXPECT_EQ(sp.of("term")[3].index, 0u);
  sup.on_exit(sp.of("term")[3].pid, kSigterm);
  EXPECT_TRUE(sup.finished());
  EXPECT_EQ(sup.status()[3].state, ProcState::Exited);
  EXPECT_EQ(sup.status()[1].state, ProcState::Failed);   // had to be killed
  EXPECT_NE(sup.status()[1].failure.find("did not stop within 5 s"), std::string::npos);
  EXPECT_EQ(sup.exit_code(), 1);
  EXPECT_EQ(sp.of("spawn").size(), 4u) << "nothing restarted during shutdown";
}

TEST(Supervisor, ShutdownCancelsPendingRestarts) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({{"a", policy(RestartPolicy::When::Always), false}, {"b", policy(RestartPolicy::When::Always), false}},
                 sp, clock);
  sup.start();
  sup.on_exit(sp.of("spawn")[0].pid, kCrash);
  EXPECT_EQ(sup.status()[0].state, ProcState::Backoff);
  sup.shutdown("test");
  EXPECT_EQ(sup.status()[0].state, ProcState::Exited);
  ASSERT_EQ(sp.of("term").size(), 1u);
  EXPECT_EQ(sp.of("term")[0].index, 1u);
  sup.on_exit(sp.of("term")[0].pid, kSigterm);
  clock.t += 100;
  sup.poll();
  EXPECT_EQ(sp.of("spawn").size(), 2u);
  EXPECT_TRUE(sup.finished());
  EXPECT_EQ(sup.exit_code(), 0);
}

TEST(Supervisor, HelpersAreStoppedWhenEveryMainProcessHasEnded) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({{"server", policy(RestartPolicy::When::Always), true}, {"job", policy(RestartPolicy::When::Never), false}},
                 sp, clock);
  sup.start();
  sup.on_exit(sp.of("spawn")[1].pid, kOk);
  EXPECT_TRUE(sup.shutting_down());
  ASSERT_EQ(sp.of("term").size(), 1u);
  EXPECT_EQ(sp.of("term")[0].index, 0u);
  sup.on_exit(sp.of("term")[0].pid, kSigterm);
  EXPECT_TRUE(sup.finished());
  EXPECT_EQ(sup.exit_code(), 0);
}

TEST(Supervisor, ASpawnFailureFollowsThePolicy) {
  FakeClock clock;
  FakeSpawner sp(clock);
  sp.fail_spawn = {0};
  Supervisor sup({{"bad", policy(RestartPolicy::When::OnFailure, 1, 60, 0.5, 1.0), false}}, sp, clock);
  sup.start();
  EXPECT_EQ(sup.status()[0].state, ProcState::Backoff);
  clock.t += 0.5;
  sup.poll();
  EXPECT_EQ(sup.status()[0].state, ProcState::Failed);
  EXPECT_NE(sup.status()[0].failure.find("could not be started: no such program"), std::string::npos)
      << sup.status()[0].failure;
}

TEST(Supervisor, DependentsStartWhenTheirDependenciesAreReady) {
  FakeClock clock;
  FakeSpawner sp(clock);
  std::vector<SupervisedProcess> procs(3);
  procs[0].name = "sim";
  procs[0].wait_ready = true;      // e.g. its TCP port
  procs[1].name = "bridge";
  procs[1].depends_on = {0};
  procs[1].wait_ready = true;      // a pbd process: ready when configured
  procs[2].name = "logger";        // no readiness check: ready once started
  procs[2].depends_on = {1};
  std::vector<std::string> events;
  Supervisor sup(procs, sp, clock);
  sup.on_event = [&](const std::string& e) { events.push_back(e); };
  sup.start();
  ASSERT_EQ(sp.of("spawn").size(), 1u);
  EXPECT_EQ(sp.of("spawn")[0].index, 0u);
  EXPECT_EQ(sup.status()[1].state, ProcState::Pending);
  sup.on_ready(1);                 // not running: ignored
  EXPECT_EQ(sp.of("spawn").size(), 1u);
  clock.t += 1;
  sup.poll();
  sup.on_ready(0);
  ASSERT_EQ(sp.of("spawn").size(), 2u);
  EXPECT_EQ(sp.of("spawn")[1].index, 1u);
  EXPECT_EQ(sup.status()[2].state, ProcState::Pending);
  sup.on_ready(1);
  ASSERT_EQ(sp.of("spawn").size(), 3u);
  EXPECT_EQ(sp.of("spawn")[2].index, 2u);
  EXPECT_EQ(sup.started_order(), (std::vector<size_t>{0, 1, 2}));
  // Shutdown in reverse start order: logger, bridge, sim.
  sup.shutdown("test");
  ASSERT_EQ(sp.of("term").size(), 1u);
  EXPECT_EQ(sp.of("term")[0].index, 2u);
  sup.on_exit(sp.of("spawn")[2].pid, kSigterm);
  EXPECT_EQ(sp.of("term")[1].index, 1u);
  bool waited = false;
  for (const auto& e : events) waited = waited || e.find("`bridge` waits until `sim` ready") != std::string::npos;
  EXPECT_TRUE(waited);
}

TEST(Supervisor, NotReadyInTimeFailsTheLaunch) {
  FakeClock clock;
  FakeSpawner sp(clock);
  std::vector<SupervisedProcess> procs(2);
  procs[0].name = "sim";
  procs[0].wait_ready = true;
  procs[0].ready_timeout_s = 5;
  procs[1].name = "bridge";
  procs[1].depends_on = {0};
  Supervisor sup(procs, sp, clock);
  sup.start();
  clock.t += 4.9;
  sup.poll();
  EXPECT_FALSE(sup.shutting_down());
  clock.t += 0.2;
  sup.poll();
  EXPECT_TRUE(sup.shutting_down());
  EXPECT_TRUE(sup.failed());
  EXPECT_EQ(sp.of("spawn").size(), 1u);   // the bridge never started
  EXPECT_EQ(sp.of("term").size(), 1u);
}

TEST(Supervisor, ADependencyThatEndsBeforeReadyStopsTheLaunch) {
  FakeClock clock;
  FakeSpawner sp(clock);
  std::vector<SupervisedProcess> procs(2);
  procs[0].name = "sim";
  procs[0].wait_ready = true;
  procs[0].restart = policy(RestartPolicy::When::Never);
  procs[1].name = "bridge";
  procs[1].depends_on = {0};
  Supervisor sup(procs, sp, clock);
  sup.start();
  sup.on_exit(sp.of("spawn")[0].pid, kOk);
  EXPECT_TRUE(sup.shutting_down());
  EXPECT_TRUE(sup.failed());
  EXPECT_TRUE(sup.finished());
  EXPECT_NE(sup.status()[0].failure.find("`bridge` depends on it"), std::string::npos) << sup.status()[0].failure;
}

// `ends_launch: true`: the process ending for good stops the others in reverse start order, and the launch's
// exit code is that process's code.
static SupervisedProcess proc(const std::string& name, RestartPolicy::When when) {
  SupervisedProcess p;
  p.name = name;
  p.restart = policy(when);
  return p;
}
static SupervisedProcess ends_launch(const std::string& name, RestartPolicy::When when) {
  SupervisedProcess p = proc(name, when);
  p.ends_launch = true;
  return p;
}

TEST(Supervisor, AnEndsLaunchProcessEndingStopsTheOthersInReverseOrderWithItsExitCode) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({proc("controller", RestartPolicy::When::Never),
                  proc("control", RestartPolicy::When::OnFailure),
                  ends_launch("lab", RestartPolicy::When::Never),
                  proc("learn", RestartPolicy::When::Never)},
                 sp, clock, 5.0);
  std::vector<LaunchEnd> told;
  sup.on_launch_end = [&](const LaunchEnd& e) { told.push_back(e); };
  sup.start();
  ASSERT_EQ(sp.of("spawn").size(), 4u);
  sup.on_exit(sp.of("spawn")[2].pid, ExitStatus{false, 7});
  ASSERT_EQ(told.size(), 1u) << "the other machines are told once, when it ends";
  EXPECT_EQ(told[0].process, "lab");
  EXPECT_EQ(told[0].code, 7);
  EXPECT_EQ(told[0].how, "exit code 7");
  EXPECT_TRUE(sup.shutting_down());
  ASSERT_TRUE(sup.ended_by().has_value());
  EXPECT_EQ(sup.ended_by()->process, "lab");
  // reverse start order, one at a time: learn, control, controller
  const size_t order[] = {3, 1, 0};
  for (size_t k = 0; k < 3; ++k) {
    ASSERT_EQ(sp.of("term").size(), k + 1);
    EXPECT_EQ(sp.of("term")[k].index, order[k]);
    sup.on_exit(sp.of("term")[k].pid, kSigterm);
  }
  EXPECT_TRUE(sup.finished());
  EXPECT_EQ(sup.exit_code(), 7);
  EXPECT_EQ(sp.of("spawn").size(), 4u) << "nothing restarted";
}

TEST(Supervisor, AnEndsLaunchProcessExitingCleanlyGivesZeroUnlessAnotherFailed) {
  for (bool other_fails : {false, true}) {
    FakeClock clock;
    FakeSpawner sp(clock);
    Supervisor sup({proc("sim", RestartPolicy::When::Never), ends_launch("runner", RestartPolicy::When::Never)},
                   sp, clock);
    sup.start();
    sup.on_exit(sp.of("spawn")[1].pid, kOk);
    ASSERT_EQ(sp.of("term").size(), 1u);
    EXPECT_EQ(sp.of("term")[0].index, 0u);
    sup.on_exit(sp.of("term")[0].pid, other_fails ? ExitStatus{true, 11} : kSigterm);
    EXPECT_TRUE(sup.finished());
    EXPECT_EQ(sup.exit_code(), other_fails ? 1 : 0) << "a failure while stopping is not hidden by a clean end";
  }
}

TEST(Supervisor, AnEndsLaunchProcessKilledBySignalGives128PlusTheSignal) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({ends_launch("runner", RestartPolicy::When::Never), proc("other", RestartPolicy::When::Never)},
                 sp, clock);
  sup.start();
  sup.on_exit(sp.of("spawn")[0].pid, ExitStatus{true, 9});
  sup.on_exit(sp.of("term")[0].pid, kSigterm);
  EXPECT_TRUE(sup.finished());
  EXPECT_EQ(sup.exit_code(), 137);
}

TEST(Supervisor, AnEndsLaunchProcessRestartedOnFailureEndsTheLaunchOnlyWhenItEndsForGood) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({ends_launch("runner", RestartPolicy::When::OnFailure), proc("other", RestartPolicy::When::Never)},
                 sp, clock);
  sup.start();
  sup.on_exit(sp.of("spawn")[0].pid, kCrash);   // restarted: the launch goes on
  EXPECT_FALSE(sup.shutting_down());
  EXPECT_EQ(sup.status()[0].state, ProcState::Backoff);
  clock.t += 10;
  sup.poll();
  ASSERT_EQ(sp.of("spawn").size(), 3u);
  sup.on_exit(sp.of("spawn")[2].pid, kOk);      // now it ends: the launch ends
  EXPECT_TRUE(sup.shutting_down());
  sup.on_exit(sp.of("term")[0].pid, kSigterm);
  EXPECT_TRUE(sup.finished());
  EXPECT_EQ(sup.exit_code(), 0);
}

TEST(Supervisor, TheEndOfAnEndsLaunchProcessOnAnotherMachineEndsThisLaunchWithItsCode) {
  FakeClock clock;
  FakeSpawner sp(clock);
  Supervisor sup({proc("controller", RestartPolicy::When::Never),
                  proc("control", RestartPolicy::When::Never)},
                 sp, clock);
  bool told = false;
  sup.on_launch_end = [&](const LaunchEnd&) { told = true; };
  sup.start();
  sup.end_launch(LaunchEnd{"lab", "lab_pc", 4, "exit code 4"});
  EXPECT_FALSE(told) << "a remote end is not published again";
  ASSERT_EQ(sp.of("term").size(), 1u);
  EXPECT_EQ(sp.of("term")[0].index, 1u);
  sup.on_exit(sp.of("term")[0].pid, kSigterm);
  sup.on_exit(sp.of("term")[1].pid, kSigterm);
  EXPECT_TRUE(sup.finished());
  EXPECT_EQ(sup.exit_code(), 4);
  EXPECT_EQ(sup.ended_by()->machine, "lab_pc");
  // A second end (or one during a shutdown for another reason) changes nothing.
  sup.end_launch(LaunchEnd{"lab", "lab_pc", 9, "exit code 9"});
  EXPECT_EQ(sup.exit_code(), 4);
}
