// The `ursim` component in compositions: closed loops with the ur10_bridge in lockstep on the simulator's time
// (the result does not depend on the machine's load), two simulated robots in one composition (robot ids as
// keys), the simulated hand in freedrive, the published clock followed by another process, and bad parameters.
// DDS domains 80..89 (80-88 used); controller ports 29999/30001-30004 + port_base 1000..1090.
#include "../../common/host_test_util.hpp"
#include <pbd/component.hpp>
#include <pbd/runtime.hpp>
#include <pbd/ur/kinematics.hpp>
#include <pbd/ur10/ur10_bridge.hpp>
#include <pbd/ursim/ursim_component.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <functional>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

namespace {

using namespace std::chrono_literals;

struct TruthRow {
  uint64_t step = 0;
  double time = 0;
  std::array<double, 3> p{};
  std::string command;
  bool freedrive = false, holding = false;
};

/// Closes loops over the bridge: on every robot/state of a tracked robot it writes a saturated proportional
/// twist towards that robot's goal. Records robot/state and sim/ground_truth per robot; writes robot/control and
/// sim/hand on request of the test thread.
class SimTracker : public pbd::Component {
public:
  static void declare(pbd::Declare<SimTracker>& d) {
    d.type("test_sim_tracker", "Closed-loop probe of the ursim tests: twist towards a goal on every state")
        .read("state", &SimTracker::state_in_, "robot/state", pbd::QosSpec::state_stream(), "robot state")
        .when_inactive()
        .inline_delivery()
        .read("truth", &SimTracker::truth_in_, "sim/ground_truth", pbd::QosSpec::state_stream(), "ground truth")
        .when_inactive()
        .write("twist", &SimTracker::twist_out_, "robot/cmd_twist", pbd::QosSpec::command(), "twist commands")
        .write("control", &SimTracker::control_out_, "robot/control", pbd::QosSpec::event(), "control requests")
        .write("hand", &SimTracker::hand_out_, "sim/hand", pbd::QosSpec::state_stream(), "the simulated hand")
        .write("holds", &SimTracker::holds_out_, "perturbation/holds", pbd::QosSpec::event(),
               "withheld states: the notes a perturbation relay writes");
  }
  void on_configure() override {
    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) { on_state(s); });
    truth_in_.on_sample([this](const pbd::msg::SimGroundTruth& g, const pbd::SampleInfo&) {
      std::lock_guard<std::mutex> l(mu_);
      TruthRow r;
      r.step = g.step();
      r.time = g.controller_time_s();
      r.p = {g.tcp_pose().position().x(), g.tcp_pose().position().y(), g.tcp_pose().position().z()};
      r.command = g.command();
      r.freedrive = g.freedrive();
      r.holding = g.hand_holding();
      truths_[g.robot_id()].push_back(r);
    });
  }
  void track(const std::string& robot, std::array<double, 3> goal) {
    std::lock_guard<std::mutex> l(mu_);
    robots_[robot].goal = goal;
    robots_[robot].tracking = true;
  }
  /// While tracking, every n-th state (n > 0) is not answered, as if a relay held it back; `note`: a RelayHold
  /// note says so on perturbation/holds, as the relay does.
  void withhold_every(int n, bool note) {
    std::lock_guard<std::mutex> l(mu_);
    withhold_every_ = n;
    withhold_note_ = note;
  }
  bool holds_matched() const { return holds_out_.matched() > 0; }
  void untrack(const std::string& robot) {
    std::lock_guard<std::mutex> l(mu_);
    robots_[robot].tracking = false;
  }
  struct Robot {
    std::array<double, 3> goal{};
    bool tracking = false;
    uint64_t states = 0, tracked_states = 0, commands = 0, withheld = 0;
    std::vector<std::pair<double, uint64_t>> tracked;   // controller time and bridge seq of each tracked state
    pbd::msg::RobotState last;
    pbd::msg::TwistCommand cmd;
  };
  Robot robot(const std::string& id) {
    std::lock_guard<std::mutex> l(mu_);
    return robots_[id];
  }
  std::vector<TruthRow> truths(const std::string& id) {
    std::lock_guard<std::mutex> l(mu_);
    return truths_[id];
  }
  size_t truth_count(const std::string& id) {
    std::lock_guard<std::mutex> l(mu_);
    return truths_[id].size();
  }
  bool matched() const { return twist_out_.matched() > 0 && control_out_.matched() > 0; }
  int state_writers() const { return state_in_.matched(); }
  pbd::WriteResult control(const std::string& robot, pbd::msg::RobotCommand c) {
    pbd::msg::RobotControl m;
    m.schema_version(pbd::msg::RobotControl_SCHEMA_VERSION);
    m.robot_id(robot);
    m.seq(++control_seq_);
    m.stamp_ns(clock().now_ns());
    m.command(c);
    m.source("tracker");
    return control_out_.write(m);
  }
  pbd::WriteResult hand(const std::string& robot, bool holding, double vx, bool button = false) {
    pbd::msg::SimHand h;
    h.schema_version(pbd::msg::SimHand_SCHEMA_VERSION);
    h.robot_id(robot);
    h.seq(++hand_seq_);
    h.stamp_ns(clock().now_ns());
    h.holding(holding);
    h.pull().linear().x(vx);
    h.teach_button(button);
    return hand_out_.write(h);
  }

