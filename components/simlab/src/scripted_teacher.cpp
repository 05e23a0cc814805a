// The `scripted_teacher` component (simulation only): a simulated person who teaches the simulated UR10 by hand.
// It switches the arm to freedrive (robot/control FREEDRIVE_ON), holds the tool through sim/hand and pulls it along a
// shape (a curved path from a start to the goal) N times, from varied start points, with human-like variation of
// speed and a small wobble (all seeded); each take is framed by recorder/control START / STOP. Between takes it
// guides the arm back to the next start (not recorded). After the last take it lets go, ends freedrive, waits until
// demos/processed holds its N demonstrations and sends one trainer/request. A take the recorder refused (a gap in
// the state stream, too short, ...) or a demonstration the preprocessor refused leaves fewer than N: after
// `processed_wait_s` it teaches another take, up to `max_takes` in all, then trains on what was accepted (at least
// `min_demos`), as a person would who is told a take did not count. A training run the trainer reports FAILED (no
// stable model, or one whose reproductions do not reach the target) is requested again with the next seed, up to
// `train_attempts` in all.
//
// The hand is a closed loop on robot/state: pull = v_desired + gain · (p_desired − p), orientation held at the pose
// of the first state (ω = orientation_gain · rotvec(R_hold R_tcpᵀ)); everything runs on the process clock (the
// simulator's, in lockstep, in the simulated lab).
#include <pbd/component.hpp>
#include <pbd/msg/Demonstration.h>
#include <pbd/msg/Robot.h>
#include <pbd/msg/Simulation.h>
#include <pbd/msg/Training.h>
#include <pbd/topic_traits.hpp>
#include <pbd/ur/kinematics.hpp>

#include <array>
#include <chrono>
#include <cmath>
#include <random>

