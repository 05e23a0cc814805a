// Item 5 of issue 11, deterministic debugging: the simulated lab (config/compositions/sim_lab.yaml, lockstep on the
// simulator's clock; its 5 demonstrations, 2 new starts to keep it short) is recorded by the project's recorder
// (config/compositions/sim_lab_record.yaml: its `recording` process's mcap_recorder, on the compared topics), then
//   1. EXACT: the recorded robot/state, models/ds, task/target, safety/status and executor/control, in the
//      player's order (pbd::bag::Player on a fake clock), decoded from their CDR into a fresh DsPolicy (the
//      executor's DDS-free core, configured from the composition's parameters) give the recorded robot/cmd_twist
//      command by command, bit for bit, for the same states;
//   2. THROUGH DDS: the same topics replayed (pbd::bag::Replay, lockstep replay clock) into a fresh
//      ds_policy_executor on a `clock: topic` process give the recorded commands within a stated tolerance.
// What breaks exactness and how the test resolves it: executor/control and robot/state reach the executor on two
// readers (control queued, state inline), so whether a START/STOP took effect before or after the state that
// arrived with it is a race the recording's log_time order cannot show. The executor's own executor/status, which
// it publishes when it takes a control message, carries the number of commands it had sent: the core gets each
// START/STOP right before the state that answered the next command. The executor's clock is not the recorder's:
// each recorded command carries the executor's time, at which the core steps; steps without a new state (stale,
// state_stamp 0) are made where they happened; states the executor dropped while busy (a recorded state between two
// consecutive commands while it publishes) are skipped. Through DDS the same race happens again in the
// fresh executor (nothing can order two readers), so a start can take effect one state earlier or later: then the
// commands of that execution are those of a trajectory one control period shifted. DDS domains 6 (the lab) and 7
// (the replay); ursim port_base 1600.
#include "player_test_util.hpp"

#include "../common/host_test_util.hpp"

#include <pbd/bag/player_dds.hpp>
#include <pbd/composition_loader.hpp>
#include <pbd/executor/ds_policy.hpp>
#include <pbd/lab/conversions.hpp>
#include <pbd/msg/ExecutionPubSubTypes.h>
#include <pbd/msg/RobotPubSubTypes.h>
#include <pbd/msg/SensingPubSubTypes.h>
#include <pbd/msg/TrainingPubSubTypes.h>
#include <pbd/runtime.hpp>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>
#include <thread>
#include <unistd.h>

namespace fs = std::filesystem;
using namespace std::chrono_literals;

