// Tests of pbd::executor::DsPolicy in closed loop with a kinematic UR10 (speedl integrated in joint space with the
// damped pseudo-inverse, TCP = FK(q), as the simulator does): explicit start, pre-execution check and its refusals,
// limiting, orientation hold, moving target, speed factor, staleness, latching, joint-space execution, and no
// allocation on the real-time path.
#include "pbd/executor/ds_policy.hpp"

#include "../ur10/protocol/alloc_guard.hpp"

#include <gtest/gtest.h>

#include <random>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <vector>

using namespace pbd::executor;
namespace ur = pbd::ur;
using pbd::ur10::test::AllocGuard;

namespace {

constexpr double kPi = 3.14159265358979323846;
const ur::Vec6 kHome{0.3, -1.9, 1.9, -1.57, -1.57, 0.2};

// ẋ = rate · R(angle) · (target − x) in 3-D (one Gaussian: a linear stable field; a rotation about z bends the path).
pbd::seds::DsModel linear_model(int d, const Eigen::VectorXd& target, double rate, double swirl = 0.0) {
  pbd::seds::DsModel m;
  m.name = "test";
  m.d = d;
  m.priors = Eigen::VectorXd::Ones(1);
  m.mu = Eigen::MatrixXd::Zero(d, 1);
  m.sigma = {Eigen::MatrixXd::Identity(d, d)};
  Eigen::MatrixXd A = -rate * Eigen::MatrixXd::Identity(d, d);
  if (swirl != 0.0) {
    A(0, 1) = -swirl;
    A(1, 0) = swirl;
  }
  m.A = {A};
  m.P = Eigen::MatrixXd::Identity(d, d);
  m.target = target;
  m.scale = 0.2;
  m.units = d == 3 ? "m" : "rad";
  m.frame = d == 3 ? "base" : "joints";
  m.stability_margin = pbd::seds::stability_margin(m);
  return m;
}

Eigen::VectorXd vec(std::initializer_list<double> v) {
  Eigen::VectorXd x(static_cast<Eigen::Index>(v.size()));
  int i = 0;
  for (double e : v) x(i++) = e;
  return x;
}

// A kinematic arm on a lockstep clock.
struct Loop {
  const ur::Arm& arm = ur::arm(ur::Model::UR10);
  ur::Vec6 q = kHome;
  int64_t now_ns = 1'000'000'000;
  double dt = 0.002;
  StepInput in;
  bool feed_state = true;    // false: the state stream stops
  Command last;
  // statistics of the run
  double max_speed = 0, max_accel = 0, max_angular = 0;
  std::array<double, 6> prev_cmd{};
  int published = 0;

  Loop() { refresh(); }
  void refresh() {
    in.now_ns = now_ns;
    if (feed_state) {
      in.state.stamp_ns = now_ns;
      const ur::Vec6 p = ur::forward_pose(arm, q);
      for (int i = 0; i < 6; ++i) in.state.tcp_pose[i] = p[i];
      in.state.q = q;
    }
  }
  std::array<double, 3> tcp() const {
    const ur::Vec6 p = ur::forward_pose(arm, q);
    return {p[0], p[1], p[2]};
  }
  // One period: the policy computes, the arm moves with the command (if published), time advances.
  Command tick(DsPolicy& p) {
    refresh();
    const Command c = p.step(in, dt);
    if (c.publish) {
      ++published;
      if (c.space == Space::Cartesian) {
        const ur::Jacobian J = ur::jacobian(arm, q);
        const ur::Vec6 qd = ur::solve_dls(J, c.twist).qd;
        for (int i = 0; i < 6; ++i) q[i] += qd[i] * dt;
        const double s = std::sqrt(c.twist[0] * c.twist[0] + c.twist[1] * c.twist[1] + c.twist[2] * c.twist[2]);
        double da = 0;
        for (int i = 0; i < 3; ++i) da += std::pow(c.twist[i] - prev_cmd[i], 2);
        max_speed = std::max(max_speed, s);
        max_accel = std::max(max_accel, std::sqrt(da) / dt);
        max_angular = std::max(max_angular, std::sqrt(c.twist[3] * c.twist[3] + c.twist[4] * c.twist[4] +
                                                      c.twist[5] * c.twist[5]));
        prev_cmd = c.twist;
      } else {
        for (int i = 0; i < 6; ++i) q[i] += c.qd[i] * dt;
        prev_cmd = c.qd;
      }
    }
    now_ns += static_cast<int64_t>(dt * 1e9);
    last = c;
    return c;
  }
  // Ticks until the policy reaches `s` (or n periods); returns the periods used, -1 if not reached.
  int run_until(DsPolicy& p, State s, int n) {
    for (int k = 0; k < n; ++k) {
      tick(p);
      if (p.state() == s) return k + 1;
    }
    return -1;
  }
};

Eigen::VectorXd offset_target(const Loop& l, double dx, double dy, double dz) {
  const auto p = l.tcp();
  return vec({p[0] + dx, p[1] + dy, p[2] + dz});
}

double rot_error(const std::array<double, 6>& pose, const std::array<double, 3>& hold) {
  const ur::Mat3 R = ur::rotvec_to_matrix({pose[3], pose[4], pose[5]});
  const ur::Mat3 H = ur::rotvec_to_matrix(hold);
  const ur::Vec3 e = ur::matrix_to_rotvec(ur::multiply(H, ur::transpose(R)));
  return std::sqrt(e[0] * e[0] + e[1] * e[1] + e[2] * e[2]);
}

}  // namespace