private:
  void on_state(const pbd::msg::RobotState& s) {
    std::lock_guard<std::mutex> l(mu_);
    Robot& r = robots_[s.robot_id()];
    ++r.states;
    r.last = s;
    if (!r.tracking) return;
    r.tracked.emplace_back(s.controller_time_s(), s.seq());
    ++r.tracked_states;
    if (withhold_every_ > 0 && r.tracked_states % static_cast<uint64_t>(withhold_every_) == 0) {
      ++r.withheld;
      if (withhold_note_) {
        pbd::msg::RelayHold h;
        h.schema_version(pbd::msg::RelayHold_SCHEMA_VERSION);
        h.robot_id(s.robot_id());
        h.relay("tracker");
        h.topic("robot/state");
        h.withheld(r.withheld);
        h.stamp_ns(clock().now_ns());
        holds_out_.write(h);
      }
      return;
    }
    const double kp = 4.0, vmax = 0.2;
    double v[3] = {kp * (r.goal[0] - s.tcp_pose().position().x()), kp * (r.goal[1] - s.tcp_pose().position().y()),
                   kp * (r.goal[2] - s.tcp_pose().position().z())};
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (n > vmax) {
      for (double& x : v) x *= vmax / n;
    }
    r.cmd.schema_version(pbd::msg::TwistCommand_SCHEMA_VERSION);
    r.cmd.robot_id(s.robot_id());
    r.cmd.seq(r.cmd.seq() + 1);
    r.cmd.stamp_ns(clock().now_ns());
    r.cmd.state_stamp_ns(s.stamp_ns());
    r.cmd.twist().linear().x(v[0]);
    r.cmd.twist().linear().y(v[1]);
    r.cmd.twist().linear().z(v[2]);
    r.cmd.acceleration(2.0);
    r.cmd.horizon_s(0.05);
    if (twist_out_.write(r.cmd) == pbd::WriteResult::Ok) ++r.commands;
  }

  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::SimGroundTruth> truth_in_;
  pbd::Output<pbd::msg::TwistCommand> twist_out_;
  pbd::Output<pbd::msg::RobotControl> control_out_;
  pbd::Output<pbd::msg::SimHand> hand_out_;
  pbd::Output<pbd::msg::RelayHold> holds_out_;
  std::mutex mu_;
  int withhold_every_ = 0;
  bool withhold_note_ = false;
  std::map<std::string, Robot> robots_;
  std::map<std::string, std::vector<TruthRow>> truths_;
  uint64_t control_seq_ = 0, hand_seq_ = 0;
};
PBD_REGISTER_COMPONENT(SimTracker)