namespace pbd::simlab {

namespace {
constexpr double kPi = 3.14159265358979323846;
using V3 = std::array<double, 3>;
double min_jerk(double s) {
  s = std::min(1.0, std::max(0.0, s));
  return s * s * s * (10 - 15 * s + 6 * s * s);
}
double min_jerk_rate(double s) {   // d min_jerk / ds
  if (s <= 0 || s >= 1) return 0;
  return 30 * s * s * (1 - s) * (1 - s);
}
}  // namespace

struct ScriptedTeacherParams {
  std::string robot_id = "ur10";
  std::string dataset = "arc";
  int64_t demos = 5;
  std::vector<double> goal_offset{0.20, 0.12, -0.10};    // goal = first start + this [m]
  std::vector<double> via_offset{0.0, -0.08, 0.10};      // bulge of the path at its middle [m]
  double start_spread = 0.03;
  double duration_s = 2.5;
  double speed_variation = 0.2;
  double wobble = 0.002;
  double gain = 10.0;
  double orientation_gain = 2.0;
  double max_pull_speed = 0.5;
  double return_duration_s = 1.5;
  double settle_s = 0.4;
  double rate_hz = 125.0;
  int64_t seed = 7;
  bool train = true;
  double processed_wait_s = 3.0;
  int64_t max_takes = 0;     // 0: 2 N
  int64_t train_attempts = 3;
  int64_t min_demos = 2;
  std::string model_name;
};

class ScriptedTeacher : public pbd::ComponentWith<ScriptedTeacherParams> {
public:
  static void declare(pbd::Declare<ScriptedTeacher>& d) {
    d.type("scripted_teacher", "Simulation only: a scripted person who guides the simulated arm in freedrive "
                               "(sim/hand) through N demonstrations of a shape, framed by recorder/control, then "
                               "requests training")
        .param("robot_id", &Params::robot_id, "simulated robot taught")
        .param("dataset", &Params::dataset, "dataset recorded")
        .param("demos", &Params::demos, "1", 1.0, 100.0, "number of demonstrations N")
        .param("goal_offset", &Params::goal_offset, "m", -2.0, 2.0, "goal relative to the first start (x, y, z), base frame")
        .param("via_offset", &Params::via_offset, "m", -2.0, 2.0, "bulge of the path at its middle (x, y, z)")
        .param("start_spread", &Params::start_spread, "m", 0.0, 0.5, "starts are spread uniformly within this of the first")
        .param("duration_s", &Params::duration_s, "s", 0.2, 60.0, "nominal duration of one demonstration")
        .param("speed_variation", &Params::speed_variation, "1", 0.0, 0.9, "relative spread of the duration and of the speed profile")
        .param("wobble", &Params::wobble, "m", 0.0, 0.05, "amplitude of the hand's sideways wobble")
        .param("gain", &Params::gain, "1/s", 0.1, 100.0, "hand position tracking gain")
        .param("orientation_gain", &Params::orientation_gain, "1/s", 0.0, 20.0, "hand orientation holding gain")
        .param("max_pull_speed", &Params::max_pull_speed, "m/s", 0.01, 2.0, "fastest pull")
        .param("return_duration_s", &Params::return_duration_s, "s", 0.2, 60.0, "guiding back to the next start")
        .param("settle_s", &Params::settle_s, "s", 0.0, 10.0, "still time before and after each take")
        .param("rate_hz", &Params::rate_hz, "Hz", 10.0, 1000.0, "hand update rate (the robot's state rate)")
        .param("seed", &Params::seed, "1", 0.0, 1e15, "seed of the starts, speed variation and wobble")
        .param("train", &Params::train, "send a trainer/request once demos/processed holds the N demonstrations")
        .param("processed_wait_s", &Params::processed_wait_s, "s", 0.1, 600.0,
               "after the last take: how long to wait for demos/processed to hold N before teaching another take")
        .param("max_takes", &Params::max_takes, "1", 0.0, 1000.0, "most takes in all (0: 2 N); then train on what was accepted")
        .param("min_demos", &Params::min_demos, "1", 1.0, 100.0, "fewest accepted demonstrations trained on after max_takes")
        .param("train_attempts", &Params::train_attempts, "1", 1.0, 100.0,
               "training runs requested in all (the seed + 1 each time) while the trainer reports FAILED")
        .param("model_name", &Params::model_name, "model name of the request (empty: the dataset)")
        .read("state", &ScriptedTeacher::state_in_, "robot/state", pbd::QosSpec::state_stream(), "the arm's state")
        .read("processed", &ScriptedTeacher::processed_in_, "demos/processed", pbd::QosSpec::latched(), "training sets")
        .read("progress", &ScriptedTeacher::progress_in_, "trainer/progress", pbd::QosSpec::event(),
              "the training runs it requested: FAILED ones are requested again")
        .write("hand", &ScriptedTeacher::hand_out_, "sim/hand", pbd::QosSpec::state_stream(), "the simulated hand")
        .write("control", &ScriptedTeacher::control_out_, "robot/control", pbd::QosSpec::event(), "freedrive on / off")
        .write("recorder", &ScriptedTeacher::recorder_out_, "recorder/control", pbd::QosSpec::event(), "take start / stop")
        .write("request", &ScriptedTeacher::request_out_, "trainer/request", pbd::QosSpec::latched(), "the train request");
  }

  void on_configure() override {
    const Params& p = params();
    if (p.goal_offset.size() != 3 || p.via_offset.size() != 3)
      throw std::invalid_argument("goal_offset and via_offset need 3 values (x, y, z) [m]");
    rng_.seed(static_cast<uint64_t>(p.seed));
    state_in_.on_sample([this](const pbd::msg::RobotState& s, const pbd::SampleInfo&) {
      if (s.robot_id() != params().robot_id) return;
      state_ = s;
      have_state_ = true;
    });
    processed_in_.on_sample([this](const pbd::msg::TrainingSet& t, const pbd::SampleInfo&) {
      if (t.dataset() == params().dataset) processed_demos_ = t.demo_indices().size();
    });
    progress_in_.on_sample([this](const pbd::msg::TrainProgress& pr, const pbd::SampleInfo&) {
      if (phase_ != Phase::WaitModel || pr.request_id() != request_id_) return;
      if (pr.phase() == pbd::msg::TRAIN_DONE) {
        log().info("request " + request_id_ + ": model published");
        enter(Phase::Done);
      } else if (pr.phase() == pbd::msg::TRAIN_FAILED || pr.phase() == pbd::msg::TRAIN_CANCELLED) {
        if (attempts_ < params().train_attempts) {
          log().warn("request " + request_id_ + " failed (" + pr.message() + "): training again with the next seed");
          request_training();
        } else {
          log().error("request " + request_id_ + " failed (" + pr.message() + "), the last of " +
                      std::to_string(params().train_attempts) + " attempts (train_attempts): no model");
          enter(Phase::Done);
        }
      }
    });
  }