TEST(DsPolicy, ConfigAndModelErrorsNameFieldValueAndLimit) {
  auto message = [](ExecutorConfig c) {
    try {
      DsPolicy p(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  ExecutorConfig c;
  c.max_linear_speed = -1;
  EXPECT_EQ(message(c), "executor parameter max_linear_speed = -1: must be > 0");
  c = {};
  c.speed_factor = 3;
  EXPECT_EQ(message(c), "executor parameter speed_factor = 3: must be in (0, max_speed_factor 2]");
  c = {};
  c.workspace_max[2] = -1;
  EXPECT_EQ(message(c), "executor parameter workspace_max[2] = -1: must be > workspace_min 0");
  c = {};
  c.joint_speed_fraction = 1.5;
  EXPECT_EQ(message(c), "executor parameter joint_speed_fraction = 1.5: must be in (0, 1]");
  EXPECT_THROW(parse_space("task"), std::invalid_argument);

  DsPolicy p{ExecutorConfig{}};
  try {
    p.set_model(linear_model(2, vec({0, 0}), 1.0), 1);
    ADD_FAILURE() << "a 2-D model was accepted for cartesian execution";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "model 'test': d = 2: must be 3 for cartesian execution");
  }
  auto mm = linear_model(3, vec({0, 0, 0.5}), 1.0);
  mm.units = "mm";
  EXPECT_THROW(p.set_model(mm, 1), std::invalid_argument);
  auto unstable = linear_model(3, vec({0, 0, 0.5}), -1.0);   // A = +I
  try {
    p.set_model(unstable, 1);
    ADD_FAILURE() << "an unstable model was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("stability_margin"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(p.has_model());
}

TEST(DsPolicy, NothingMovesWithoutAnExplicitStart) {
  Loop l;
  DsPolicy p{ExecutorConfig{}};
  EXPECT_FALSE(p.start());   // no model
  EXPECT_EQ(p.status().reason, Reason::NoModel);
  p.set_model(linear_model(3, offset_target(l, 0.1, 0.1, -0.1), 1.0), l.now_ns);
  const auto q0 = l.q;
  for (int k = 0; k < 500; ++k) {
    const Command c = l.tick(p);
    EXPECT_FALSE(c.publish);
    EXPECT_EQ(c.twist, (std::array<double, 6>{}));
  }
  EXPECT_EQ(l.q, q0);
  EXPECT_EQ(p.state(), State::Idle);
  // a restarted executor (a new instance with the same model) does not move either
  DsPolicy again{ExecutorConfig{}};
  again.set_model(linear_model(3, offset_target(l, 0.1, 0.1, -0.1), 1.0), l.now_ns);
  for (int k = 0; k < 100; ++k) EXPECT_FALSE(l.tick(again).publish);
  EXPECT_EQ(l.published, 0);
}

TEST(DsPolicy, ChecksThenRunsAndConvergesWithLimitsAndHeldOrientation) {
  Loop l;
  ExecutorConfig cfg;
  DsPolicy p(cfg);
  const Eigen::VectorXd target = offset_target(l, 0.15, 0.1, -0.1);
  p.set_model(linear_model(3, target, 1.5, 0.8), l.now_ns);
  const std::array<double, 3> hold{l.in.state.tcp_pose[3], l.in.state.tcp_pose[4], l.in.state.tcp_pose[5]};
  l.refresh();
  const CheckReport predicted = check_rollout(*p.evaluator(), cfg, l.in.state, 1.0);
  ASSERT_TRUE(predicted.ok) << predicted.detail;
  ASSERT_TRUE(p.start());
  EXPECT_EQ(p.state(), State::Checking);
  const int checking = l.run_until(p, State::Running, 100);
  ASSERT_GT(checking, 0) << p.status().detail;
  EXPECT_TRUE(p.last_check().ok);
  EXPECT_EQ(p.last_check().steps, predicted.steps);
  // a 3000-step rollout at 200 steps per period takes several periods, the command is zero meanwhile
  EXPECT_EQ(checking, (predicted.steps + 1 + cfg.check_steps_per_cycle - 1) / cfg.check_steps_per_cycle);
  const int running = l.run_until(p, State::Converged, 20000);
  ASSERT_GT(running, 0) << p.status().detail;
  const auto x = l.tcp();
  double err = 0;
  for (int i = 0; i < 3; ++i) err += std::pow(x[i] - target[i], 2);
  EXPECT_LE(std::sqrt(err), cfg.converged_tolerance);
  EXPECT_LT(rot_error(l.in.state.tcp_pose, hold), 0.01);
  EXPECT_LE(l.max_speed, cfg.max_linear_speed + 1e-12);
  EXPECT_LE(l.max_accel, cfg.max_linear_acceleration * (1 + 1e-9));
  EXPECT_GT(l.max_speed, 0.05);
  // the check predicted the arrival time of the closed loop
  EXPECT_NEAR(running * l.dt, predicted.time_to_converge, 0.1 * predicted.time_to_converge);
  // converged: the command ramps down to zero at the acceleration limit, and stays zero (published)
  Command c = l.tick(p);
  for (int k = 0; k < 50 && c.twist != std::array<double, 6>{}; ++k) c = l.tick(p);
  for (int k = 0; k < 10; ++k) {
    c = l.tick(p);
    EXPECT_TRUE(c.publish);
    EXPECT_EQ(c.twist, (std::array<double, 6>{}));
    EXPECT_EQ(c.state, State::Converged);
  }
  EXPECT_LE(l.max_accel, cfg.max_linear_acceleration * (1 + 1e-9));
}

TEST(DsPolicy, SpeedAndAccelerationAreLimited) {
  Loop l;
  ExecutorConfig cfg;
  cfg.max_linear_speed = 0.1;
  cfg.max_linear_acceleration = 0.3;
  DsPolicy p(cfg);
  p.set_model(linear_model(3, offset_target(l, 0.2, -0.1, 0.1), 10.0), l.now_ns);   // a fast field
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Converged, 20000), 0) << p.status().detail;
  EXPECT_LE(l.max_speed, 0.1 + 1e-12);
  EXPECT_GT(l.max_speed, 0.099);   // the limit was reached, not merely respected
  EXPECT_LE(l.max_accel, 0.3 * (1 + 1e-9));
  EXPECT_GT(l.max_accel, 0.29);
}

TEST(DsPolicy, OrientationIsPulledToTheDemonstratedOne) {
  Loop l;
  ExecutorConfig cfg;
  DsPolicy p(cfg);
  p.set_model(linear_model(3, offset_target(l, 0.05, 0.05, 0.0), 1.0), l.now_ns);
  // the demonstrated orientation: 0.2 rad about z from the current one
  const ur::Mat3 R = ur::rotvec_to_matrix({l.in.state.tcp_pose[3], l.in.state.tcp_pose[4], l.in.state.tcp_pose[5]});
  const ur::Mat3 Rz = ur::rotvec_to_matrix({0, 0, 0.2});
  const ur::Vec3 hold = ur::matrix_to_rotvec(ur::multiply(Rz, R));
  ASSERT_TRUE(p.set_hold_orientation(hold));
  EXPECT_NEAR(rot_error(l.in.state.tcp_pose, hold), 0.2, 1e-9);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Converged, 20000), 0) << p.status().detail;
  for (int k = 0; k < 500; ++k) l.tick(p);
  EXPECT_LT(rot_error(l.in.state.tcp_pose, hold), 0.01);
  EXPECT_LE(l.max_angular, cfg.max_angular_speed + 1e-12);
}

