// pbd::ursim_component — the `ursim` component: the simulated UR controller in a composition process.
#include "pbd/ursim/ursim_component.hpp"

#include <pbd/ur10/socket.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace pbd::ursim {

namespace {
constexpr double kPi = 3.14159265358979323846;

void set_pose(pbd::msg::Pose& p, const Vec6& v) {
  p.position().x(v[0]);
  p.position().y(v[1]);
  p.position().z(v[2]);
  p.rotation().x(v[3]);
  p.rotation().y(v[4]);
  p.rotation().z(v[5]);
}
}  // namespace

void UrSim::declare(pbd::Declare<UrSim>& d) {
  d.type("ursim", "Simulated UR10/UR10e controller (RTDE, URScript, dashboard on the controller's ports) with a "
                  "simulated hand, ground truth and, optionally, the composition's clock")
      .param("robot_id", &Params::robot_id, "name of the simulated robot: key of sim/ground_truth, robot_id of sim/hand")
      .choice("model", &Params::model, {"ur10", "ur10e"}, "ur10: CB3, URControl 3.x, 125 Hz; ur10e: e-Series, 5.x, 500 Hz")
      .param("address", &Params::address, "listening IPv4 address of the controller ports")
      .param("port_base", &Params::port_base, "1", 0.0, 35000.0, "added to 29999 and 30001-30004 (several simulators)")
      .param("speed", &Params::speed, "1", 0.01, 100.0, "real-time factor while no client streams commands")
      .param("wait_for_commands", &Params::wait_for_commands,
             "lockstep: while a client streams commands, each step waits for the answer to the last state")
      .param("command_timeout_s", &Params::command_timeout_s, "s", 0.001, 10.0,
             "wall time a step waits for a streaming client's next command")
      .choice("clock", &Params::clock, {"none", "publish", "lockstep"},
              "publish the simulated time for `clock: topic` processes (lockstep: wait for their acknowledgements)")
      .param("clock_topic", &Params::clock_topic, "topic of the published time (its acknowledgements: <topic>_ack)")
      .param("clock_timeout_s", &Params::clock_timeout_s, "s", 0.001, 60.0,
             "lockstep: wall time a tick waits for every follower's acknowledgement")
      .param("start_running", &Params::start_running, "start powered with brakes released (false: power off)")
      .param("initial_q", &Params::initial_q, "rad", -2 * kPi, 2 * kPi, "initial joint positions, base joint first")
      .param("joint_noise_stddev", &Params::joint_noise_stddev, "rad", 0.0, 0.01,
             "Gaussian noise on the reported joint positions (ground truth stays exact)")
      .param("seed", &Params::seed, "1", 0.0, 9.0e15, "seed of the joint noise and of URScript random()")
      .param("protective_stop_unlock_delay_s", &Params::protective_stop_unlock_delay_s, "s", 0.0, 60.0,
             "a protective stop can be unlocked only this long after it happened")
      .param("ground_truth_every", &Params::ground_truth_every, "1", 0.0, 1.0e6,
             "publish sim/ground_truth every n-th control step (0: never)")
      .param("measure_reply_latency", &Params::measure_reply_latency,
             "measure state -> command latency at the controller's sockets (logged at shutdown; benchmarks)")
      .read("hand", &UrSim::hand_in_, "sim/hand", pbd::QosSpec::state_stream(),
            "a simulated person's hand on the tool (pull twist) and the teach button")
      .when_inactive()
      .read("perturbation", &UrSim::perturbation_in_, "perturbation/events", pbd::QosSpec::event(),
            "PUSH perturbations for this robot displace the tool (displacement at once, velocity for duration_s)")
      .when_inactive()
      .read("holds", &UrSim::holds_in_, "perturbation/holds", pbd::QosSpec::event(),
            "a perturbation relay withheld a sample of this robot: the lockstep wait of that step ends (no answer comes)")
      .when_inactive()
      .write("ground_truth", &UrSim::truth_out_, "sim/ground_truth", pbd::QosSpec::state_stream(),
             "exact joint state, command and stops after every control step")
      .when_inactive();
}