  void on_activate() override {
    phase_ = Phase::WaitState;
    loop_ = ctx().loop(std::chrono::nanoseconds(static_cast<int64_t>(1e9 / params().rate_hz)), [this] { tick(); });
  }
  void on_deactivate() override {
    ctx().cancel(loop_);
    hand(false, {}, {});
  }

private:
  enum class Phase { WaitState, Freedrive, ToStart, SettleStart, Demo, SettleEnd, Release, WaitProcessed, WaitModel, Done };

  double now() const { return clock().now_s(); }
  V3 tcp() const {
    const auto& p = state_.tcp_pose().position();
    return {p.x(), p.y(), p.z()};
  }
  void enter(Phase ph) {
    phase_ = ph;
    t0_ = now();
  }

  void tick() {
    if (!have_state_) return;
    const Params& p = params();
    const double t = now() - t0_;
    switch (phase_) {
      case Phase::WaitState: {
        first_ = tcp();
        const auto& r = state_.tcp_pose().rotation();
        hold_ = {r.x(), r.y(), r.z()};
        for (int i = 0; i < 3; ++i) goal_[i] = first_[i] + p.goal_offset[i];
        control(pbd::msg::ROBOT_FREEDRIVE_ON);
        enter(Phase::Freedrive);
        log().info("teaching " + std::to_string(p.demos) + " demonstrations of " + p.dataset);
        return;
      }
      case Phase::Freedrive:
        if (state_.freedrive()) {
          begin_demo();
        } else if (t > 1.0) {
          control(pbd::msg::ROBOT_FREEDRIVE_ON);
          t0_ = now();
        }
        return;
      case Phase::ToStart: {
        const double s = t / p.return_duration_s;
        V3 des, vel;
        for (int i = 0; i < 3; ++i) {
          des[i] = from_[i] + (start_[i] - from_[i]) * min_jerk(s);
          vel[i] = (start_[i] - from_[i]) * min_jerk_rate(s) / p.return_duration_s;
        }
        hand(true, des, vel);
        if (s >= 1) enter(Phase::SettleStart);
        return;
      }
      case Phase::SettleStart:
        hand(true, start_, {});
        if (t >= p.settle_s) {
          recorder(pbd::msg::RECORDER_START);
          enter(Phase::Demo);
        }
        return;
      case Phase::Demo: {
        const double tau = t / duration_;
        // human-like speed: a time warp with a seeded bump (faster or slower in the middle), then min-jerk
        const double warp = std::min(1.0, std::max(0.0, tau + speed_bump_ * std::sin(kPi * tau) / kPi));
        const double s = min_jerk(warp);
        V3 des, ahead;
        point(s, des);
        const double ds = 1e-3;
        point(std::min(1.0, s + ds), ahead);
        const double sdot = min_jerk_rate(warp) * (1 + speed_bump_ * std::cos(kPi * tau)) / duration_;
        V3 vel;
        for (int i = 0; i < 3; ++i) vel[i] = (ahead[i] - des[i]) / ds * sdot;
        // wobble: sideways (z and y), fading at both ends
        const double fade = std::sin(kPi * std::min(1.0, tau));
        des[1] += wobble_ * fade * std::sin(2 * kPi * 1.3 * t + phase_y_);
        des[2] += wobble_ * fade * std::sin(2 * kPi * 0.9 * t + phase_z_);
        hand(true, des, vel);
        if (tau >= 1) enter(Phase::SettleEnd);
        return;
      }
      case Phase::SettleEnd:
        hand(true, goal_, {});
        if (t >= p.settle_s) {
          recorder(pbd::msg::RECORDER_STOP);
          ++done_;
          if (done_ < p.demos) {
            begin_demo();
          } else {
            enter(Phase::Release);
          }
        }
        return;
      case Phase::Release:
        hand(false, {}, {});
        if (t >= 0.2) {
          control(pbd::msg::ROBOT_FREEDRIVE_OFF);
          log().info("taught " + std::to_string(done_) + " demonstrations; freedrive off");
          enter(Phase::WaitProcessed);
        }
        return;
      case Phase::WaitProcessed: {
        const int64_t max_takes = p.max_takes > 0 ? p.max_takes : 2 * p.demos;
        const bool enough = processed_demos_ >= static_cast<size_t>(p.demos);
        const bool gave_up = !enough && t > p.processed_wait_s && done_ >= max_takes;
        if (!p.train) {
          enter(Phase::Done);
        } else if (!enough && t > p.processed_wait_s && !gave_up) {
          log().warn(std::to_string(processed_demos_) + " of " + std::to_string(p.demos) + " demonstrations accepted after " +
                     std::to_string(done_) + " takes (a take or a demonstration was refused): teaching another");
          control(pbd::msg::ROBOT_FREEDRIVE_ON);
          enter(Phase::Freedrive);
        } else if (gave_up && processed_demos_ < static_cast<size_t>(p.min_demos)) {
          log().error("only " + std::to_string(processed_demos_) + " demonstrations accepted after " + std::to_string(done_) +
                      " takes (max_takes), fewer than min_demos " + std::to_string(p.min_demos) + ": not training");
          enter(Phase::Done);
        } else if (enough || gave_up) {
          log().info("training set of " + std::to_string(processed_demos_) + " demonstrations");
          request_training();
        }
        return;
      }
      case Phase::WaitModel:   // trainer/progress moves on (request_training again, or Done)
      case Phase::Done:
        return;
    }
  }