TEST(DsPolicy, TheTargetMovesWhileRunningAndOutsideTheBoxIsRefused) {
  Loop l;
  DsPolicy p{ExecutorConfig{}};
  p.set_model(linear_model(3, offset_target(l, 0.15, 0.0, 0.0), 1.5), l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Running, 100), 0);
  for (int k = 0; k < 400; ++k) l.tick(p);
  const Eigen::VectorXd moved = offset_target(l, -0.05, 0.12, 0.05);
  const double outside[3] = {0, 0, -0.5};
  EXPECT_FALSE(p.set_target(outside, 3));
  EXPECT_FALSE(p.set_target(moved.data(), 2));
  ASSERT_TRUE(p.set_target(moved.data(), 3));
  ASSERT_GT(l.run_until(p, State::Converged, 20000), 0);
  const auto x = l.tcp();
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(x[i], moved[i], 0.002);
  // converged (and ramped down): a new target does not move the arm until started again
  for (int k = 0; k < 50; ++k) l.tick(p);
  EXPECT_EQ(l.last.twist, (std::array<double, 6>{}));
  const Eigen::VectorXd next = offset_target(l, 0.1, 0.0, 0.0);
  ASSERT_TRUE(p.set_target(next.data(), 3));
  const auto q0 = l.q;
  for (int k = 0; k < 100; ++k) l.tick(p);
  EXPECT_EQ(l.q, q0);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Converged, 20000), 0);
  EXPECT_NEAR(l.tcp()[0], next[0], 0.002);
}