/// Under `clock: topic`: a 4 ms loop that records the process time of each iteration, and the stamp of the
/// latest ground truth it has seen.
class ClockFollower : public pbd::Component {
public:
  static void declare(pbd::Declare<ClockFollower>& d) {
    d.type("test_clock_follower", "A 4 ms loop on the process clock (ursim clock tests)")
        .read("truth", &ClockFollower::truth_in_, "sim/ground_truth", pbd::QosSpec::state_stream(), "ground truth");
  }
  void on_activate() override {
    ctx().loop(4ms, [this] {
      std::lock_guard<std::mutex> l(mu_);
      times_.push_back(clock().now_ns());
    });
  }
  std::vector<int64_t> times() {
    std::lock_guard<std::mutex> l(mu_);
    return times_;
  }

private:
  pbd::Input<pbd::msg::SimGroundTruth> truth_in_;
  std::mutex mu_;
  std::vector<int64_t> times_;
};
PBD_REGISTER_COMPONENT(ClockFollower)

using pbd::test::eventually;

pbd::HostOptions options() { return pbd::test::quiet_host_options(); }

pbd::ComponentInstance sim(const std::string& robot, const std::string& model, int64_t port_base, bool lockstep,
                           const std::string& clock = "none") {
  pbd::ComponentInstance c;
  c.type = "ursim";
  c.name = "sim_" + robot;
  c.params = {{"robot_id", robot},
              {"model", model},
              {"port_base", port_base},
              {"wait_for_commands", lockstep},
              // Lockstep holds while the loop answers within this; a test process starved for longer (seen
              // at load 8 with the test under nice) lets the simulation run free and states overwrite each
              // other (command_timeouts > 0 then says so). Commands older than their horizon are refused
              // by the bridge (wall-clock age), so a longer timeout would not help a starved loop.
              {"command_timeout_s", 0.2},
              {"clock", clock}};
  return c;
}

pbd::ComponentInstance bridge(const std::string& robot, const std::string& model, int64_t port_base, double hz) {
  pbd::ComponentInstance c;
  c.type = "ur10_bridge";
  c.name = "bridge_" + robot;
  c.params = {{"robot_id", robot},       {"model", model},         {"port_base", port_base},
              {"command_path", std::string("script_lines")},   // one URScript line per state: exact lockstep
              {"frequency", hz},         {"connect_timeout_s", 5.0}, {"reconnect_backoff_s", 0.05},
              {"max_linear_speed", 0.25}, {"linear_acceleration", 2.0}};
  return c;
}

pbd::Composition lab_of(int domain, std::vector<pbd::ComponentInstance> components) {
  pbd::Composition c = pbd::test::local_composition("ursim-test", domain);
  pbd::test::add_process(c, "lab", std::move(components));
  return c;
}

struct Lab {
  explicit Lab(const pbd::Composition& c) : host(c, "lab", options()) {
    const pbd::StartReport r = host.start();
    EXPECT_TRUE(r.ok) << r.str();
    tracker = dynamic_cast<SimTracker*>(host.component("tracker"));
  }
  ~Lab() { host.shutdown(); }
  pbd::ursim::UrSim* sim(const std::string& robot) { return dynamic_cast<pbd::ursim::UrSim*>(host.component("sim_" + robot)); }
  pbd::ur10::Ur10Bridge* bridge(const std::string& robot) {
    return dynamic_cast<pbd::ur10::Ur10Bridge*>(host.component("bridge_" + robot));
  }
  /// START, then the tracker closes the loop towards `offset` from where the tool is.
  std::array<double, 3> start_tracking(const std::string& robot, std::array<double, 3> offset) {
    EXPECT_TRUE(eventually([&] { return tracker->matched() && tracker->robot(robot).states > 10; }));
    EXPECT_EQ(tracker->control(robot, pbd::msg::ROBOT_START), pbd::WriteResult::Ok);
    EXPECT_TRUE(eventually([&] { return bridge(robot)->stats().started; }));
    const pbd::msg::RobotState s = tracker->robot(robot).last;
    const std::array<double, 3> goal{s.tcp_pose().position().x() + offset[0], s.tcp_pose().position().y() + offset[1],
                                     s.tcp_pose().position().z() + offset[2]};
    tracker->track(robot, goal);
    return goal;
  }
  pbd::ProcessHost host;
  SimTracker* tracker = nullptr;
};

pbd::ComponentInstance tracker() {
  pbd::ComponentInstance t;
  t.type = "test_sim_tracker";
  t.name = "tracker";
  return t;
}