namespace pbd::bag {
namespace {

const std::vector<std::string> kRecorded{"robot/state", "models/ds", "task/target", "safety/status", "executor/control",
                                         "executor/status", "robot/cmd_twist"};
const std::vector<std::string> kInputs{"robot/state", "models/ds", "task/target", "safety/status", "executor/control"};

template <class T, class PubSub>
bool decode(const raw::Sample& s, T& out) {
  PubSub t;
  eprosima::fastrtps::rtps::SerializedPayload_t pl(static_cast<uint32_t>(s.cdr.size()));
  std::copy(s.cdr.begin(), s.cdr.end(), pl.data);
  pl.length = static_cast<uint32_t>(s.cdr.size());
  return t.deserialize(&pl, &out);
}

ComponentInstance* find(Composition& c, const std::string& name) {
  for (auto& p : c.processes)
    for (auto& i : p.components)
      if (i.name == name) return &i;
  return nullptr;
}

/// The executor's ExecutorConfig from its composition parameters (as the component's on_configure maps them).
executor::ExecutorConfig config_of(const ComponentInstance& i) {
  auto d = [&](const char* k) { return std::get<double>(i.params.at(k)); };
  executor::ExecutorConfig c;
  c.space = executor::parse_space(std::get<std::string>(i.params.at("space")));
  c.arm = std::get<std::string>(i.params.at("arm")) == "ur10e" ? pbd::ur::Model::UR10e : pbd::ur::Model::UR10;
  c.max_linear_speed = d("max_linear_speed");
  c.max_linear_acceleration = d("max_linear_acceleration");
  c.max_angular_speed = d("max_angular_speed");
  c.joint_speed_fraction = d("joint_speed_fraction");
  c.max_joint_acceleration = d("max_joint_acceleration");
  c.speed_factor = d("speed_factor");
  c.horizon_s = d("horizon_s");
  c.converged_tolerance = d("converged_tolerance");
  c.max_state_age_s = d("max_state_age_s");
  c.safety_required = std::get<bool>(i.params.at("safety_required"));
  c.max_safety_age_s = d("max_safety_age_s");
  c.check_max_time_s = d("check_max_time_s");
  const auto& lo = std::get<std::vector<double>>(i.params.at("workspace_min"));
  const auto& hi = std::get<std::vector<double>>(i.params.at("workspace_max"));
  for (int k = 0; k < 3; ++k) {
    c.workspace_min[k] = lo[k];
    c.workspace_max[k] = hi[k];
  }
  return c;
}

/// Every event of the recording in the player's order (fake clock: the caller's time jumps to each due time).
struct Collect : PlayerSink {
  struct E {
    std::string topic;
    int64_t log_time;
    raw::Sample sample;
  };
  std::vector<E> events;
  bool sample(const PlayerEvent& e) override {
    events.push_back({e.topic->info.topic, e.time_ns, *e.sample});
    return true;
  }
  void clock(int64_t) override {}
};

struct Cmd {
  uint64_t seq = 0;
  int64_t stamp = 0;         // the executor's clock when it computed it
  int64_t state_stamp = 0;   // 0: a step without a new state (robot/state went stale)
  std::array<double, 6> twist{};
  double acceleration = 0, horizon = 0;
};
Cmd cmd_of(const pbd::msg::TwistCommand& t) {
  Cmd c;
  c.seq = t.seq();
  c.stamp = t.stamp_ns();
  c.state_stamp = t.state_stamp_ns();
  c.twist = {t.twist().linear().x(), t.twist().linear().y(), t.twist().linear().z(),
             t.twist().angular().x(), t.twist().angular().y(), t.twist().angular().z()};
  c.acceleration = t.acceleration();
  c.horizon = t.horizon_s();
  return c;
}

TEST(PlayerLab, RecordedSimLabGivesTheSameCommandsExactlyOnTheCoreAndWithinToleranceThroughDds) {
  const fs::path out = fs::temp_directory_path() / ("pbd_player_lab_" + std::to_string(::getpid()));
  fs::remove_all(out);
  fs::create_directories(out);
  const std::string bag = (out / "sim_lab.mcap").string();
  // The lab as users record it: sim_lab_record.yaml, whose `recording` process runs the project's mcap_recorder
  // (here on the replayed and compared topics only, so the recorder adds little load to the lab).
  Composition c = load_composition(std::string(PBD_SOURCE_DIR) + "/config/compositions/sim_lab_record.yaml");
  c.dds.domain = 6;
  {
    ComponentInstance* r = find(c, "bag_recorder");
    ASSERT_NE(r, nullptr) << "sim_lab_record.yaml has the mcap_recorder `bag_recorder`";
    ASSERT_EQ(r->type, "mcap_recorder");
    r->params["output"] = bag;
    r->params["topics"] = kRecorded;
    r->params["depth"] = int64_t{5000};
    r->params["overwrite"] = true;
  }
  find(c, "ursim")->params["port_base"] = int64_t{1600};
  find(c, "bridge")->params["port_base"] = int64_t{1600};
  find(c, "recorder")->params["dataset_dir"] = (out / "datasets").string();
  // a loaded machine can stall the free-running simulator's state stream during teaching (the teach phase is not
  // in lockstep): take such demonstrations rather than refuse them, so the lab always learns (what is tested here
  // is the replay of what it did, not the teaching)
  find(c, "recorder")->params["max_gap_s"] = 0.5;
  find(c, "trainer")->params["model_dir"] = (out / "models").string();
  find(c, "runner")->params["report_dir"] = out.string();
  find(c, "runner")->params["exit_when_done"] = false;
  find(c, "runner")->params["start_offsets"] = std::vector<double>{0.05, -0.04, 0.0, -0.04, 0.05, 0.03};
  const auto t_lab = std::chrono::steady_clock::now();
  {
    std::vector<std::unique_ptr<ProcessHost>> hosts;   // `recording` first: it is the first process
    for (const auto& p : c.processes) {
      hosts.push_back(std::make_unique<ProcessHost>(c, p.name, pbd::test::quiet_host_options()));
      const StartReport r = hosts.back()->start();
      ASSERT_TRUE(r.ok) << p.name << ": " << r.str();
    }
    const auto give_up = std::chrono::steady_clock::now() + 120s;   // hang guard only (the lab takes ~10 s)
    while (!fs::exists(out / "report.csv") && std::chrono::steady_clock::now() < give_up) std::this_thread::sleep_for(50ms);
    std::this_thread::sleep_for(300ms);
    for (auto it = hosts.rbegin(); it != hosts.rend(); ++it) (*it)->shutdown();   // the recorder closes the file last
  }
  ASSERT_TRUE(fs::exists(out / "report.csv")) << "the lab did not finish";
  std::map<std::string, uint64_t> counts;   // from the file's summary (the recorder closed it)
  {
    mcap::Reader r(bag);
    ASSERT_TRUE(r.has_summary()) << bag << ": " << r.summary_problem();
    ASSERT_TRUE(r.summary().statistics.has_value());
    for (const auto& [id, n] : r.summary().statistics->channel_message_counts) {
      const auto& ch = r.summary().channels.at(id);
      if (!is_instance_channel(ch.topic, ch.message_encoding)) counts[ch.topic] = n;
    }
    bool dropped_meta = false;
    for (const auto& md : r.read_metadata()) {
      if (md.name != kMetaDropped) continue;
      dropped_meta = true;
      for (const auto& [topic, v] : md.metadata) EXPECT_EQ(v, "reader=0 queue=0") << topic << ": the recorder lost samples";
    }
    EXPECT_TRUE(dropped_meta) << "the recorder's drop counts";
  }
  std::printf("sim lab recorded by mcap_recorder in %.1f s:",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t_lab).count());
  for (const auto& [t, n] : counts) std::printf(" %s %llu", t.c_str(), static_cast<unsigned long long>(n));
  std::printf("\n");
  ASSERT_GT(counts["robot/state"], 100u);
  ASSERT_GT(counts["robot/cmd_twist"], 100u);
  ASSERT_GE(counts["models/ds"], 1u);
  ASSERT_GE(counts["executor/control"], 2u);