TEST(DsPolicy, TheSpeedFactorScalesTheMotionAtRunTime) {
  int periods[2];
  for (int k = 0; k < 2; ++k) {
    Loop l;
    ExecutorConfig cfg;
    cfg.max_linear_speed = 1.0;
    DsPolicy p(cfg);
    p.set_model(linear_model(3, offset_target(l, 0.1, 0.1, 0.0), 1.0), l.now_ns);
    EXPECT_FALSE(p.set_speed_factor(0.0));
    EXPECT_FALSE(p.set_speed_factor(2.5));
    ASSERT_TRUE(p.start());
    ASSERT_GT(l.run_until(p, State::Running, 100), 0);
    if (k == 1) {
      ASSERT_TRUE(p.set_speed_factor(0.5));
    }
    periods[k] = l.run_until(p, State::Converged, 40000);
    ASSERT_GT(periods[k], 0);
  }
  EXPECT_NEAR(static_cast<double>(periods[1]) / periods[0], 2.0, 0.1);
}

TEST(DsPolicy, StaleStateGivesAZeroCommandAtOnceAndStaysStoppedUntilStarted) {
  Loop l;
  ExecutorConfig cfg;
  DsPolicy p(cfg);
  p.set_model(linear_model(3, offset_target(l, 0.15, 0.1, 0.0), 1.0), l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Running, 100), 0);
  for (int k = 0; k < 300; ++k) l.tick(p);
  EXPECT_GT(l.max_speed, 0.05);
  l.feed_state = false;   // the state stream stops
  int moving_after = 0;
  const int limit = static_cast<int>(std::lround(cfg.max_state_age_s / l.dt));
  for (int k = 0; k < limit + 5; ++k) {
    l.tick(p);
    if (p.state() == State::Running) ++moving_after;
  }
  // the first period with the state older than max_state_age_s commands zero
  EXPECT_EQ(moving_after, limit);
  EXPECT_EQ(p.state(), State::Stopped);
  EXPECT_EQ(p.status().reason, Reason::StaleState);
  EXPECT_NE(std::string(p.status().detail).find("max_state_age_s"), std::string::npos);
  l.feed_state = true;
  int published = 0;
  const auto q0 = l.q;
  for (int k = 0; k < 200; ++k) published += l.tick(p).publish;
  EXPECT_EQ(published, 0);
  EXPECT_EQ(l.q, q0);
  EXPECT_EQ(p.state(), State::Stopped);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Converged, 20000), 0);
}

TEST(DsPolicy, TheStoppingCommandIsZeroAndPublishedOnce) {
  Loop l;
  DsPolicy p{ExecutorConfig{}};
  p.set_model(linear_model(3, offset_target(l, 0.15, 0.1, 0.0), 1.0), l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Running, 100), 0);
  for (int k = 0; k < 200; ++k) l.tick(p);
  p.stop();
  Command c = l.tick(p);
  EXPECT_TRUE(c.publish);
  EXPECT_EQ(c.twist, (std::array<double, 6>{}));
  EXPECT_EQ(c.state, State::Stopped);
  EXPECT_FALSE(l.tick(p).publish);
  EXPECT_EQ(p.status().reason, Reason::StoppedByRequest);
}

TEST(DsPolicy, AProtectiveStopLatchesUntilStartedAgain) {
  Loop l;
  DsPolicy p{ExecutorConfig{}};
  p.set_model(linear_model(3, offset_target(l, 0.15, 0.1, 0.0), 1.0), l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Running, 100), 0);
  for (int k = 0; k < 100; ++k) l.tick(p);
  l.in.state.protective_stop = true;
  l.in.state.safety_mode = 3;
  Command c = l.tick(p);
  EXPECT_EQ(c.state, State::Latched);
  EXPECT_TRUE(c.publish);
  EXPECT_EQ(c.twist, (std::array<double, 6>{}));
  EXPECT_EQ(p.status().reason, Reason::ProtectiveStop);
  l.in.state.protective_stop = false;
  l.in.state.safety_mode = 1;
  const auto q0 = l.q;
  for (int k = 0; k < 200; ++k) EXPECT_FALSE(l.tick(p).publish);
  EXPECT_EQ(l.q, q0);
  EXPECT_EQ(p.state(), State::Latched);
  // a start while the stop is still active goes back to latched at once
  l.in.state.safety_mode = 5;   // safeguard stop
  ASSERT_TRUE(p.start());
  l.tick(p);
  EXPECT_EQ(p.state(), State::Latched);
  l.in.state.safety_mode = 1;
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Converged, 20000), 0);
}