pbd::Composition lab_composition_e(int domain, int64_t port_base) {
  return lab_of(domain, {sim("e", "ur10e", port_base, true), bridge("e", "ur10e", port_base, 500), tracker()});
}

double dist(const std::array<double, 3>& a, const std::array<double, 3>& b) {
  return std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

/// Rows of `robot` from its first commanded (speedl) step on.
std::vector<TruthRow> from_first_command(const std::vector<TruthRow>& rows) {
  auto it = std::find_if(rows.begin(), rows.end(), [](const TruthRow& r) { return r.command == "speedl"; });
  return {it, rows.end()};
}

/// The states a tracker missed or saw twice once the loop was closed. Until the first command reaches the
/// simulation it runs by the wall clock, and the states of that phase can outrun the tracker (its reader keeps
/// the newest); from then on every step waits for the command answering the last state, so once the commands
/// still in flight from that phase are used up (kSettle steps after the first commanded one), the tracker sees
/// every state exactly once, whatever the load.
struct Gaps {
  uint64_t count = 0, repeated = 0, skipped = 0, judged = 0;
  double min_dt = 1e9;   // smallest step between judged states [s]
  std::string log;       // the first gaps: controller times and bridge seqs
};
Gaps gaps_after(const std::vector<std::pair<double, uint64_t>>& tracked, double first_command_time, double period) {
  constexpr int kSettle = 10;
  Gaps g;
  for (size_t k = 1; k < tracked.size(); ++k) {
    if (tracked[k - 1].first < first_command_time + kSettle * period - 1e-9) continue;
    ++g.judged;
    const double dt = tracked[k].first - tracked[k - 1].first;
    if (dt > 1e-9) g.min_dt = std::min(g.min_dt, dt);
    if (std::abs(dt - period) <= 1e-6) continue;
    ++g.count;
    if (std::abs(dt) < 1e-9) ++g.repeated;
    else if (dt > period) ++g.skipped;
    if (g.log.size() < 400)
      g.log += " [t " + std::to_string(tracked[k - 1].first) + " -> " + std::to_string(tracked[k].first) + ", seq " +
               std::to_string(tracked[k - 1].second) + " -> " + std::to_string(tracked[k].second) + "]";
  }
  return g;
}

struct LoopRun {
  std::vector<TruthRow> rows;    // from the first commanded step, `steps` of them
  double reach_time = -1;        // controller time from the first command until within 1 mm of the goal [s]
  std::array<double, 3> goal{};
  SimTracker::Robot robot;
  pbd::ursim::UrSimStats sim;
};

/// One e-Series closed loop at 500 Hz through the bridge, lockstep on the simulator: `steps` control steps
/// from the first command; `busy` threads spin meanwhile (a loaded machine).
LoopRun closed_loop(int domain, int64_t port_base, size_t steps, int busy) {
  Lab lab(lab_composition_e(domain, port_base));
  LoopRun out;
  if (!lab.tracker) return out;
  std::atomic<bool> spin{true};
  std::vector<std::thread> hogs;
  for (int i = 0; i < busy; ++i) {
    hogs.emplace_back([&] {
      volatile double x = 1;
      while (spin.load(std::memory_order_relaxed)) x = x * 1.0000001 + 1e-9;
    });
  }
  out.goal = lab.start_tracking("e", {0.10, -0.05, 0.06});
  // From the loop's first commands on (before them the bridge's activation and start requests were single
  // commands the simulator waited for a follow-up of, once each).
  EXPECT_TRUE(eventually([&] { return from_first_command(lab.tracker->truths("e")).size() >= 10; }, 60s));
  const pbd::ursim::UrSimStats before = lab.sim("e")->stats();
  EXPECT_TRUE(eventually([&] { return from_first_command(lab.tracker->truths("e")).size() >= steps; }, 120s));
  out.robot = lab.tracker->robot("e");
  out.sim = lab.sim("e")->stats();
  out.sim.command_timeouts -= before.command_timeouts;
  out.sim.lockstep_waits -= before.lockstep_waits;
  out.sim.steps -= before.steps;
  lab.tracker->untrack("e");
  spin.store(false);
  for (auto& t : hogs) t.join();
  out.rows = from_first_command(lab.tracker->truths("e"));
  out.rows.resize(std::min(out.rows.size(), steps));
  for (const TruthRow& r : out.rows) {
    if (dist(r.p, out.goal) < 1e-3) {
      out.reach_time = r.time - out.rows.front().time;
      break;
    }
  }
  return out;
}

}  // namespace