void UrSim::on_configure() {
  const Params& p = params();
  if (p.initial_q.size() != 6) {
    throw std::invalid_argument("initial_q has " + std::to_string(p.initial_q.size()) + " values, a UR arm has 6 joints");
  }
  if (p.clock != "none" && clock().kind() == pbd::ClockKind::Topic) {
    throw std::invalid_argument("clock = " + p.clock + ": the simulator is the clock, its process must run `clock: system`");
  }
  SimOptions o;
  o.start_running = p.start_running;
  std::copy(p.initial_q.begin(), p.initial_q.end(), o.initial_q.begin());
  o.joint_noise_stddev = p.joint_noise_stddev;
  o.seed = static_cast<uint64_t>(p.seed);
  o.protective_stop_unlock_delay = p.protective_stop_unlock_delay_s;
  ctl_ = std::make_unique<SimController>(p.model == "ur10e" ? Model::UR10e : Model::UR10, o);
  ServerConfig sc;
  sc.address = p.address;
  sc.port_base = static_cast<int>(p.port_base);
  server_ = std::make_unique<Server>(*ctl_, sc);   // throws naming the address and port it cannot bind
  ports_ = server_->ports();
  epoch_ns_ = (pbd::SystemClock().now_ns() / 1000000000) * 1000000000;
  if (p.clock != "none") clock_ = ctx().make_clock_publisher(p.clock_topic, "ursim/" + p.robot_id);
  if (p.measure_reply_latency) {
    std::lock_guard<std::mutex> l(latency_mu_);
    latency_ = std::make_unique<ReplyLatency>(ctl_->period(), 200000);   // 400 s at 500 Hz, 3.2 MB
  }

  truth_.schema_version(pbd::msg::SimGroundTruth_SCHEMA_VERSION);
  truth_.robot_id(p.robot_id);
  truth_.command().reserve(16);
  truth_.protective_stop_reason().reserve(96);

  hand_in_.on_sample([this](const pbd::msg::SimHand& h, const pbd::SampleInfo&) {
    if (!h.robot_id().empty() && h.robot_id() != params().robot_id) return;
    std::lock_guard<std::mutex> l(mu_);
    hand_.holding = h.holding();
    hand_.pull = {h.pull().linear().x(), h.pull().linear().y(), h.pull().linear().z(),
                  h.pull().angular().x(), h.pull().angular().y(), h.pull().angular().z()};
    for (double& v : hand_.pull) {
      if (!std::isfinite(v)) v = 0;   // a broken writer never throws the simulated arm around
    }
    teach_button_ = h.teach_button();
    hand_dirty_ = true;
  });
  holds_in_.on_sample([this](const pbd::msg::RelayHold& h, const pbd::SampleInfo&) {
    if (!h.robot_id().empty() && h.robot_id() != params().robot_id) return;
    relay_holds_.fetch_add(1, std::memory_order_release);
  });
  perturbation_in_.on_sample([this](const pbd::msg::Perturbation& e, const pbd::SampleInfo&) {
    if (e.kind() != pbd::msg::PERTURB_PUSH || (!e.robot_id().empty() && e.robot_id() != params().robot_id)) return;
    const Vec3 d{e.displacement().x(), e.displacement().y(), e.displacement().z()};
    const Vec3 v{e.velocity().x(), e.velocity().y(), e.velocity().z()};
    if (!std::isfinite(d[0]) || !std::isfinite(d[1]) || !std::isfinite(d[2]) || !std::isfinite(v[0]) ||
        !std::isfinite(v[1]) || !std::isfinite(v[2]) || !std::isfinite(e.duration_s()) || e.duration_s() < 0 ||
        e.duration_s() > 60) {
      log().warn("perturbation " + std::to_string(e.id()) + " refused: non-finite displacement or velocity, or a duration_s outside [0, 60] s");
      return;
    }
    std::lock_guard<std::mutex> l(mu_);
    if (pushes_.size() < 64 && (d[0] != 0 || d[1] != 0 || d[2] != 0)) pushes_.push_back(d);
    if ((v[0] != 0 || v[1] != 0 || v[2] != 0) && e.duration_s() > 0) {   // a force: the velocity for duration_s
      force_velocity_ = v;
      force_steps_ = static_cast<int64_t>(std::llround(e.duration_s() / ctl_->period()));
    }
  });
  start();
  log().info(std::string(p.model == "ur10e" ? "UR10e (e-Series, 500 Hz)" : "UR10 (CB3, 125 Hz)") + " simulated on " +
             p.address + ": dashboard " + std::to_string(ports_.dashboard) + ", URScript " +
             std::to_string(ports_.primary) + "-" + std::to_string(ports_.realtime) + ", RTDE " +
             std::to_string(ports_.rtde) + (p.wait_for_commands ? "; lockstep with streaming clients" : "") +
             (p.clock != "none" ? "; " + p.clock + " clock on " + p.clock_topic : ""));
}

void UrSim::start() {
  stop_.store(false);
  thread_ = std::thread([this] { run(); });
}

void UrSim::stop() {
  stop_.store(true);
  if (server_) server_->request_stop();
  if (thread_.joinable()) thread_.join();
  clock_.reset();
  server_.reset();
  ctl_.reset();
  clients_.store(0);
}

void UrSim::on_cleanup() { stop(); }

std::optional<ReplyLatency::Summary> UrSim::reply_latency() const {
  std::lock_guard<std::mutex> l(latency_mu_);
  if (!latency_) return std::nullopt;
  return latency_->summary();
}