TEST(DsPolicy, FollowsTheSafetyScaleAndStopsWithoutARequiredMonitor) {
  Loop l;
  ExecutorConfig cfg;
  cfg.safety_required = true;
  cfg.max_linear_speed = 1.0;
  DsPolicy p(cfg);
  p.set_model(linear_model(3, offset_target(l, 0.2, 0.1, 0.0), 1.0), l.now_ns);
  // no safety status at all: stopped at the first period
  ASSERT_TRUE(p.start());
  l.tick(p);
  EXPECT_EQ(p.state(), State::Stopped);
  EXPECT_EQ(p.status().reason, Reason::StaleSafety);
  // with a fresh status (stamped every period, scale 1) it runs
  auto tick_safe = [&](double scale, bool ok = true) {
    l.in.safety.stamp_ns = l.now_ns;
    l.in.safety.speed_scale = scale;
    l.in.safety.sensor_ok = ok;
    return l.tick(p);
  };
  ASSERT_TRUE(p.start());
  for (int k = 0; k < 400 && p.state() != State::Running; ++k) tick_safe(1.0);
  ASSERT_EQ(p.state(), State::Running);
  Command full;
  for (int k = 0; k < 300; ++k) full = tick_safe(1.0);
  const double v_full = std::hypot(std::hypot(full.twist[0], full.twist[1]), full.twist[2]);
  const Command half = tick_safe(0.5);   // a drop acts at once
  const double v_half = std::hypot(std::hypot(half.twist[0], half.twist[1]), half.twist[2]);
  EXPECT_NEAR(v_half / v_full, 0.5, 0.01);
  const Command held = tick_safe(0.0);
  EXPECT_TRUE(held.held_by_safety);
  EXPECT_EQ(held.twist, (std::array<double, 6>{}));
  EXPECT_EQ(held.state, State::Running);
  // the scale rising again is rate-limited: the command changes by at most a·dt per period
  Command prev = held;
  for (int k = 0; k < 20; ++k) {
    const Command up = tick_safe(1.0);
    double d2 = 0;
    for (int i = 0; i < 3; ++i) d2 += std::pow(up.twist[i] - prev.twist[i], 2);
    EXPECT_LE(std::sqrt(d2), cfg.max_linear_acceleration * l.dt * 1.05);
    EXPECT_LT(up.speed_scale, 1.0);
    prev = up;
  }
  EXPECT_GT(prev.speed_scale, 0.0);
  // the monitor goes stale: stopped at once
  l.in.safety.stamp_ns = l.now_ns - static_cast<int64_t>(0.5e9);
  l.tick(p);
  EXPECT_EQ(p.state(), State::Stopped);
  EXPECT_EQ(p.status().reason, Reason::StaleSafety);
  // a sensor fault latches
  ASSERT_TRUE(p.start());
  for (int k = 0; k < 400 && p.state() != State::Running; ++k) tick_safe(1.0);
  ASSERT_EQ(p.state(), State::Running);
  tick_safe(1.0, false);
  EXPECT_EQ(p.state(), State::Latched);
  EXPECT_EQ(p.status().reason, Reason::SafetyFault);
  for (int k = 0; k < 10; ++k) tick_safe(1.0, true);
  EXPECT_EQ(p.state(), State::Latched);
}

TEST(DsPolicy, FreedriveAndANewModelStopTheMotion) {
  Loop l;
  DsPolicy p{ExecutorConfig{}};
  const auto m = linear_model(3, offset_target(l, 0.15, 0.1, 0.0), 1.0);
  p.set_model(m, l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Running, 100), 0);
  l.in.state.freedrive = true;
  l.tick(p);
  EXPECT_EQ(p.state(), State::Stopped);
  EXPECT_EQ(p.status().reason, Reason::Freedrive);
  l.in.state.freedrive = false;
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Running, 100), 0);
  p.set_model(m, l.now_ns);
  EXPECT_EQ(p.state(), State::Stopped);
  EXPECT_EQ(p.status().reason, Reason::ModelReplaced);
  EXPECT_TRUE(l.tick(p).publish);   // the zero command
}