  // ---- 1. EXACT on the core, fed in the player's order
  PlayerOptions po;
  po.publish_commands = true;   // executor/control and robot/cmd_twist are command topics
  po.clock = false;
  Player p(bag, po);
  Collect all;
  p.start(0);
  while (!p.done()) p.poll(p.next_due(), all);
  std::vector<Cmd> recorded;
  std::map<uint64_t, size_t> by_seq;
  struct StatusSnap {
    int64_t log_time;
    pbd::msg::ExecutorState state;
    std::string reason;
    uint64_t commands;
  };
  std::vector<StatusSnap> statuses;
  for (const auto& e : all.events) {
    if (e.topic == "robot/cmd_twist") {
      pbd::msg::TwistCommand t;
      ASSERT_TRUE((decode<pbd::msg::TwistCommand, pbd::msg::TwistCommandPubSubType>(e.sample, t)));
      by_seq[t.seq()] = recorded.size();
      recorded.push_back(cmd_of(t));
    } else if (e.topic == "executor/status") {
      pbd::msg::ExecutorStatus s;
      ASSERT_TRUE((decode<pbd::msg::ExecutorStatus, pbd::msg::ExecutorStatusPubSubType>(e.sample, s)));
      statuses.push_back({e.log_time, s.state(), s.reason(), s.commands()});
    }
  }
  if (std::getenv("PBD_TEST_VERBOSE")) {
    for (const auto& st : statuses)
      std::printf("status at %lld: state %d commands %llu reason %s\n", static_cast<long long>(st.log_time),
                  static_cast<int>(st.state), static_cast<unsigned long long>(st.commands), st.reason.c_str());
  }
  // Where each START / STOP took effect: the executor publishes its status when it takes one, with the number of
  // commands it had sent (N); it then acted on the state that command N + 1 answered. A START's status is the first
  // one entering CHECKING after it, a STOP's the first one entering "stopped by request" — before the next control
  // message of the other kind (a STOP while the executor is not moving changes nothing and has no such status: it
  // stays in log order, where it also changes nothing).
  struct Control {
    size_t event;
    pbd::msg::ExecutorCommand command;
  };
  std::vector<Control> controls;
  for (size_t i = 0; i < all.events.size(); ++i) {
    if (all.events[i].topic != "executor/control") continue;
    pbd::msg::ExecutorControl m;
    ASSERT_TRUE((decode<pbd::msg::ExecutorControl, pbd::msg::ExecutorControlPubSubType>(all.events[i].sample, m)));
    controls.push_back({i, m.command()});
  }
  auto entering = [&](size_t k, pbd::msg::ExecutorCommand cmd) {
    auto is = [&](const StatusSnap& st) {
      return cmd == pbd::msg::EXECUTOR_START ? st.state == pbd::msg::EXECUTOR_CHECKING
                                             : st.reason.rfind("stopped by request", 0) == 0;
    };
    return is(statuses[k]) && (k == 0 || !is(statuses[k - 1]));
  };
  struct Placement {
    uint64_t commands;   // N
    int64_t stamp;       // the state command N + 1 answered
  };
  std::map<size_t, Placement> control_before_state;   // event index of a control message → where
  size_t starts = 0, starts_resolved = 0, stops_resolved = 0;
  std::set<size_t> claimed;
  for (size_t ci = 0; ci < controls.size(); ++ci) {
    const Control& ctl = controls[ci];
    if (ctl.command == pbd::msg::EXECUTOR_SET_SPEED_FACTOR) continue;
    starts += ctl.command == pbd::msg::EXECUTOR_START ? 1 : 0;
    // from the previous control message on: the recorder may take the status before the control message that
    // caused it (two readers), but only a START enters CHECKING and only a STOP enters "stopped by request"
    const int64_t from = ci > 0 ? all.events[controls[ci - 1].event].log_time : INT64_MIN;
    int64_t until = INT64_MAX;
    for (size_t cj = ci + 1; cj < controls.size(); ++cj) {
      if (controls[cj].command != ctl.command) {
        until = all.events[controls[cj].event].log_time;
        break;
      }
    }
    for (size_t k = 0; k < statuses.size(); ++k) {
      if (statuses[k].log_time < from || claimed.count(k) || !entering(k, ctl.command)) continue;
      if (statuses[k].log_time >= until) break;
      auto next = by_seq.find(statuses[k].commands + 1);
      if (next == by_seq.end()) break;
      claimed.insert(k);
      control_before_state[ctl.event] = {statuses[k].commands, recorded[next->second].state_stamp};
      (ctl.command == pbd::msg::EXECUTOR_START ? starts_resolved : stops_resolved) += 1;
      if (std::getenv("PBD_TEST_VERBOSE"))
        std::printf("control %zu (command %d, log %lld) placed: N %llu before state %lld (status %zu at %lld)\n", ci,
                    static_cast<int>(ctl.command), static_cast<long long>(all.events[ctl.event].log_time),
                    static_cast<unsigned long long>(statuses[k].commands),
                    static_cast<long long>(recorded[next->second].state_stamp), k,
                    static_cast<long long>(statuses[k].log_time));
      break;
    }
  }
  EXPECT_EQ(starts_resolved, starts) << "every START's status names where it took effect";
  std::printf("executor/control: %zu messages, %zu of %zu STARTs and %zu STOPs placed by the executor's status\n",
              controls.size(), starts_resolved, starts, stops_resolved);

