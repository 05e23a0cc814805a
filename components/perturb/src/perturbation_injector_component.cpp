// The `perturbation_injector` component: applies a perturbation schedule (pbd::perturb::Schedule) to the executions
// of a DS policy executor and reports how the executor recovered.
//   spatial:  push / force → perturbation/events (the simulator displaces the tool); target_jump → task/target
//   temporal: delay / jitter / drop / stall of a relayed topic: raw relay `relay_in[i]` → `relay_out[i]` (the
//             composition remaps the readers to perturb, e.g. the executor's robot/state, to relay_out)
// Every injected entry is published on perturbation/events. An entry expecting stop_until_started gets the operator's
// restart (executor/control EXECUTOR_START) restart_after_s after the executor stopped. The figures of every
// execution (pbd::perturb::ExecutionResult) go to the log and to <report_dir>/recovery.md and recovery.csv.
// All timing is on the process clock (the simulator's, in lockstep); the relay has a participant of its own
// (pbd::raw::own_domain), so its topics can be of types this process also uses compiled.
#include <pbd/component.hpp>
#include <pbd/msg/Demonstration.h>
#include <pbd/msg/Execution.h>
#include <pbd/msg/Robot.h>
#include <pbd/msg/Sensing.h>
#include <pbd/perturb/injector.hpp>
#include <pbd/perturb/relay.hpp>
#include <pbd/raw.hpp>
#include <pbd/topic_traits.hpp>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <map>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <thread>

namespace pbd::perturb {

struct InjectorParams {
  std::string robot_id = "ur10";
  std::string schedule;                   // file
  std::vector<std::string> relay_in;      // topics read raw
  std::vector<std::string> relay_out;     // topics written raw (same index)
  std::string report_dir;
  double still_tolerance_m = 0.001;
};

namespace {
ExecState to_exec(const pbd::msg::ExecutorStatus& s) {
  switch (s.state()) {
    case pbd::msg::EXECUTOR_IDLE: return ExecState::Idle;
    case pbd::msg::EXECUTOR_CHECKING: return ExecState::Checking;
    case pbd::msg::EXECUTOR_RUNNING: return ExecState::Running;
    case pbd::msg::EXECUTOR_CONVERGED: return ExecState::Converged;
    case pbd::msg::EXECUTOR_HELD_BY_SAFETY: return ExecState::Held;
    case pbd::msg::EXECUTOR_STALE_INPUT: return ExecState::Stale;
    case pbd::msg::EXECUTOR_LATCHED: return ExecState::Latched;
    case pbd::msg::EXECUTOR_ERROR: return ExecState::Error;
  }
  return ExecState::Error;
}
pbd::msg::PerturbationKind to_msg(Kind k) {
  switch (k) {
    case Kind::Push:
    case Kind::Force: return pbd::msg::PERTURB_PUSH;
    case Kind::TargetJump: return pbd::msg::PERTURB_TARGET_JUMP;
    case Kind::Delay: return pbd::msg::PERTURB_DELAY;
    case Kind::Jitter: return pbd::msg::PERTURB_JITTER;
    case Kind::Drop: return pbd::msg::PERTURB_DROP;
    case Kind::Stall: return pbd::msg::PERTURB_STALL;
    case Kind::Person: return pbd::msg::PERTURB_PERSON;
  }
  return pbd::msg::PERTURB_PUSH;
}
}  // namespace

/// One relayed topic: a raw reader matched to its writer, a raw writer on the output topic, the policy.
struct Relay {
  std::string in, out;
  std::mutex mu;
  RelayPolicy policy;
  DelayLine<pbd::raw::Sample> line;
  std::unique_ptr<pbd::raw::Reader> reader;
  std::unique_ptr<pbd::raw::Writer> writer;
  std::thread thread;
  std::string write_error;
  uint64_t write_errors = 0;
  pbd::msg::RelayHold note;   // the last perturbation/holds note (its `withheld` counts on)
  void write(const pbd::raw::Sample& s) {
    std::string err;
    if (!writer->write(s, &err)) {
      ++write_errors;
      write_error = err;
    }
  }
};

class PerturbationInjector : public pbd::ComponentWith<InjectorParams> {
public:
  static void declare(pbd::Declare<PerturbationInjector>& d) {
    d.type("perturbation_injector", "Applies a perturbation schedule (pushes, target jumps; delay, jitter, drop, stall "
                                    "of relayed topics) to each execution and reports the recovery")
        .param("robot_id", &Params::robot_id, "robot perturbed (key of robot/state, task/target, perturbation/events)")
        .param("schedule", &Params::schedule, "the schedule file (YAML, see components/perturb/README.md)")
        .param("relay_in", &Params::relay_in, "topics relayed, read raw (e.g. robot/state)")
        .param("relay_out", &Params::relay_out, "the relay's output topic of each relay_in (e.g. perturb/robot/state)")
        .param("report_dir", &Params::report_dir, "recovery.md and recovery.csv go here (empty: log only)")
        .param("still_tolerance_m", &Params::still_tolerance_m, "m", 0.0, 0.1,
               "stop_until_started: largest TCP motion while stopped")
        .read("status", &PerturbationInjector::status_in_, "executor/status", pbd::QosSpec::event(), "the executor's state")
        .read("state", &PerturbationInjector::state_in_, "robot/state", pbd::QosSpec::state_stream(),
              "the TCP (progress toward the target, the path), as the robot sends it")
        .read("demos", &PerturbationInjector::demos_in_, "demos/raw", pbd::QosSpec::latched(),
              "the demonstrations (deviation of the path)")
        .read("safety", &PerturbationInjector::safety_in_, "safety/status", pbd::QosSpec::state_stream(),
              "a safety monitor's separation, if there is one (person scenarios: minimum separation, speed when closest)")
        .write("events", &PerturbationInjector::events_out_, "perturbation/events", pbd::QosSpec::event(),
               "every injected perturbation (the simulator applies the pushes)")
        .write("target", &PerturbationInjector::target_out_, "task/target", pbd::QosSpec::latched(),
               "target jumps (and the original target after the execution)")
        .write("control", &PerturbationInjector::control_out_, "executor/control", pbd::QosSpec::event(),
               "the operator's restart after an expected stop")
        .write("holds", &PerturbationInjector::holds_out_, "perturbation/holds", pbd::QosSpec::event(),
               "every sample a relay withheld (held or dropped): a lockstep simulator does not wait for its answer");
  }