TEST(DsPolicy, TheCheckRefusesAPathLeavingTheWorkspaceBox) {
  Loop l;
  ExecutorConfig cfg;
  const auto x = l.tcp();
  cfg.workspace_min[2] = x[2] - 0.05;   // the target is inside, the swirling path dips below
  DsPolicy p(cfg);
  auto m = linear_model(3, offset_target(l, 0.2, 0.0, -0.04), 1.0);
  m.A[0] = (Eigen::Matrix3d() << -1, 0, -3, 0, -1, 0, 3, 0, -1).finished();   // swirl in x-z
  p.set_model(m, l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Idle, 100), 0);
  EXPECT_EQ(p.status().reason, Reason::OutsideWorkspace) << p.status().detail;
  EXPECT_FALSE(p.last_check().ok);
  EXPECT_NE(std::string(p.last_check().detail).find("leaves the workspace box: z <"), std::string::npos)
      << p.last_check().detail;
  EXPECT_EQ(l.q, kHome);
}

TEST(DsPolicy, TheCheckRefusesJointSpeedsOverTheLimit) {
  Loop l;
  ExecutorConfig cfg;
  cfg.joint_speed_fraction = 0.02;   // 2.4 °/s
  DsPolicy p(cfg);
  p.set_model(linear_model(3, offset_target(l, 0.2, 0.1, 0.0), 2.0), l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Idle, 100), 0);
  EXPECT_EQ(p.status().reason, Reason::JointSpeed) << p.status().detail;
  EXPECT_NE(std::string(p.status().detail).find("exceeds its limit"), std::string::npos);
}

TEST(DsPolicy, TheCheckRefusesANearSingularPath) {
  Loop l;
  ExecutorConfig cfg;
  DsPolicy p(cfg);
  // stretch the arm out: the elbow straightens (|sin q3| → 0) before the far target is reached
  const auto x = l.tcp();
  const double r = std::hypot(x[0], x[1]);
  const double k = 1.35 / r;
  p.set_model(linear_model(3, vec({x[0] * k, x[1] * k, 0.2}), 1.0), l.now_ns);
  const CheckReport rep = check_rollout(*p.evaluator(), cfg, l.in.state, 1.0);
  EXPECT_FALSE(rep.ok);
  EXPECT_EQ(rep.reason, Reason::Singularity) << rep.detail;
  EXPECT_NE(std::string(rep.detail).find("elbow |sin q3|"), std::string::npos) << rep.detail;
  EXPECT_LT(rep.min_elbow, cfg.min_elbow);
}

TEST(DsPolicy, TheCheckRefusesNoConvergenceWithinItsHorizon) {
  Loop l;
  ExecutorConfig cfg;
  cfg.check_max_time_s = 0.5;
  DsPolicy p(cfg);
  p.set_model(linear_model(3, offset_target(l, 0.2, 0.0, 0.0), 0.5), l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Idle, 100), 0);
  EXPECT_EQ(p.status().reason, Reason::NoConvergence) << p.status().detail;
}

TEST(DsPolicy, TheCheckRefusesWhenTheArmMovedDuringIt) {
  Loop l;
  ExecutorConfig cfg;
  cfg.check_steps_per_cycle = 1;   // a long check
  DsPolicy p(cfg);
  p.set_model(linear_model(3, offset_target(l, 0.05, 0.0, 0.0), 5.0), l.now_ns);
  ASSERT_TRUE(p.start());
  for (int k = 0; k < 5; ++k) l.tick(p);
  l.q[0] += 0.05;   // someone moves the arm (about 3 cm at the TCP)
  ASSERT_GT(l.run_until(p, State::Idle, 5000), 0);
  EXPECT_EQ(p.status().reason, Reason::MovedDuringCheck) << p.status().detail;
}

TEST(DsPolicy, JointSpaceExecutionConvergesWithinJointLimits) {
  Loop l;
  ExecutorConfig cfg;
  cfg.space = Space::Joint;
  cfg.converged_tolerance = 0.002;
  cfg.max_joint_acceleration = 10.0;
  DsPolicy p(cfg);
  Eigen::VectorXd goal(6);
  for (int i = 0; i < 6; ++i) goal[i] = kHome[i] + (i % 2 ? -0.3 : 0.25);
  p.set_model(linear_model(6, goal, 5.0), l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Running, 100), 0) << p.status().detail;
  double max_ratio = 0;
  for (int k = 0; k < 20000 && p.state() == State::Running; ++k) {
    const Command c = l.tick(p);
    EXPECT_EQ(c.twist, (std::array<double, 6>{}));
    max_ratio = std::max(max_ratio, ur::speed_limit_ratio(l.arm, c.qd) / cfg.joint_speed_fraction);
  }
  ASSERT_EQ(p.state(), State::Converged) << p.status().detail;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(l.q[i], goal[i], 0.002);
  EXPECT_LE(max_ratio, 1.0 + 1e-12);
  EXPECT_GT(max_ratio, 0.99);   // the joint speed limit was reached, not merely respected
}