// The closed loop through RTDE, the bridge, DDS and URScript runs in lockstep with the e-Series simulator: every
// 500 Hz state is answered by one command before the next control step, so no state is missed, the arm goes
// where the kinematics take it, and two busy threads on this 2-core machine change nothing but the wall time.
TEST(UrSimComponent, LockstepClosedLoopAt500HzDoesNotDependOnLoad) {
  const size_t steps = 1000;   // 2 s of controller time
  const LoopRun quiet = closed_loop(80, 1000, steps, 0);
  const LoopRun loaded = closed_loop(81, 1010, steps, 2);
  for (const LoopRun* run : {&quiet, &loaded}) {
    ASSERT_EQ(run->rows.size(), steps);
    // 500 Hz: consecutive ground-truth rows are consecutive control steps.
    for (size_t k = 1; k < run->rows.size(); ++k) {
      ASSERT_EQ(run->rows[k].step, run->rows[k - 1].step + 1) << "row " << k;
      ASSERT_NEAR(run->rows[k].time - run->rows[k - 1].time, 0.002, 1e-9);
    }
    // Once the loop is closed, the tracker sees every state exactly once (the phase in which it closes may skip
    // one: see SimTracker::on_state; that was the 1-2 "missed" states of earlier runs under load).
    const Gaps g = gaps_after(run->robot.tracked, run->rows.front().time, 0.002);
    EXPECT_EQ(g.count, 0u) << "robot/state missed states while commanding: " << g.repeated << " repeated, "
                           << g.skipped << " skipped (" << run->sim.command_timeouts << " command timeouts):" << g.log;
    EXPECT_GE(g.judged, steps - 20);
    EXPECT_GE(run->robot.tracked_states, steps - 5);
    EXPECT_NEAR(g.min_dt, 0.002, 1e-9);
    EXPECT_GE(run->sim.lockstep_waits + 2, run->sim.steps);   // every step waited for its command
    EXPECT_EQ(run->sim.command_timeouts, 0u);
    // The tool reached the goal (0.13 m away at up to 0.2 m/s, gain 4/s) within 1 mm, on a straight line.
    ASSERT_GT(run->reach_time, 0.5);
    EXPECT_LT(run->reach_time, 1.6);
    const auto& a = run->rows.front().p;
    const std::array<double, 3> dir{(run->goal[0] - a[0]) / dist(run->goal, a), (run->goal[1] - a[1]) / dist(run->goal, a),
                                    (run->goal[2] - a[2]) / dist(run->goal, a)};
    double off_line = 0;
    for (const TruthRow& r : run->rows) {
      const std::array<double, 3> d{r.p[0] - a[0], r.p[1] - a[1], r.p[2] - a[2]};
      const double along = d[0] * dir[0] + d[1] * dir[1] + d[2] * dir[2];
      off_line = std::max(off_line, std::sqrt(std::max(0.0, d[0] * d[0] + d[1] * d[1] + d[2] * d[2] - along * along)));
    }
    EXPECT_LT(off_line, 1.5e-3);
    EXPECT_LT(dist(run->rows.back().p, run->goal), 1e-3);
  }
  // Load changes the wall time, not the motion (up to the one-state phase in which the loop closes).
  EXPECT_NEAR(quiet.reach_time, loaded.reach_time, 0.0041);
  double worst = 0;
  for (size_t k = 0; k < steps; ++k) worst = std::max(worst, dist(quiet.rows[k].p, loaded.rows[k].p));
  EXPECT_LT(worst, 1e-3) << "trajectories of the quiet and the loaded run differ";
}