  ComponentInstance* ex = find(c, "executor");
  const std::string robot_id = std::get<std::string>(ex->params.at("robot_id"));
  executor::DsPolicy policy(config_of(*ex));
  executor::StepInput in;
  double last_time = 0;
  uint64_t last_seq = 0;
  size_t not_taken = 0;   // recorded states the original executor did not take
  std::vector<std::pair<int64_t, executor::Command>> core;   // the core's commands in order, with their state's stamp
  uint64_t core_commands = 0;
  std::map<size_t, Placement> pending_controls = control_before_state;
  // The executor's clock: each command carries the time it was computed at (its state's arrival on the executor's
  // clock), so the core steps at those times. A command with state_stamp 0 was a step without a new state (the
  // executor's robot/state max_age ran out on its clock: a loaded machine); the core makes it at the same place
  // (after command seq - 1, before the state of command seq + 1) at its recorded time.
  std::sort(recorded.begin(), recorded.end(), [](const Cmd& a, const Cmd& b) { return a.seq < b.seq; });
  std::map<int64_t, std::deque<int64_t>> now_of_state;
  struct StaleStep {
    uint64_t commands;
    int64_t stamp;
    int64_t now;
  };
  std::vector<StaleStep> stale;
  for (size_t k = 0; k < recorded.size(); ++k) {
    if (recorded[k].state_stamp != 0) {
      now_of_state[recorded[k].state_stamp].push_back(recorded[k].stamp);
    } else {
      int64_t next = INT64_MIN;
      for (size_t j = k + 1; j < recorded.size() && next == INT64_MIN; ++j)
        if (recorded[j].state_stamp != 0) next = recorded[j].state_stamp;
      stale.push_back({recorded[k].seq - 1, next, recorded[k].stamp});
    }
  }
  auto apply_control = [&](const raw::Sample& s) {
    pbd::msg::ExecutorControl m;
    ASSERT_TRUE((decode<pbd::msg::ExecutorControl, pbd::msg::ExecutorControlPubSubType>(s, m)));
    if (!m.robot_id().empty() && m.robot_id() != robot_id) return;
    if (m.command() == pbd::msg::EXECUTOR_START) policy.start();
    if (m.command() == pbd::msg::EXECUTOR_STOP) policy.stop();
    if (m.command() == pbd::msg::EXECUTOR_SET_SPEED_FACTOR) policy.set_speed_factor(m.speed_factor());
  };
  std::string model_name;
  for (size_t i = 0; i < all.events.size(); ++i) {
    const auto& e = all.events[i];
    if (e.topic == "models/ds") {
      pbd::msg::DsModel m;
      ASSERT_TRUE((decode<pbd::msg::DsModel, pbd::msg::DsModelPubSubType>(e.sample, m)));
      policy.set_model(pbd::lab::from_msg(m).model, e.log_time);
      model_name = m.name();
    } else if (e.topic == "task/target") {
      pbd::msg::Target t;
      ASSERT_TRUE((decode<pbd::msg::Target, pbd::msg::TargetPubSubType>(e.sample, t)));
      if ((t.robot_id().empty() || t.robot_id() == robot_id) && (t.model_name().empty() || t.model_name() == model_name))
        policy.set_target(t.position().data(), static_cast<int>(t.position().size()));
    } else if (e.topic == "safety/status") {
      pbd::msg::SafetyStatus s;
      ASSERT_TRUE((decode<pbd::msg::SafetyStatus, pbd::msg::SafetyStatusPubSubType>(e.sample, s)));
      if (s.robot_id().empty() || s.robot_id() == robot_id) {
        in.safety.stamp_ns = e.log_time;
        in.safety.speed_scale = s.speed_scale();
        in.safety.sensor_ok = s.sensor_ok();
      }
    } else if (e.topic == "executor/control") {
      if (!control_before_state.count(i)) apply_control(e.sample);   // else at the state it took effect on
    } else if (e.topic == "robot/state") {
      pbd::msg::RobotState s;
      ASSERT_TRUE((decode<pbd::msg::RobotState, pbd::msg::RobotStatePubSubType>(e.sample, s)));
      if (s.robot_id() != robot_id) continue;
      if (std::getenv("PBD_TEST_VERBOSE") && last_seq && s.seq() != last_seq + 1)
        std::printf("robot/state gap: seq %llu after %llu\n", static_cast<unsigned long long>(s.seq()),
                    static_cast<unsigned long long>(last_seq));
      last_seq = s.seq();
      // (the bridge stamps on the process clock: two states may carry the same stamp, the count tells them apart)
      for (bool again = true; again;) {
        again = false;
        for (auto it = pending_controls.begin(); it != pending_controls.end(); ++it) {
          if (it->second.stamp == s.stamp_ns() && it->second.commands == core_commands) {
            apply_control(all.events[it->first].sample);
            pending_controls.erase(it);
            again = true;
            break;
          }
        }
        for (auto it = stale.begin(); !again && it != stale.end(); ++it) {
          if (it->stamp == s.stamp_ns() && it->commands == core_commands) {
            in.now_ns = it->now;
            const executor::Command cmd = policy.step(in, 0.008);
            if (cmd.publish) {
              ++core_commands;
              core.emplace_back(0, cmd);
            }
            stale.erase(it);
            again = true;
            break;
          }
        }
      }
      // While it publishes (checking, running, converged) the executor answers every state it takes: a state between
      // two recorded commands was not taken (its best-effort inline input keeps one pending state and drops the
      // older while a step runs — the pre-execution check's steps on a loaded machine). The core skips it too.
      const executor::State ps = policy.state();
      if ((ps == executor::State::Checking || ps == executor::State::Running || ps == executor::State::Converged) &&
          core_commands < recorded.size() && recorded[core_commands].state_stamp != s.stamp_ns() &&
          recorded[core_commands].state_stamp != 0) {
        ++not_taken;
        continue;
      }
      auto& nows = now_of_state[s.stamp_ns()];
      const int64_t now = nows.empty() ? e.log_time : nows.front();
      executor::RobotInput& r = in.state;
      r.stamp_ns = now;
      const auto& tp = s.tcp_pose();
      r.tcp_pose = {tp.position().x(), tp.position().y(), tp.position().z(),
                    tp.rotation().x(), tp.rotation().y(), tp.rotation().z()};
      for (int k = 0; k < 6; ++k) r.q[k] = s.q()[k];
      r.safety_mode = static_cast<int32_t>(s.safety_mode());
      r.protective_stop = s.protective_stop();
      r.freedrive = s.freedrive();
      double dt = last_time > 0 ? s.controller_time_s() - last_time : 0.008;
      if (!(dt > 0) || dt > 0.1) dt = 0.008;
      last_time = s.controller_time_s();
      in.now_ns = now;
      const executor::Command cmd = policy.step(in, dt);
      if (cmd.publish) {
        if (!nows.empty()) nows.pop_front();
        if (std::getenv("PBD_TEST_VERBOSE") && core_commands < 3)
          std::printf("core command %llu at state %lld (log %lld)\n", static_cast<unsigned long long>(core_commands + 1),
                      static_cast<long long>(s.stamp_ns()), static_cast<long long>(e.log_time));
        ++core_commands;
        core.emplace_back(s.stamp_ns(), cmd);
      }
    }
  }
  size_t exact = 0, moving = 0;
  EXPECT_TRUE(pending_controls.empty()) << "every placed control message was applied";
  for (size_t i = 0; i < recorded.size(); ++i) ASSERT_EQ(recorded[i].seq, i + 1) << "the recorder lost a command";
  for (const Cmd& r : recorded) {
    ASSERT_LE(r.seq, core.size()) << "recorded command " << r.seq << ": the core made fewer";
    EXPECT_EQ(core[r.seq - 1].first, r.state_stamp) << "command " << r.seq << " answers the same state";
    const executor::Command& k = core[r.seq - 1].second;
    bool same = k.acceleration == r.acceleration && k.horizon_s == r.horizon;
    for (int j = 0; j < 6; ++j) same = same && k.twist[j] == r.twist[j];   // bit for bit
    if (std::getenv("PBD_TEST_VERBOSE") && r.seq < 40) {
      std::printf("cmd %llu state %lld: recorded |v| %.6f core |v| %.6f core state %s\n", static_cast<unsigned long long>(r.seq),
                  static_cast<long long>(r.state_stamp), std::hypot(r.twist[0], r.twist[1], r.twist[2]),
                  std::hypot(k.twist[0], k.twist[1], k.twist[2]), executor::to_string(k.state));
    }
    if (!same && exact + 1 == r.seq && std::getenv("PBD_TEST_VERBOSE")) {
      std::printf("first difference at command %llu (state %lld): recorded %.17g %.17g %.17g %.17g %.17g %.17g a %g h %g,"
                  " core %.17g %.17g %.17g %.17g %.17g %.17g a %g h %g\n", static_cast<unsigned long long>(r.seq),
                  static_cast<long long>(r.state_stamp), r.twist[0], r.twist[1], r.twist[2], r.twist[3], r.twist[4],
                  r.twist[5], r.acceleration, r.horizon, k.twist[0], k.twist[1], k.twist[2], k.twist[3], k.twist[4],
                  k.twist[5], k.acceleration, k.horizon_s);
    }
    EXPECT_TRUE(same) << "command " << r.seq << " differs";
    exact += same ? 1 : 0;
    bool nonzero = false;
    for (double v : r.twist) nonzero |= v != 0;
    moving += nonzero ? 1 : 0;
  }
  EXPECT_EQ(core_commands, recorded.size()) << "the core made as many commands as were recorded";
  EXPECT_GT(moving, 100u) << "the executions moved the arm";
  size_t stale_steps = 0;
  for (const Cmd& r : recorded) stale_steps += r.state_stamp == 0 ? 1 : 0;
  std::printf("core: %zu of %zu recorded commands identical bit for bit (%zu moving, %zu from stale-state steps, %zu "
              "recorded states the executor had dropped), %llu core commands\n", exact, recorded.size(), moving, stale_steps,
              not_taken, static_cast<unsigned long long>(core_commands));