TEST(DsPolicy, AJointSpaceRolloutAtTheSpeedLimitPassesTheCheck) {
  // A fast joint model: the rollout runs at the joint speed limit (limited by one common factor) for most of the way;
  // the check must not refuse the limit itself (it did, by one rounding error, for some goals). Seeded goals.
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  int saturated = 0;
  for (int n = 0; n < 40; ++n) {
    Loop l;
    ExecutorConfig cfg;
    cfg.space = Space::Joint;
    cfg.joint_speed_fraction = 0.2;
    cfg.converged_tolerance = 0.0003;
    DsPolicy p(cfg);
    Eigen::VectorXd goal(6);
    for (int i = 0; i < 6; ++i) goal[i] = kHome[i] + u(rng);
    p.set_model(linear_model(6, goal, 5.0), l.now_ns);
    const CheckReport rep = check_rollout(*p.evaluator(), cfg, l.in.state, 1.0);
    EXPECT_TRUE(rep.ok) << "goal " << n << ": " << to_string(rep.reason) << ": " << rep.detail;
    saturated += rep.max_joint_speed_ratio > 0.999;
  }
  EXPECT_GE(saturated, 10);   // the limit was reached (18 of 40 here), so the check saw it
}

TEST(DsPolicy, TheJointSpaceCheckRefusesAPathPastAJointLimit) {
  Loop l;
  ExecutorConfig cfg;
  cfg.space = Space::Joint;
  cfg.joint_margin = 0.3;
  l.q[5] = 5.5;
  l.refresh();
  DsPolicy p(cfg);
  Eigen::VectorXd goal(6);
  for (int i = 0; i < 6; ++i) goal[i] = l.q[i];
  goal[5] = 6.2;   // inside ±2π, but within the margin
  p.set_model(linear_model(6, goal, 1.0), l.now_ns);
  ASSERT_TRUE(p.start());
  ASSERT_GT(l.run_until(p, State::Idle, 100), 0);
  EXPECT_EQ(p.status().reason, Reason::JointLimit) << p.status().detail;
  EXPECT_NE(std::string(p.status().detail).find("joint 5 (wrist 3)"), std::string::npos) << p.status().detail;
}

TEST(DsPolicy, AModelOfTheOtherSpaceIsRefusedWithTheReason) {
  ExecutorConfig joint;
  joint.space = Space::Joint;
  DsPolicy pj(joint);
  try {   // a TCP model for a joint executor
    pj.set_model(linear_model(3, vec({0, 0, 0.5}), 1.0), 1);
    ADD_FAILURE() << "a Cartesian model was accepted for joint execution";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "model 'test': d = 3: must be 6 for joint execution");
  }
  auto base6 = linear_model(6, Eigen::VectorXd::Zero(6), 1.0);
  base6.frame = "base";   // 6 values, but not joint positions
  try {
    pj.set_model(base6, 1);
    ADD_FAILURE() << "a 6-D model in frame base was accepted for joint execution";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "model 'test': frame = 'base': must be 'joints' for joint execution (a model learned on joint "
                           "positions)");
  }
  auto metres6 = linear_model(6, Eigen::VectorXd::Zero(6), 1.0);
  metres6.units = "m";
  EXPECT_THROW(pj.set_model(metres6, 1), std::invalid_argument);
  EXPECT_FALSE(pj.has_model());
  pj.set_model(linear_model(6, Eigen::VectorXd::Zero(6), 1.0), 1);   // rad, joints: accepted
  EXPECT_TRUE(pj.has_model());

  DsPolicy pc{ExecutorConfig{}};   // a joint model for a Cartesian executor
  try {
    pc.set_model(linear_model(6, Eigen::VectorXd::Zero(6), 1.0), 1);
    ADD_FAILURE() << "a joint model was accepted for cartesian execution";
  } catch (const std::invalid_argument& e) {
    EXPECT_STREQ(e.what(), "model 'test': d = 6: must be 3 for cartesian execution");
  }
  EXPECT_FALSE(pc.has_model());
}