  void on_configure() override {
    const Params& p = params();
    if (p.schedule.empty()) throw std::invalid_argument("schedule: a schedule file is required");
    Schedule sched = load_schedule(p.schedule);   // throws naming file, line and key
    if (p.relay_in.size() != p.relay_out.size())
      throw std::invalid_argument("relay_in has " + std::to_string(p.relay_in.size()) + " topics, relay_out " +
                                  std::to_string(p.relay_out.size()) + ": one output per relayed topic");
    for (const std::string& t : sched.topics()) {
      if (std::find(p.relay_in.begin(), p.relay_in.end(), t) == p.relay_in.end())
        throw std::invalid_argument(sched.file + ": the schedule perturbs topic '" + t + "', which is not in relay_in");
    }
    InjectorOptions o;
    o.still_tolerance_m = p.still_tolerance_m;
    core_ = std::make_unique<Injector>(std::move(sched), o);

    status_in_.on_sample([this](const pbd::msg::ExecutorStatus& s, const pbd::SampleInfo&) {
      if (s.robot_id() != params().robot_id) return;
      std::lock_guard<std::mutex> l(mu_);
      core_->on_status(clock().now_ns(), to_exec(s), s.target());
      if (s.target().size() >= 3) target_ = s.target();
    });
    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
      if (s.robot_id() != params().robot_id) return;
      const auto& x = s.tcp_pose().position();
      std::lock_guard<std::mutex> l(mu_);
      core_->on_tcp(clock().now_ns(), {x.x(), x.y(), x.z()});
    });
    safety_in_.on_sample([this](const pbd::msg::SafetyStatus& s, const pbd::SampleInfo&) {
      if (!s.robot_id().empty() && s.robot_id() != params().robot_id) return;
      std::lock_guard<std::mutex> l(mu_);
      core_->on_separation(clock().now_ns(), s.min_distance());
    });
    demos_in_.on_sample([this](const pbd::msg::Demonstration& m, const pbd::SampleInfo&) {
      if (m.dim() != 3) return;
      std::lock_guard<std::mutex> l(mu_);
      auto& pts = demos_[m.index()];
      pts.clear();
      for (size_t i = 0; i + 2 < m.positions().size(); i += 3)
        pts.push_back({m.positions()[i], m.positions()[i + 1], m.positions()[i + 2]});
      std::vector<Vec3> all;
      for (const auto& kv : demos_) all.insert(all.end(), kv.second.begin(), kv.second.end());
      core_->set_demonstrations(std::move(all));
    });