void UrSim::on_shutdown() {
  const uint64_t n = steps_.load();
  stop();
  if (const auto r = reply_latency()) {
    char b[512];
    std::snprintf(b, sizeof b,
                  "state -> command at the controller's sockets: %llu cycles answered before the next state, p50 %.0f us, "
                  "p99 %.0f us, max %.0f us; %llu missed (no command before the next state), %llu excluded (right "
                  "after a miss), %llu idle; baseline, the simulator's step jitter: p50 %.0f us, p99 %.0f us, max %.0f us",
                  static_cast<unsigned long long>(r->answered), r->p50_us, r->p99_us, r->max_us,
                  static_cast<unsigned long long>(r->missed), static_cast<unsigned long long>(r->excluded),
                  static_cast<unsigned long long>(r->idle), r->jitter_p50_us, r->jitter_p99_us, r->jitter_max_us);
    log().info(b);
  }
  log().info("simulated " + std::to_string(n) + " control steps" +
             (params().clock == "none" ? std::string()
                                       : " (clock: " + std::to_string(clock_ticks_.load()) + " ticks, " +
                                             std::to_string(clock_timeouts_.load()) + " lockstep waits timed out)") +
             (params().wait_for_commands
                  ? "; " + std::to_string(lockstep_waits_.load()) + " waits for a command: " +
                        std::to_string(command_timeouts_.load()) + " timed out, " + std::to_string(withheld_waits_.load()) +
                        " ended by a relay's hold"
                  : std::string()));
}

int64_t UrSim::stamp_of(double t) const { return epoch_ns_ + static_cast<int64_t>(std::llround(t * 1e9)); }

void UrSim::run() {
  const Params& p = params();
  const double period = ctl_->period();
  const double wall_dt = period / p.speed;
  const bool lockstep_clock = p.clock == "lockstep";
  const auto clock_timeout = std::chrono::milliseconds(static_cast<int64_t>(std::ceil(p.clock_timeout_s * 1000)));
  double next = pbd::ur10::net::monotonic_now();
  uint64_t seen = server_->command_sequence();
  bool streaming = false;
  int most_followers = 0;
  while (!stop_.load(std::memory_order_relaxed)) {
    {
      std::lock_guard<std::mutex> l(mu_);
      if (hand_dirty_) {
        ctl_->set_hand(hand_);
        ctl_->set_teach_button(teach_button_);
        holding_ = hand_.holding;
        hand_dirty_ = false;
        hand_samples_.fetch_add(1, std::memory_order_relaxed);
      }
      for (const Vec3& d : pushes_) {
        ctl_->push(d);
        pushes_applied_.fetch_add(1, std::memory_order_relaxed);
      }
      pushes_.clear();
      if (force_steps_ > 0) {   // a force push: velocity · period each step for its duration
        --force_steps_;
        const double dt = ctl_->period();
        ctl_->push({force_velocity_[0] * dt, force_velocity_[1] * dt, force_velocity_[2] * dt});
        if (force_steps_ == 0) pushes_applied_.fetch_add(1, std::memory_order_relaxed);
      }
    }
    // Read before the state leaves: a note for this state can never be missed (a late note for the state
    // before, after its answer, counts here instead).
    const uint64_t holds_at_emission = relay_holds_.load(std::memory_order_acquire);
    server_->step_once();
    const bool measuring = latency_ != nullptr;
    bool answered = false;   // measuring: the first command after this step's state has been read
    if (measuring) {
      std::lock_guard<std::mutex> l(latency_mu_);
      latency_->emitted(pbd::ur10::net::monotonic_now());
    }
    auto note_command = [&] {
      if (!measuring || answered) return;
      answered = true;
      std::lock_guard<std::mutex> l(latency_mu_);
      latency_->command(pbd::ur10::net::monotonic_now());
    };
    steps_.fetch_add(1, std::memory_order_relaxed);
    after_step();
    if (clock_) {
      const int64_t t = stamp_of(ctl_->state().timestamp);
      clock_->publish(t, lockstep_clock, clock_timeout);
      clock_ticks_.store(clock_->ticks(), std::memory_order_relaxed);
      clock_timeouts_.store(clock_->timeouts(), std::memory_order_relaxed);
      const int followers = clock_->followers();
      if (followers > most_followers) {   // logged when it grows: which processes run on this clock
        most_followers = followers;
        log().info("clock: " + std::to_string(followers) + " follower process(es)" + (lockstep_clock ? " in lockstep" : ""));
      }
    }
    if (p.wait_for_commands) {
      if (server_->command_sequence() != seen) streaming = true;   // a client commanded during the last step
      if (streaming) {
        lockstep_waits_.fetch_add(1, std::memory_order_relaxed);
        const Answer a = wait_for_answer(p.command_timeout_s, holds_at_emission);
        if (a == Answer::Command) {
          note_command();
        } else if (a == Answer::Withheld) {
          withheld_waits_.fetch_add(1, std::memory_order_relaxed);   // still streaming: the next state is waited for
        } else {
          if (stop_.load()) break;
          streaming = false;   // it stopped streaming: run on by the wall clock until it commands again
          command_timeouts_.fetch_add(1, std::memory_order_relaxed);
          log().debug("no command within " + std::to_string(p.command_timeout_s) + " s after the state of t = " +
                      std::to_string(ctl_->state().timestamp) + " s: running free until the next command");
        }
      }
      seen = server_->command_sequence();
      streaming_.store(streaming, std::memory_order_relaxed);
      if (streaming) {
        next = pbd::ur10::net::monotonic_now();
        continue;   // lockstep: the next step as soon as the client answered
      }
    }
    next += wall_dt;
    double now = pbd::ur10::net::monotonic_now();
    if (now > next + 0.25) next = now;   // far behind (a loaded machine, a debugger): restart the schedule
    while (now < next && !stop_.load(std::memory_order_relaxed)) {
      if (measuring && !answered) {
        if (server_->wait_for_command(next - now)) note_command();   // serves I/O like poll_io meanwhile
      } else {
        server_->poll_io(next - now);
      }
      now = pbd::ur10::net::monotonic_now();
    }
  }
}