// A perturbation relay that holds back or drops a state leaves a step without an answer. Its note on
// perturbation/holds ends that step's wait at once, so the simulator stays in lockstep: no wait times out and
// the tracker still sees every state exactly once. Without the note each such step waits command_timeout_s and
// then runs free by the wall clock (that is what made simulated time outrun a jittered state stream).
TEST(UrSimComponent, ARelaysHoldEndsTheLockstepWaitOfItsStep) {
  struct Run {
    pbd::ursim::UrSimStats sim;
    SimTracker::Robot robot;
    double first_command_time = 0;
  };
  auto run = [](int domain, int64_t port_base, bool note, size_t steps) {
    Lab lab(lab_composition_e(domain, port_base));
    Run out;
    if (!lab.tracker) return out;
    EXPECT_TRUE(eventually([&] { return lab.tracker->holds_matched(); }));
    lab.start_tracking("e", {0.05, 0.02, 0.03});
    EXPECT_TRUE(eventually([&] { return from_first_command(lab.tracker->truths("e")).size() >= 10; }, 60s));
    out.first_command_time = from_first_command(lab.tracker->truths("e")).front().time;
    const pbd::ursim::UrSimStats before = lab.sim("e")->stats();
    lab.tracker->withhold_every(note ? 4 : 50, note);
    EXPECT_TRUE(eventually([&] { return from_first_command(lab.tracker->truths("e")).size() >= steps; }, 120s));
    lab.tracker->withhold_every(0, false);
    out.robot = lab.tracker->robot("e");
    out.sim = lab.sim("e")->stats();
    out.sim.command_timeouts -= before.command_timeouts;
    out.sim.withheld_waits -= before.withheld_waits;
    out.sim.relay_holds -= before.relay_holds;
    lab.tracker->untrack("e");
    return out;
  };
  const Run noted = run(87, 1080, true, 600);
  ASSERT_GT(noted.robot.withheld, 100u);
  EXPECT_EQ(noted.sim.command_timeouts, 0u);
  EXPECT_EQ(noted.sim.relay_holds, noted.robot.withheld);
  // Every withheld state ended its step's wait (a note that came after its step's answer would count for the next).
  EXPECT_NEAR(static_cast<double>(noted.sim.withheld_waits), static_cast<double>(noted.robot.withheld), 2.0);
  const Gaps g = gaps_after(noted.robot.tracked, noted.first_command_time, 0.002);
  EXPECT_EQ(g.count, 0u) << "states missed while a relay withheld some: " << g.repeated << " repeated, " << g.skipped
                         << " skipped:" << g.log;
  // The same holes without the notes: each waits out command_timeout_s and the simulator runs free.
  const Run silent = run(88, 1090, false, 400);
  ASSERT_GT(silent.robot.withheld, 2u);
  // (a hole that falls in a free-running step, or the last one still waiting when the stats are read, times nothing out)
  EXPECT_GE(silent.sim.command_timeouts, silent.robot.withheld / 2);
  EXPECT_EQ(silent.sim.withheld_waits, 0u);
}

// Two simulated robots and two bridges in one composition: robot ids are the instance keys of robot/state,
// the commands and sim/ground_truth, and each arm moves only by its own commands.
TEST(UrSimComponent, TwoRobotsInOneCompositionAreKeyedByRobotId) {
  Lab lab(lab_of(82, {sim("left", "ur10", 1020, true), sim("right", "ur10e", 1030, true),
                   bridge("left", "ur10", 1020, 125), bridge("right", "ur10e", 1030, 500), tracker()}));
  ASSERT_TRUE(lab.tracker);
  ASSERT_TRUE(eventually([&] { return lab.tracker->robot("left").states > 10 && lab.tracker->robot("right").states > 10; }));
  EXPECT_EQ(lab.tracker->robot("left").last.controller_major(), 3u);
  EXPECT_EQ(lab.tracker->robot("right").last.controller_major(), 5u);
  const auto left_goal = lab.start_tracking("left", {0.08, 0, 0});
  const auto right_goal = lab.start_tracking("right", {0, -0.08, 0});
  auto at = [&](const std::string& r, const std::array<double, 3>& g) {
    const auto rows = lab.tracker->truths(r);
    return !rows.empty() && dist(rows.back().p, g) < 1e-3;
  };
  ASSERT_TRUE(eventually([&] { return at("left", left_goal) && at("right", right_goal); }, 120s));
  for (const char* r : {"left", "right"}) {
    const auto rows = from_first_command(lab.tracker->truths(r));
    ASSERT_FALSE(rows.empty()) << r;
    const auto& p0 = rows.front().p;
    const auto& p1 = rows.back().p;
    if (std::string(r) == "left") {
      EXPECT_NEAR(p1[0] - p0[0], 0.08, 2e-3);
      EXPECT_NEAR(p1[1] - p0[1], 0.0, 1.5e-3);
    } else {
      EXPECT_NEAR(p1[0] - p0[0], 0.0, 1.5e-3);
      EXPECT_NEAR(p1[1] - p0[1], -0.08, 2e-3);
    }
    // One tracker serves both streams (125 + 500 Hz), each in lockstep with its own simulator.
    const double period = std::string(r) == "left" ? 0.008 : 0.002;
    const Gaps g = gaps_after(lab.tracker->robot(r).tracked, rows.front().time, period);
    EXPECT_EQ(g.count, 0u) << r << ":" << g.log;
    EXPECT_GT(g.judged, 50u) << r;
    EXPECT_NEAR(g.min_dt, period, 1e-9) << r;
    EXPECT_EQ(lab.bridge(r)->stats().refused_other, 0u) << r;
  }
  // 125 Hz and 500 Hz states, each robot at its own controller's rate.
}