    for (size_t i = 0; i < p.relay_in.size(); ++i) {
      auto r = std::make_unique<Relay>();
      r->in = p.relay_in[i];
      r->out = p.relay_out[i];
      relays_.push_back(std::move(r));
    }
    if (!relays_.empty()) {
      domain_ = pbd::raw::own_domain(ctx(), "pbd-perturb-relay/" + ctx().name());
      writer_cb_ = domain_->on_topic_writers([this](const pbd::raw::Endpoint& w, bool alive) {
        if (!alive) return;
        for (auto& r : relays_) {
          if (r->in != w.topic) continue;
          std::lock_guard<std::mutex> l(r->mu);
          if (r->reader) continue;
          r->writer = domain_->writer(r->out, w.type, w.keyed, w.qos);
          r->reader = domain_->reader(w);
          Relay* rp = r.get();
          rp->thread = std::thread([this, rp] { pump(*rp); });
          log().info("relaying " + r->in + " (" + w.type + ") -> " + r->out);
        }
      });
    }
  }

  void on_activate() override {
    timer_ = ctx().loop(std::chrono::milliseconds(2), [this] { tick(); });
  }
  void on_deactivate() override {
    ctx().cancel(timer_);
    report();
  }
  void on_cleanup() override { stop_relays(); }
  void on_shutdown() override {
    stop_relays();
    report();
  }