TEST(DsPolicy, TheRealTimePathNeverAllocates) {
  if (!AllocGuard::supported()) GTEST_SKIP() << "allocation counting is not available under AddressSanitizer";
  {
    AllocGuard guard;   // the counter counts
    auto* v = new std::vector<int>(3);
    delete v;
    ASSERT_GT(guard.count(), 0u);
  }
  for (Space space : {Space::Cartesian, Space::Joint}) {
    Loop l;
    ExecutorConfig cfg;
    cfg.space = space;
    cfg.safety_required = true;
    DsPolicy p(cfg);
    Eigen::VectorXd goal;
    if (space == Space::Cartesian) {
      goal = offset_target(l, 0.1, 0.1, 0.0);
    } else {
      goal.resize(6);
      for (int i = 0; i < 6; ++i) goal[i] = kHome[i] + 0.2;
    }
    p.set_model(linear_model(space == Space::Cartesian ? 3 : 6, goal, 2.0), l.now_ns);
    Eigen::VectorXd moved = goal;
    moved[0] += 0.02;
    ExecutorConfig refusing = cfg;
    refusing.check_max_time_s = 0.05;   // its check refuses (no convergence)
    DsPolicy r(refusing);
    r.set_model(linear_model(space == Space::Cartesian ? 3 : 6, goal, 2.0), l.now_ns);
    uint64_t allocations = 0;
    {
      AllocGuard guard;
      r.start();
      for (int k = 0; k < 5; ++k) {
        l.in.safety.stamp_ns = l.now_ns;
        r.step(l.in, l.dt);
      }
      EXPECT_EQ(r.status().reason, Reason::NoConvergence);
      auto tick = [&](double scale, bool ok) {
        l.in.safety.stamp_ns = l.now_ns;
        l.in.safety.speed_scale = scale;
        l.in.safety.sensor_ok = ok;
        l.tick(p);
      };
      p.start();
      for (int k = 0; k < 300; ++k) tick(1.0, true);        // checking, running
      p.set_target(moved.data(), static_cast<int>(moved.size()));
      p.set_speed_factor(1.5);
      p.set_hold_orientation({0.0, 3.1, 0.0});
      for (int k = 0; k < 3000; ++k) tick(k % 500 < 50 ? 0.3 : 1.0, true);   // converges
      p.status();
      tick(1.0, false);                                     // latched
      p.start();
      l.feed_state = false;
      for (int k = 0; k < 100; ++k) tick(1.0, true);        // stale state
      p.stop();
      tick(1.0, true);
      allocations = guard.count();
    }
    EXPECT_EQ(allocations, 0u) << to_string(space);
    EXPECT_GT(l.published, 300);
  }
}

TEST(DsPolicy, ATargetMovedDuringTheCheckIsCheckedFromTheStart) {
  Loop l;
  ExecutorConfig cfg;
  cfg.check_steps_per_cycle = 10;
  DsPolicy p(cfg);
  p.set_model(linear_model(3, offset_target(l, 0.1, 0.0, 0.0), 2.0), l.now_ns);
  ASSERT_TRUE(p.start());
  for (int k = 0; k < 5; ++k) l.tick(p);
  ASSERT_EQ(p.state(), State::Checking);
  const Eigen::VectorXd moved = offset_target(l, 0.0, 0.12, 0.0);
  ASSERT_TRUE(p.set_target(moved.data(), 3));
  l.refresh();
  const CheckReport fresh = check_rollout(*p.evaluator(), cfg, l.in.state, 1.0);
  ASSERT_GT(l.run_until(p, State::Running, 1000), 0) << p.status().detail;
  EXPECT_EQ(p.last_check().steps, fresh.steps);
  EXPECT_EQ(p.last_check().time_to_converge, fresh.time_to_converge);
}

TEST(DsPolicy, StatesMapToTheReportedExecutorStates) {
  EXPECT_EQ(reported_state(State::Checking, Reason::None, false), ReportedState::Idle);
  EXPECT_EQ(reported_state(State::Running, Reason::None, false), ReportedState::Running);
  EXPECT_EQ(reported_state(State::Running, Reason::None, true), ReportedState::HeldBySafety);
  EXPECT_EQ(reported_state(State::Converged, Reason::None, false), ReportedState::Converged);
  EXPECT_EQ(reported_state(State::Stopped, Reason::StaleSafety, false), ReportedState::StaleInput);
  EXPECT_EQ(reported_state(State::Stopped, Reason::StoppedByRequest, false), ReportedState::Idle);
  EXPECT_EQ(reported_state(State::Latched, Reason::ProtectiveStop, false), ReportedState::Error);
  EXPECT_STREQ(to_string(ReportedState::StaleInput), "EXECUTOR_STALE_INPUT");
}