// Kinesthetic teaching in simulation: in freedrive (the bridge's FREEDRIVE_ON, or the teach button) the simulated
// hand pulls the tool; robot/state says freedrive; velocity commands are refused; letting go leaves the arm still.
TEST(UrSimComponent, TheSimulatedHandGuidesTheArmInFreedrive) {
  Lab lab(lab_of(83, {sim("h", "ur10", 1040, false), bridge("h", "ur10", 1040, 125), tracker()}));
  ASSERT_TRUE(lab.tracker);
  ASSERT_TRUE(eventually([&] { return lab.tracker->matched() && lab.tracker->robot("h").states > 10; }));
  auto last = [&] { return lab.tracker->truths("h").back(); };
  ASSERT_EQ(lab.tracker->control("h", pbd::msg::ROBOT_FREEDRIVE_ON), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return lab.tracker->robot("h").last.freedrive() && last().freedrive; }));
  const double v = 0.04;
  ASSERT_TRUE(eventually([&] {
    lab.tracker->hand("h", true, v);   // best effort: written until the simulator holds it
    return last().holding;
  }));
  const TruthRow a = last();
  ASSERT_TRUE(eventually([&] { return last().time > a.time + 1.0; }));
  const TruthRow b = last();
  const double dx = b.p[0] - a.p[0];
  EXPECT_GT(dx, 0.8 * v * (b.time - a.time));   // the tool follows the pull (compliance time constant 0.08 s)
  EXPECT_LT(dx, 1.05 * v * (b.time - a.time));
  EXPECT_NEAR(b.p[1], a.p[1], 2e-3);
  // Velocity commands are refused in freedrive.
  lab.tracker->track("h", {a.p[0], a.p[1], a.p[2]});
  ASSERT_TRUE(eventually([&] { return lab.bridge("h")->stats().commands_refused > 5; }));
  EXPECT_EQ(lab.bridge("h")->stats().commands_sent, 0u);
  lab.tracker->untrack("h");
  // Let go: the arm comes to rest where the hand left it.
  ASSERT_TRUE(eventually([&] {
    lab.tracker->hand("h", false, 0);
    return !last().holding;
  }));
  const TruthRow c = last();
  ASSERT_TRUE(eventually([&] { return last().time > c.time + 0.5; }));
  const TruthRow d = last();
  EXPECT_LT(dist(c.p, d.p), 0.01);
  ASSERT_TRUE(eventually([&] { return dist(last().p, d.p) < 1e-6; }));   // still
  // The teach button alone gives freedrive (RTDE robot_status_bits bit 2), which the bridge reports.
  ASSERT_EQ(lab.tracker->control("h", pbd::msg::ROBOT_FREEDRIVE_OFF), pbd::WriteResult::Ok);
  ASSERT_TRUE(eventually([&] { return !lab.tracker->robot("h").last.freedrive() && !last().freedrive; }));
  ASSERT_TRUE(eventually([&] {
    lab.tracker->hand("h", true, -v, true);
    return last().freedrive && lab.tracker->robot("h").last.freedrive();
  }));
  const TruthRow e = last();
  ASSERT_TRUE(eventually([&] { return last().time > e.time + 0.5; }));
  EXPECT_LT(last().p[0], e.p[0] - 0.5 * v * 0.5);
  EXPECT_EQ(lab.tracker->control("h", pbd::msg::ROBOT_START), pbd::WriteResult::Ok);   // refused in freedrive
  std::this_thread::sleep_for(50ms);
  EXPECT_FALSE(lab.bridge("h")->stats().started);
}