  /// One more training run: the first with the trainer's default seed, each further one with seed = attempt number.
  void request_training() {
    const Params& p = params();
    ++attempts_;
    pbd::msg::TrainRequest r;
    r.schema_version(pbd::TopicTraits<pbd::msg::TrainRequest>::schema_version);
    r.request_id(p.dataset + "-" + std::to_string(static_cast<long long>(p.seed)) + "-" + std::to_string(done_) +
                 (attempts_ > 1 ? "-a" + std::to_string(attempts_) : ""));
    r.dataset(p.dataset);
    r.model_name(p.model_name.empty() ? p.dataset : p.model_name);
    if (attempts_ > 1) r.seed(static_cast<uint64_t>(attempts_));
    r.stamp_ns(clock().now_ns());
    request_id_ = r.request_id();
    request_out_.write(r);
    log().info("requested " + request_id_ + (attempts_ > 1 ? " (attempt " + std::to_string(attempts_) + ")" : ""));
    enter(Phase::WaitModel);
  }

  void begin_demo() {
    const Params& p = params();
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    from_ = tcp();
    start_ = first_;
    if (done_ > 0) {
      for (int i = 0; i < 3; ++i) start_[i] += p.start_spread * u(rng_);
    }
    duration_ = p.duration_s * (1 + p.speed_variation * u(rng_));
    speed_bump_ = 0.5 * p.speed_variation * u(rng_);
    wobble_ = p.wobble * (0.5 + 0.5 * std::abs(u(rng_)));
    phase_y_ = kPi * u(rng_);
    phase_z_ = kPi * u(rng_);
    enter(Phase::ToStart);
  }