  // ---- 2. THROUGH DDS: replayed into a fresh ds_policy_executor on the replay clock
  std::string params;
  for (const auto& [k, v] : ex->params) params += (params.empty() ? "" : ", ") + k + ": " + pbd::to_string(v);
  const Composition rc = load_composition_text(
      "name: player_lab_replay\ndds: { domain: 7, discovery: multicast, lease_announcement_s: 0.5 }\n"
      "machines: { local: { address: 127.0.0.1 } }\nprocesses:\n"
      "  - name: control\n    machine: local\n    clock: topic\n    components:\n"
      "      - type: ds_policy_executor\n        name: executor\n        params: { " + params + " }\n",
      "player_lab_replay");
  ProcessHost host(rc, "control", pbd::test::quiet_host_options());
  ASSERT_TRUE(host.start().ok);
  raw::Domain player_side(rc, "local", "test-player");
  raw::Domain listener(rc, "local", "test-listener");
  raw::Qos be;
  auto cmds = listener.reader("robot/cmd_twist", "pbd::msg::TwistCommand", true, be, 5000);
  ClockPublisher clock(player_side.participant(), "player");
  ASSERT_TRUE(pbd::test::eventually([&] { return clock.followers() == 1; }, 20s));
  ReplayOptions ro;
  ro.player.topics = kInputs;
  for (auto it = ro.player.topics.begin(); it != ro.player.topics.end();) {   // those present
    it = counts.count(*it) ? it + 1 : ro.player.topics.erase(it);
  }
  ro.player.publish_commands = true;   // executor/control starts the executor: asked for explicitly
  ro.player.clock_period_s = 0.002;
  ro.wait_readers_s = 20;
  const auto t_replay = std::chrono::steady_clock::now();
  Replay replay(player_side, &clock, bag, ro);
  replay.start();
  std::vector<Cmd> replayed;
  raw::Sample s;
  auto drain = [&] {
    while (cmds->take(s)) {
      pbd::msg::TwistCommand t;
      if (s.kind == raw::Sample::Kind::Data && decode<pbd::msg::TwistCommand, pbd::msg::TwistCommandPubSubType>(s, t))
        replayed.push_back(cmd_of(t));
    }
  };
  while (!replay.wait_finished(2ms)) drain();
  std::this_thread::sleep_for(300ms);
  drain();
  EXPECT_EQ(replay.error(), "");
  host.shutdown();
  // paired by the state they answer (the k-th command for a state stamp with the k-th: two states can share one)
  std::map<std::pair<int64_t, int>, Cmd> by_state;
  {
    std::map<int64_t, int> n;
    for (const Cmd& r : replayed) by_state[{r.state_stamp, n[r.state_stamp]++}] = r;
  }
  std::map<int64_t, int> nrec;
  size_t same = 0, compared = 0, missing = 0;
  double worst = 0;
  for (const Cmd& r : recorded) {
    auto it = by_state.find({r.state_stamp, nrec[r.state_stamp]++});
    if (it == by_state.end()) {
      if (std::getenv("PBD_TEST_VERBOSE"))
        std::printf("recorded command %llu of %zu (state %lld) has no replayed command\n",
                    static_cast<unsigned long long>(r.seq), recorded.size(), static_cast<long long>(r.state_stamp));
      ++missing;
      continue;
    }
    ++compared;
    double d = 0;
    for (int j = 0; j < 6; ++j) d = std::max(d, std::abs(it->second.twist[j] - r.twist[j]));
    same += d == 0 ? 1 : 0;
    worst = std::max(worst, d);
  }
  const double a_dt = std::get<double>(ex->params.at("max_linear_acceleration")) * 0.008;
  std::printf("DDS replay in %.1f s: %zu commands, %zu of %zu recorded compared (%zu without a replayed one for the same state), %zu "
              "identical, worst difference %.6f m/s (one period's acceleration a*dt = %.6f m/s)\n",
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t_replay).count(), replayed.size(),
              compared, recorded.size(), missing, same, worst, a_dt);
  EXPECT_GE(compared, recorded.size() * 95 / 100) << "the replayed executor answered the recorded states";
  EXPECT_LE(worst, 2 * a_dt + 1e-9) << "through DDS within two control periods' acceleration";
  EXPECT_EQ(clock.timeouts(), 0u);
  fs::remove_all(out);
}

}  // namespace
}  // namespace pbd::bag