// The simulator is the composition's clock: a `clock: topic` process follows its time in lockstep, every 4 ms
// deadline of its loop in order, at the simulator's stamps.
TEST(UrSimComponent, ProcessesWithATopicClockFollowTheSimulatorInLockstep) {
  pbd::Composition c = lab_of(84, {sim("c", "ur10e", 1050, false, "lockstep")});
  pbd::ProcessSpec f;
  f.name = "follower";
  f.machine = "local";
  f.clock.kind = pbd::ClockKind::Topic;
  pbd::ComponentInstance fc;
  fc.type = "test_clock_follower";
  fc.name = "follower";
  f.components = {fc};
  c.processes.push_back(f);
  pbd::ProcessHost follower(c, "follower", options());
  pbd::ProcessHost simhost(c, "lab", options());
  ASSERT_TRUE(simhost.start().ok);
  ASSERT_TRUE(follower.start().ok);
  auto* fol = dynamic_cast<ClockFollower*>(follower.component("follower"));
  auto* s = dynamic_cast<pbd::ursim::UrSim*>(simhost.component("sim_c"));
  ASSERT_TRUE(fol && s);
  // Joined: from now on every tick is acknowledged by the follower after its due iterations ran.
  ASSERT_TRUE(eventually([&] { return fol->times().size() >= 10; }, 60s));
  const pbd::ursim::UrSimStats joined = s->stats();
  ASSERT_TRUE(eventually([&] { return fol->times().size() >= 300; }, 60s));   // 1.2 s of simulated time
  simhost.shutdown();
  follower.shutdown();
  const std::vector<int64_t> t = fol->times();
  // Every deadline in order, at the simulator's time, once joined (the iterations around the first tick are not checked).
  for (size_t k = 11; k < t.size(); ++k) ASSERT_EQ(t[k] - t[k - 1], 4000000) << "iteration " << k << " of " << t.size();
  const pbd::ursim::UrSimStats st = s->stats();
  EXPECT_GE(st.clock_ticks, 2 * t.size());   // one tick per 2 ms control step, the follower joined later
  EXPECT_EQ(st.clock_timeouts, joined.clock_timeouts) << "a tick the follower did not acknowledge in time";
  EXPECT_LE(t.back(), s->stamp_of(st.time_s));   // the follower's time never runs ahead of the simulator's
  EXPECT_GE(t.back(), s->stamp_of(st.time_s) - 200000000);
}

// Bad parameters fail the simulator's configure with the parameter's name; a taken port names the port.
TEST(UrSimComponent, BadParametersAndTakenPortsAreNamed) {
  {
    pbd::ComponentInstance bad = sim("b", "ur10", 1060, false);
    bad.params["initial_q"] = std::vector<double>{0, 0, 0, 0, 0};
    pbd::ProcessHost host(lab_of(85, {bad}), "lab", options());
    const pbd::StartReport r = host.start();
    EXPECT_FALSE(r.ok);
    EXPECT_NE(r.str().find("initial_q"), std::string::npos) << r.str();
    host.shutdown();
  }
  pbd::ProcessHost first(lab_of(86, {sim("p", "ur10", 1070, false)}), "lab", options());
  ASSERT_TRUE(first.start().ok);
  pbd::ProcessHost second(lab_of(86, {sim("p", "ur10", 1070, false)}), "lab", options());
  const pbd::StartReport r = second.start();
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.str().find("31069"), std::string::npos) << r.str();   // dashboard 29999 + 1070
  second.shutdown();
  first.shutdown();
}