  // the shape: a quadratic Bezier from the start through the bulged middle to the goal
  void point(double s, V3& out) const {
    const Params& p = params();
    V3 via;
    for (int i = 0; i < 3; ++i) via[i] = 0.5 * (start_[i] + goal_[i]) + 2 * p.via_offset[i];
    for (int i = 0; i < 3; ++i) out[i] = (1 - s) * (1 - s) * start_[i] + 2 * s * (1 - s) * via[i] + s * s * goal_[i];
  }

  void hand(bool holding, const V3& des, const V3& vel) {
    const Params& p = params();
    pbd::msg::SimHand h;
    h.schema_version(pbd::TopicTraits<pbd::msg::SimHand>::schema_version);
    h.robot_id(p.robot_id);
    h.seq(++hand_seq_);
    h.stamp_ns(clock().now_ns());
    h.holding(holding);
    h.source(ctx().name());
    if (holding && have_state_) {
      const V3 x = tcp();
      V3 v;
      double n = 0;
      for (int i = 0; i < 3; ++i) {
        v[i] = vel[i] + p.gain * (des[i] - x[i]);
        n += v[i] * v[i];
      }
      n = std::sqrt(n);
      if (n > p.max_pull_speed)
        for (double& c : v) c *= p.max_pull_speed / n;
      const auto& r = state_.tcp_pose().rotation();
      const pbd::ur::Vec3 e = pbd::ur::matrix_to_rotvec(pbd::ur::multiply(
          pbd::ur::rotvec_to_matrix(hold_), pbd::ur::transpose(pbd::ur::rotvec_to_matrix({r.x(), r.y(), r.z()}))));
      h.pull().linear().x(v[0]);
      h.pull().linear().y(v[1]);
      h.pull().linear().z(v[2]);
      h.pull().angular().x(p.orientation_gain * e[0]);
      h.pull().angular().y(p.orientation_gain * e[1]);
      h.pull().angular().z(p.orientation_gain * e[2]);
    }
    hand_out_.write(h);
  }
  void control(pbd::msg::RobotCommand c) {
    pbd::msg::RobotControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::RobotControl>::schema_version);
    m.robot_id(params().robot_id);
    m.seq(++control_seq_);
    m.stamp_ns(clock().now_ns());
    m.command(c);
    m.source(ctx().name());
    control_out_.write(m);
  }
  void recorder(pbd::msg::RecorderAction a) {
    pbd::msg::RecorderControl m;
    m.schema_version(pbd::TopicTraits<pbd::msg::RecorderControl>::schema_version);
    m.action(a);
    m.dataset(params().dataset);
    m.demo_index(-1);
    m.robot_id(params().robot_id);
    m.stamp_ns(clock().now_ns());
    m.request_id(ctx().name());
    recorder_out_.write(m);
  }

  pbd::Input<pbd::msg::RobotState> state_in_;
  pbd::Input<pbd::msg::TrainingSet> processed_in_;
  pbd::Input<pbd::msg::TrainProgress> progress_in_;
  pbd::Output<pbd::msg::SimHand> hand_out_;
  pbd::Output<pbd::msg::RobotControl> control_out_;
  pbd::Output<pbd::msg::RecorderControl> recorder_out_;
  pbd::Output<pbd::msg::TrainRequest> request_out_;
  pbd::msg::RobotState state_;
  bool have_state_ = false;
  size_t processed_demos_ = 0;
  Phase phase_ = Phase::WaitState;
  double t0_ = 0, duration_ = 1, speed_bump_ = 0, wobble_ = 0, phase_y_ = 0, phase_z_ = 0;
  V3 first_{}, goal_{}, start_{}, from_{};
  pbd::ur::Vec3 hold_{};
  int64_t done_ = 0;
  int64_t attempts_ = 0;
  std::string request_id_;
  uint64_t hand_seq_ = 0, control_seq_ = 0;
  std::mt19937_64 rng_;
  pbd::TimerId loop_ = 0;
};

}  // namespace pbd::simlab

PBD_REGISTER_COMPONENT(pbd::simlab::ScriptedTeacher)