UrSim::Answer UrSim::wait_for_answer(double timeout_s, uint64_t holds_at_emission) {
  // The relay's note arrives on a DDS thread, the command on the socket this thread polls: poll in short slices
  // and look at the notes between them (a slice ends at once when a command arrives).
  constexpr double kSlice = 0.0005;
  const double deadline = pbd::ur10::net::monotonic_now() + timeout_s;
  while (true) {
    if (relay_holds_.load(std::memory_order_acquire) != holds_at_emission) return Answer::Withheld;
    const double left = deadline - pbd::ur10::net::monotonic_now();
    if (left <= 0 || stop_.load(std::memory_order_relaxed)) return Answer::Timeout;
    if (server_->wait_for_command(std::min(left, kSlice))) return Answer::Command;
  }
}

void UrSim::after_step() {
  const State& s = ctl_->state();
  time_us_.store(static_cast<uint64_t>(std::llround(s.timestamp * 1e6)), std::memory_order_relaxed);
  clients_.store(server_->client_count(), std::memory_order_relaxed);
  const int64_t every = params().ground_truth_every;
  const uint64_t k = steps_.load(std::memory_order_relaxed);
  if (every <= 0 || k % static_cast<uint64_t>(every) != 0) return;
  const GroundTruth g = ctl_->ground_truth();
  truth_.seq(truth_.seq() + 1);
  truth_.stamp_ns(stamp_of(s.timestamp));
  truth_.controller_time_s(s.timestamp);
  truth_.step(k);
  for (size_t j = 0; j < 6; ++j) {
    truth_.q()[j] = g.q[j];
    truth_.qd()[j] = g.qd[j];
    truth_.commanded()[j] = g.commanded[j];
    truth_.setpoint()[j] = g.setpoint[j];
  }
  set_pose(truth_.tcp_pose(), g.tcp_pose);
  if (truth_.command() != g.command) truth_.command(g.command);
  truth_.protective_stop(g.protective_stop);
  if (truth_.protective_stop_reason() != g.protective_stop_reason) truth_.protective_stop_reason(g.protective_stop_reason);
  truth_.freedrive(s.freedrive);
  truth_.hand_holding(holding_);
  truth_.commands_received(g.commands_received);
  truth_.stops(g.stops);
  if (truth_out_.write(truth_) == pbd::WriteResult::Ok) truths_.fetch_add(1, std::memory_order_relaxed);
}

UrSimStats UrSim::stats() const {
  UrSimStats s;
  s.steps = steps_.load();
  s.time_s = static_cast<double>(time_us_.load()) * 1e-6;
  s.lockstep_waits = lockstep_waits_.load();
  s.command_timeouts = command_timeouts_.load();
  s.withheld_waits = withheld_waits_.load();
  s.relay_holds = relay_holds_.load();
  s.clock_ticks = clock_ticks_.load();
  s.clock_timeouts = clock_timeouts_.load();
  s.hand_samples = hand_samples_.load();
  s.pushes = pushes_applied_.load();
  s.truths = truths_.load();
  s.clients = clients_.load();
  s.streaming = streaming_.load();
  return s;
}

Ports UrSim::ports() const { return ports_; }

}  // namespace pbd::ursim

PBD_REGISTER_COMPONENT(pbd::ursim::UrSim)