private:
  // The relay's thread: forwards samples at once, or holds / drops them as the policy says.
  void pump(Relay& r) {
    pbd::raw::Sample s;
    while (!stop_.load()) {
      if (!r.reader->wait(std::chrono::milliseconds(20))) continue;
      while (r.reader->take(s)) {
        std::lock_guard<std::mutex> l(r.mu);
        const int64_t now = clock().now_ns();
        r.line.release_due(now, [&](const pbd::raw::Sample& h) { r.write(h); });
        const Decision d = r.policy.arrive(now);
        if (d.action == Decision::Action::Forward) {
          r.write(s);
          continue;
        }
        if (d.action == Decision::Action::Hold) r.line.hold(s, d.release_ns);
        note_withheld(r, d.action == Decision::Action::Drop, now);
      }
    }
  }

  // perturbation/holds: the sample will not reach the relay's readers in this step (written under r.mu, from the
  // relay's thread, before the next sample is taken).
  void note_withheld(Relay& r, bool dropped, int64_t now) {
    r.note.schema_version(pbd::TopicTraits<pbd::msg::RelayHold>::schema_version);
    r.note.robot_id(params().robot_id);
    r.note.relay(ctx().name());
    r.note.topic(r.in);
    r.note.dropped(dropped);
    r.note.withheld(r.note.withheld() + 1);
    r.note.stamp_ns(now);
    holds_out_.write(r.note);
  }

  void stop_relays() {
    stop_.store(true);
    if (domain_ && writer_cb_) domain_->remove_callback(writer_cb_);
    writer_cb_ = 0;
    for (auto& r : relays_) {
      if (r->thread.joinable()) r->thread.join();
      if (r->write_errors > 0)
        log().warn("relay " + r->in + ": " + std::to_string(r->write_errors) + " write(s) refused: " + r->write_error);
      log().info("relay " + r->in + " -> " + r->out + ": " + std::to_string(r->policy.forwarded()) + " forwarded at once, " +
                 std::to_string(r->policy.held()) + " delayed, " + std::to_string(r->policy.dropped()) + " dropped");
      r->reader.reset();
      r->writer.reset();
    }
    relays_.clear();
    domain_.reset();
  }

  Relay* relay_of(const std::string& topic) {
    for (auto& r : relays_)
      if (r->in == topic) return r.get();
    return nullptr;
  }

  void tick() {
    const int64_t now = clock().now_ns();
    for (auto& r : relays_) {   // release what is due on this tick (in lockstep: before the tick is acknowledged)
      std::lock_guard<std::mutex> l(r->mu);
      if (r->writer) r->line.release_due(now, [&](const pbd::raw::Sample& h) { r->write(h); });
    }
    std::vector<Action> actions;
    {
      std::lock_guard<std::mutex> l(mu_);
      actions = core_->tick(now);
    }
    for (const Action& a : actions) apply(a, now);
  }

  void apply(const Action& a, int64_t now) {
    switch (a.type) {
      case Action::Type::Fire: {
        const Event& e = *a.event;
        if (is_temporal(e.kind)) {
          if (Relay* r = relay_of(e.topic)) {
            std::lock_guard<std::mutex> l(r->mu);
            r->policy.activate(e, now);
          }
        }
        if (e.kind == Kind::TargetJump) write_target(a.target);
        pbd::msg::Perturbation m;
        m.schema_version(pbd::TopicTraits<pbd::msg::Perturbation>::schema_version);
        m.robot_id(params().robot_id);
        m.id(++event_id_);
        m.kind(to_msg(e.kind));
        const Vec3& dsp = e.displacement;
        m.displacement().x(dsp[0]);
        m.displacement().y(dsp[1]);
        m.displacement().z(dsp[2]);
        m.velocity().x(e.velocity[0]);
        m.velocity().y(e.velocity[1]);
        m.velocity().z(e.velocity[2]);
        if (e.kind == Kind::TargetJump) m.target_offset({e.offset[0], e.offset[1], e.offset[2]});
        m.topic(e.topic);
        m.delay_s(e.delay_s);
        m.duration_s(e.duration_s);
        m.stamp_ns(now);
        m.description(std::string(to_string(e.kind)) + " '" + e.name + "' (expect " + to_string(e.expect) + ")");
        m.jitter_s(e.jitter_s);
        m.drop_probability(e.probability);
        m.seed(e.seed);
        m.name(e.name);
        m.execution(a.execution);
        m.execution_time_s(a.execution_time_s);
        m.progress(a.progress);
        m.expect(to_string(e.expect));
        events_out_.write(m);
        char b[200];
        std::snprintf(b, sizeof b, "execution %u: %s at t = %.3f s, progress %.2f", a.execution, m.description().c_str(),
                      a.execution_time_s, a.progress);
        log().info(b);
        break;
      }
      case Action::Type::Restart: {
        pbd::msg::ExecutorControl c;
        c.schema_version(pbd::TopicTraits<pbd::msg::ExecutorControl>::schema_version);
        c.robot_id(params().robot_id);
        c.command(pbd::msg::EXECUTOR_START);
        c.seq(++control_seq_);
        c.stamp_ns(now);
        c.request_id(ctx().name() + "/restart");
        control_out_.write(c);
        log().info("execution " + std::to_string(a.execution) + ": the operator starts the executor again");
        break;
      }
      case Action::Type::EndExecution:
        for (auto& r : relays_) {
          std::lock_guard<std::mutex> l(r->mu);
          r->policy.clear();
        }
        break;
      case Action::Type::RestoreTarget:
        write_target(a.target);
        log().info("execution " + std::to_string(a.execution) + " ended: the original target restored");
        break;
    }
  }

  void write_target(const Vec3& x) {
    pbd::msg::Target t;
    t.schema_version(pbd::TopicTraits<pbd::msg::Target>::schema_version);
    t.robot_id(params().robot_id);
    t.frame("base");
    t.units("m");
    t.position({x[0], x[1], x[2]});
    t.stamp_ns(clock().now_ns());
    target_out_.write(t);
  }

  void report() {
    std::vector<ExecutionResult> rs;
    {
      std::lock_guard<std::mutex> l(mu_);
      if (!core_ || reported_) return;
      reported_ = true;
      rs = core_->finish(clock().now_ns());
    }
    const std::string md = results_markdown(rs);
    log().info("recovery (schedule " + core_->schedule().file + "):\n" + md);
    const std::string& dir = params().report_dir;
    if (dir.empty()) return;
    try {
      std::filesystem::create_directories(dir);
      std::ofstream(dir + "/recovery.md") << "# Recovery: schedule " << core_->schedule().file << "\n\n" << md;
      std::ofstream(dir + "/recovery.csv") << results_csv(rs);
    } catch (const std::exception& e) {
      log().warn(std::string("recovery report not written: ") + e.what());
    }
  }

  pbd::Input<pbd::msg::ExecutorStatus> status_in_;
  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::Demonstration> demos_in_;
  pbd::Input<pbd::msg::SafetyStatus> safety_in_;
  pbd::Output<pbd::msg::Perturbation> events_out_;
  pbd::Output<pbd::msg::Target> target_out_;
  pbd::Output<pbd::msg::ExecutorControl> control_out_;
  pbd::Output<pbd::msg::RelayHold> holds_out_;
  std::mutex mu_;
  std::unique_ptr<Injector> core_;
  std::map<int32_t, std::vector<Vec3>> demos_;
  std::vector<double> target_;
  std::shared_ptr<pbd::raw::Domain> domain_;
  int writer_cb_ = 0;
  std::vector<std::unique_ptr<Relay>> relays_;
  std::atomic<bool> stop_{false};
  pbd::TimerId timer_ = 0;
  uint64_t event_id_ = 0, control_seq_ = 0;
  bool reported_ = false;
};

}  // namespace pbd::perturb

PBD_REGISTER_COMPONENT(pbd::perturb::PerturbationInjector)
