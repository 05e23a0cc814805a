// Motion commands of the simulated controller: speedl/speedj/servoj/movej/movel/stops, the horizon
// watchdog, limits, protective stops, the speed slider, freedrive with the simulated hand, pushes.
#include "sim_test_util.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

using namespace pbd::ursim;
using namespace pbd::ursim::test;
namespace ur = pbd::ur;

namespace {

const ur::Arm& arm_of(const Controller& c) {
  return ur::arm(c.model() == Model::UR10e ? ur::Model::UR10e : ur::Model::UR10);
}

std::string vec(const Vec6& v) {
  char b[200];
  std::snprintf(b, sizeof b, "[%.4f, %.4f, %.4f, %.4f, %.4f, %.4f]", v[0], v[1], v[2], v[3], v[4], v[5]);
  return b;
}

std::string speedl(const Vec6& v, double a, double t) {
  char b[256];
  std::snprintf(b, sizeof b, "speedl([%.17g, %.17g, %.17g, %.17g, %.17g, %.17g], a=%.17g, t=%.17g)\n", v[0], v[1], v[2], v[3], v[4], v[5], a, t);
  return b;
}

}  // namespace

class UrSimMotion : public ::testing::TestWithParam<Model> {};
INSTANTIATE_TEST_SUITE_P(Models, UrSimMotion, ::testing::Values(Model::UR10, Model::UR10e),
                         [](const auto& param_info) { return param_info.param == Model::UR10 ? "UR10" : "UR10e"; });

TEST_P(UrSimMotion, SpeedlMovesTheTcpAtTheCommandedTwist) {
  SimController c(GetParam());
  const Vec6 twist{0.05, 0.02, -0.03, 0.0, 0.05, 0.1};
  c.submit_script(speedl(twist, 0.5, 0), 30003);
  run_for(c, 0.5);   // accelerate (0.12 s linear, 0.22 s angular)
  const State s0 = c.state();
  const ur::Transform T0 = ur::pose_to_transform(s0.actual_TCP_pose);
  run_for(c, 0.5);
  const State s1 = c.state();
  const ur::Transform T1 = ur::pose_to_transform(s1.actual_TCP_pose);
  const double dt = s1.timestamp - s0.timestamp;
  const Vec6 e = ur::pose_error(T1, T0);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(e[i] / dt, twist[i], 2e-4) << "component " << i;
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(s1.actual_TCP_speed[i], twist[i], 5e-5) << "component " << i;
  // actual_TCP_pose is FK(actual_q).
  const Vec6 fk = ur::forward_pose(arm_of(c), s1.actual_q, s1.tcp_offset);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(s1.actual_TCP_pose[i], fk[i], 1e-12);
  EXPECT_EQ(c.ground_truth().command, "speedl");
  EXPECT_DOUBLE_EQ(c.state().speed_scaling, 1.0);
}

TEST_P(UrSimMotion, SpeedlHorizonIsAWatchdog) {
  SimController c(GetParam());
  const double a = 0.5, t = 0.4, v = 0.1;
  const double t0 = c.state().timestamp;
  c.submit_script(speedl({v, 0, 0, 0, 0, 0}, a, t), 30003);
  double zero_at = -1, rest_at = -1;
  bool moving_before = false;
  for (int i = 0; i < static_cast<int>(2.0 / c.period()); ++i) {
    const double start = c.state().timestamp;   // the step about to run starts at this time
    c.step(c.period());
    const GroundTruth g = c.ground_truth();
    if (start < t0 + t - 1e-9 && max_abs(g.commanded) > 0) moving_before = true;
    if (zero_at < 0 && start >= t0 + t - 1e-9 && max_abs(g.commanded) == 0) zero_at = start;
    if (zero_at >= 0 && rest_at < 0 && max_abs(g.qd) == 0) rest_at = c.state().timestamp;
  }
  EXPECT_TRUE(moving_before);
  ASSERT_GE(zero_at, 0);
  EXPECT_LE(zero_at, t0 + t + c.period() + 1e-9) << "zero velocity command within one period after the horizon";
  ASSERT_GE(rest_at, 0);
  EXPECT_LE(rest_at, t0 + t + v / a + 2 * c.period() + 1e-9) << "at rest within horizon + v/a";
  EXPECT_FALSE(c.state().program_running);
  EXPECT_EQ(c.ground_truth().command, "");
  EXPECT_GE(c.ground_truth().stops, 1u);
}

TEST_P(UrSimMotion, SpeedlWithoutHorizonRunsUntilTheNextCommand) {
  SimController c(GetParam());
  c.submit_script(speedl({0, 0, 0.05, 0, 0, 0}, 1.0, 0), 30003);
  run_for(c, 1.0);
  EXPECT_NEAR(c.state().actual_TCP_speed[2], 0.05, 5e-5);
  c.submit_script("stopl(0.5)\n", 30003);
  run_for(c, 0.3);
  EXPECT_EQ(max_abs(c.state().actual_qd), 0.0);
  EXPECT_EQ(c.ground_truth().command, "");
}

TEST_P(UrSimMotion, StreamedSpeedlInADefProgramKeepsMovingSmoothly) {
  // A program that loops speedl with a horizon of a few periods; then stops commanding.
  SimController c(GetParam());
  c.submit_script("def stream():\n  i = 0\n  while i < 100:\n    speedl([0.03, 0, 0, 0, 0, 0], 0.5, 0.05)\n    i = i + 1\n  end\n"
                  "  textmsg(\"done\")\n  sleep(2)\nend\n",
                  30002);
  run_for(c, 0.3);
  EXPECT_NEAR(c.state().actual_TCP_speed[0], 0.03, 5e-5);
  run_until(c, [&] { return max_abs(c.state().actual_qd) == 0; }, 6.0);
  EXPECT_EQ(max_abs(c.state().actual_qd), 0.0);
  EXPECT_TRUE(c.state().program_running);   // still sleeping: the watchdog stopped the arm
}

TEST_P(UrSimMotion, SpeedjReachesTheJointSpeedsAndIsLimited) {
  SimController c(GetParam());
  c.submit_script("speedj([0.2, 0, 0, 0, 0, -0.3], 1.0, 0)\n", 30003);
  run_for(c, 0.5);
  EXPECT_NEAR(c.state().actual_qd[0], 0.2, 1e-12);
  EXPECT_NEAR(c.state().actual_qd[5], -0.3, 1e-12);
  EXPECT_EQ(c.ground_truth().command, "speedj");
  // Beyond the base speed limit: scaled down, direction kept.
  c.submit_script("speedj([5, 0, 0, 0, 0, 1], 50, 0.5)\n", 30003);
  double max_base = 0, min_scaling = 1;
  for (int i = 0; i < static_cast<int>(0.4 / c.period()); ++i) {
    c.step(c.period());
    max_base = std::max(max_base, std::abs(c.state().actual_qd[0]));
    min_scaling = std::min(min_scaling, c.state().speed_scaling);
  }
  const double limit = arm_of(c).limits.speed_max[0];
  EXPECT_LE(max_base, limit + 1e-9);
  EXPECT_NEAR(max_base, limit, 1e-6);
  EXPECT_NEAR(c.state().actual_qd[5] / c.state().actual_qd[0], 0.2, 1e-9);
  EXPECT_LT(min_scaling, 0.5);
}

TEST_P(UrSimMotion, MovejReachesItsTargetWithATrapezoidalProfile) {
  SimController c(GetParam());
  const Vec6 target{0.5, -1.2, 1.3, -1.7, -1.4, 0.3};
  c.submit_script("def go():\n  movej([0.5, -1.2, 1.3, -1.7, -1.4, 0.3], a=1.4, v=1.05)\n  textmsg(\"arrived\")\nend\n", 30002);
  double vmax = 0;
  const double t0 = c.state().timestamp;
  c.step(c.period());
  const bool done = run_until(c, [&] {
    vmax = std::max(vmax, max_abs(c.state().actual_qd));
    return !c.state().program_running;
  }, 5.0);
  ASSERT_TRUE(done);
  const double elapsed = c.state().timestamp - t0;
  // Leading axis: base, 0.5 rad; triangle profile 2 sqrt(0.5 / 1.4) = 1.195 s.
  EXPECT_NEAR(elapsed, 2 * std::sqrt(0.5 / 1.4), 0.05);
  EXPECT_LE(vmax, 1.05 + 1e-6);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(c.state().actual_q[i], target[i], 1e-6) << i;
  EXPECT_EQ(textmsgs(c), (std::vector<std::string>{"arrived"}));
}

TEST_P(UrSimMotion, MovejToAPoseUsesTheInverseKinematicsNearTheCurrentJoints) {
  SimController c(GetParam());
  const Vec6 q_goal{0.3, -1.4, 1.6, -1.8, -1.5, 0.2};
  const Vec6 pose = ur::forward_pose(arm_of(c), q_goal);
  char b[300];
  std::snprintf(b, sizeof b, "movej(p[%.17g, %.17g, %.17g, %.17g, %.17g, %.17g], a=2, v=2)\n", pose[0], pose[1], pose[2], pose[3], pose[4], pose[5]);
  c.submit_script(b, 30003);
  ASSERT_TRUE(run_program_to_end(c, 5.0));
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(c.state().actual_q[i], q_goal[i], 1e-6) << i;
}

TEST_P(UrSimMotion, MovelMovesOnAStraightLineToItsTarget) {
  SimController c(GetParam());
  c.submit_script("set_tcp(p[0, 0, 0.1, 0, 0, 0])\n", 30003);
  run_for(c, 0.02);
  const Vec6 start = c.state().actual_TCP_pose;
  Vec6 goal = start;
  goal[0] += 0.15;
  goal[1] -= 0.05;
  goal[2] += 0.1;
  char b[300];
  std::snprintf(b, sizeof b, "movel(p[%.17g, %.17g, %.17g, %.17g, %.17g, %.17g], a=0.5, v=0.2)\n", goal[0], goal[1], goal[2], goal[3], goal[4], goal[5]);
  c.submit_script(b, 30003);
  double max_dev = 0, max_rot = 0;
  const double L = dist3(start, goal);
  c.step(c.period());
  ASSERT_TRUE(run_until(c, [&] {
    const Vec6 p = c.state().actual_TCP_pose;
    // Distance from the segment start-goal.
    double t = 0;
    for (int i = 0; i < 3; ++i) t += (p[i] - start[i]) * (goal[i] - start[i]);
    t /= L * L;
    Vec6 proj = start;
    for (int i = 0; i < 3; ++i) proj[i] = start[i] + t * (goal[i] - start[i]);
    max_dev = std::max(max_dev, dist3(p, proj));
    const Vec6 e = ur::pose_error(p, start);
    max_rot = std::max(max_rot, std::sqrt(e[3] * e[3] + e[4] * e[4] + e[5] * e[5]));
    return !c.state().program_running;
  }, 10.0));
  EXPECT_LT(max_dev, 1e-4);
  EXPECT_LT(max_rot, 1e-4);
  EXPECT_LT(dist3(c.state().actual_TCP_pose, goal), 1e-6);
}

TEST_P(UrSimMotion, ServojTracksAStreamOfTargets) {
  SimController c(GetParam());
  const Vec6 q0 = c.state().actual_q;
  double max_err = 0;
  const double dt = c.period();
  for (int k = 0; k < static_cast<int>(2.0 / dt); ++k) {
    const double t = k * dt;
    Vec6 q = q0;
    q[0] += 0.2 * std::sin(1.5 * t);
    q[2] += 0.1 * (1 - std::cos(1.5 * t));
    char b[300];
    std::snprintf(b, sizeof b, "servoj([%.17g, %.17g, %.17g, %.17g, %.17g, %.17g], t=%.17g, lookahead_time=0.1, gain=300)\n",
                  q[0], q[1], q[2], q[3], q[4], q[5], dt);
    c.submit_script(b, 30003);
    c.step(dt);
    if (t > 0.5) {
      for (int i = 0; i < 6; ++i) max_err = std::max(max_err, std::abs(c.state().actual_q[i] - q[i]));
    }
  }
  EXPECT_LT(max_err, 0.01);
  EXPECT_EQ(c.ground_truth().command, "servoj");
}

TEST_P(UrSimMotion, SpeedSliderScalesMotion) {
  SimController c(GetParam());
  c.inputs().speed_slider_mask = 1;
  c.inputs().speed_slider_fraction = 0.5;
  c.submit_script(speedl({0, 0.04, 0, 0, 0, 0}, 1.0, 0), 30003);
  run_for(c, 0.5);
  EXPECT_NEAR(c.state().actual_TCP_speed[1], 0.02, 5e-5);
  EXPECT_DOUBLE_EQ(c.state().target_speed_fraction, 0.5);
  // The slider stays when the mask is cleared; a movej takes twice as long at 0.5.
  c.inputs().speed_slider_mask = 0;
  c.inputs().speed_slider_fraction = 1.0;
  c.submit_script("stopj(2)\n", 30003);
  run_for(c, 0.2);
  const double t0 = c.state().timestamp;
  Vec6 q = c.state().actual_q;
  q[0] += 0.3;
  char b[300];
  std::snprintf(b, sizeof b, "movej([%.17g, %.17g, %.17g, %.17g, %.17g, %.17g], a=1.4, v=1.05)\n", q[0], q[1], q[2], q[3], q[4], q[5]);
  c.submit_script(b, 30003);
  ASSERT_TRUE(run_program_to_end(c, 5.0));
  EXPECT_NEAR(c.state().timestamp - t0, 2 * 2 * std::sqrt(0.3 / 1.4), 0.05);
}

TEST_P(UrSimMotion, JointLimitRaisesALatchedProtectiveStop) {
  SimController c(GetParam());
  Vec6 q = c.state().actual_q;
  q[5] = 2 * ur::kPi - 0.05;
  c.set_joint_positions(q);
  c.submit_script("def drive():\n  speedj([0, 0, 0, 0, 0, 0.5], 2, 0)\n  while True:\n    sync()\n  end\nend\n", 30002);
  ASSERT_TRUE(run_until(c, [&] { return c.ground_truth().protective_stop; }, 2.0));
  EXPECT_EQ(c.ground_truth().protective_stop_reason, "joint 6 limit");
  EXPECT_EQ(c.state().safety_mode, 3);
  EXPECT_EQ(c.state().safety_status_bits & 4u, 4u);
  EXPECT_FALSE(c.state().program_running);
  EXPECT_EQ(max_abs(c.state().actual_qd), 0.0);
  EXPECT_LE(c.state().actual_q[5], 2 * ur::kPi);
  EXPECT_EQ(c.dashboard("safetymode"), "Safetymode: PROTECTIVE_STOP");
  bool safety_msg = false;
  for (const auto& m : c.take_messages()) safety_msg = safety_msg || (m.kind == Message::Kind::Safety && m.text == "Protective stop: joint 6 limit");
  EXPECT_TRUE(safety_msg);
  // Latched: new scripts do not run, the arm stays.
  const Vec6 held = c.state().actual_q;
  c.submit_script("speedj([0, 0, 0, 0, 0, -0.5], 2, 0)\n", 30003);
  run_for(c, 1.0);
  EXPECT_EQ(c.state().actual_q, held);
  EXPECT_TRUE(c.ground_truth().protective_stop);
  // Unlock only 5 s after the stop.
  EXPECT_EQ(c.dashboard("unlock protective stop"),
            "Cannot unlock protective stop until 5s after occurrence. Always inspect cause of protective stop before unlocking");
  run_for(c, 4.5);
  EXPECT_EQ(c.dashboard("unlock protective stop"), "Protective stop releasing");
  c.step(c.period());
  EXPECT_EQ(c.state().safety_mode, 1);
  EXPECT_FALSE(c.ground_truth().protective_stop);
  // Moving away from the limit works again.
  c.submit_script("speedj([0, 0, 0, 0, 0, -0.5], 2, 0.5)\n", 30003);
  run_for(c, 1.0);
  EXPECT_LT(c.state().actual_q[5], held[5] - 0.1);
  EXPECT_FALSE(c.ground_truth().protective_stop);
}

TEST_P(UrSimMotion, ApproachingASingularityWithSpeedlRaisesAProtectiveStop) {
  SimController c(GetParam());
  // From home the arm points along -x: pulling the tool outwards stretches the elbow.
  c.submit_script(speedl({-0.25, 0, 0, 0, 0, 0}, 1.0, 0), 30003);
  ASSERT_TRUE(run_until(c, [&] { return c.ground_truth().protective_stop; }, 8.0));
  EXPECT_NE(c.ground_truth().protective_stop_reason.find("singularity: elbow"), std::string::npos)
      << c.ground_truth().protective_stop_reason;
  EXPECT_EQ(c.state().safety_mode, 3);
  EXPECT_EQ(c.dashboard("safetystatus"), "Safetystatus: PROTECTIVE_STOP");
  // A joint-space move is not stopped by singularities.
  run_for(c, 5.0);
  EXPECT_EQ(c.dashboard("unlock protective stop"), "Protective stop releasing");
  c.submit_script("movej([0, -1.5707963, 1.5707963, -1.5707963, -1.5707963, 0], a=2, v=1)\n", 30003);
  ASSERT_TRUE(run_program_to_end(c, 10.0));
  EXPECT_FALSE(c.ground_truth().protective_stop);
  EXPECT_NEAR(c.state().actual_q[2], 1.5707963, 1e-6);
}

TEST_P(UrSimMotion, FreedriveFollowsTheHandAndStaysStillWithoutIt) {
  SimController c(GetParam());
  c.submit_script("def teach():\n  freedrive_mode()\n  while True:\n    sync()\n  end\nend\n", 30002);
  run_for(c, 0.1);
  EXPECT_TRUE(c.state().freedrive);
  EXPECT_EQ(c.ground_truth().command, "freedrive");
  // No hand: still.
  const Vec6 p0 = c.state().actual_TCP_pose;
  run_for(c, 0.5);
  EXPECT_EQ(c.state().actual_TCP_pose, p0);
  // The hand pulls.
  const Vec6 pull{0.05, -0.03, 0.02, 0, 0, 0.2};
  c.set_hand({true, pull});
  run_for(c, 1.0);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(c.state().actual_TCP_speed[i], pull[i], 1e-4) << i;
  EXPECT_GT(dist3(c.state().actual_TCP_pose, p0), 0.04);
  // Released: comes to rest and stays.
  c.set_hand({false, {}});
  run_for(c, 1.0);
  EXPECT_LT(max_abs(c.state().actual_qd), 1e-6);
  const Vec6 p1 = c.state().actual_TCP_pose;
  run_for(c, 0.5);
  EXPECT_LT(dist3(c.state().actual_TCP_pose, p1), 1e-6);
  // end_freedrive_mode: the hand no longer moves the arm.
  c.submit_script("end_freedrive_mode()\n", 30003);
  run_for(c, 0.2);
  EXPECT_FALSE(c.state().freedrive);
  c.set_hand({true, pull});
  const Vec6 p2 = c.state().actual_TCP_pose;
  run_for(c, 0.5);
  EXPECT_EQ(c.state().actual_TCP_pose, p2);
}

TEST_P(UrSimMotion, TeachButtonGivesFreedriveWhenNoProgramRuns) {
  SimController c(GetParam());
  c.set_teach_button(true);
  c.step(c.period());
  EXPECT_TRUE(c.state().freedrive);
  EXPECT_TRUE(c.state().teach_button);
  EXPECT_EQ(c.state().robot_status_bits & 4u, 4u);
  c.set_hand({true, {0, 0, 0.05, 0, 0, 0}});
  run_for(c, 1.0);
  EXPECT_NEAR(c.state().actual_TCP_speed[2], 0.05, 1e-4);
  c.set_teach_button(false);
  run_for(c, 0.5);
  EXPECT_FALSE(c.state().freedrive);
  EXPECT_EQ(max_abs(c.state().actual_qd), 0.0);
  // While a program runs, the button is ignored (as on the real controller).
  c.submit_script("def busy():\n  while True:\n    sync()\n  end\nend\n", 30002);
  run_for(c, 0.05);
  c.set_teach_button(true);
  run_for(c, 0.1);
  EXPECT_FALSE(c.state().freedrive);
}

TEST_P(UrSimMotion, PushDisplacesTheTool) {
  SimController c(GetParam());
  const Vec6 p0 = c.state().actual_TCP_pose;
  c.push({0.002, 0, -0.001});   // small enough for the joints to follow in one period (also at 500 Hz)
  c.step(c.period());
  const Vec6 p1 = c.state().actual_TCP_pose;
  EXPECT_NEAR(p1[0] - p0[0], 0.002, 1e-5);
  EXPECT_NEAR(p1[2] - p0[2], -0.001, 1e-5);
  // A large push is limited to what the joints can follow in one period.
  c.push({0.5, 0, 0});
  c.step(c.period());
  const double moved = c.state().actual_TCP_pose[0] - p1[0];
  EXPECT_GT(moved, 0.0);
  EXPECT_LT(moved, 0.5 * c.period() / 0.008);
  const Vec6 p2 = c.state().actual_TCP_pose;
  run_for(c, 0.2);
  EXPECT_LT(dist3(c.state().actual_TCP_pose, p2), 1e-9);   // an idle arm stays where it was pushed
}

// A tool pushed step after step (a force) while a program streams speedl every cycle is held near its path by the
// reference tracking and returns to it; the correction is never fed back into the setpoint (it used to run away).
TEST_P(UrSimMotion, AToolPushedDuringStreamingSpeedlStaysNearItsPath) {
  SimController c(GetParam());
  c.submit_script("def stream():\n  dt = get_steptime()\n  while True:\n    speedl([0.05, -0.02, 0, 0, 0, 0], 1.0, dt)\n  end\nend\n",
                  30002);
  run_for(c, 0.5);
  const double z0 = c.state().actual_TCP_pose[2];
  const int steps = static_cast<int>(std::lround(0.2 / c.period()));
  double most = 0;
  for (int k = 0; k < steps; ++k) {   // 0.05 m/s upwards for 0.2 s: 10 mm if nothing resisted
    c.push({0, 0, 0.05 * c.period()});
    c.step(c.period());
    most = std::max(most, std::abs(c.state().actual_TCP_pose[2] - z0));
  }
  run_for(c, 0.5);
  EXPECT_GT(most, 2 * c.period() * 0.05);   // the push moved the tool (steady state: ~4 periods of it)
  EXPECT_LT(most, 0.005);    // held within the re-anchoring distance
  EXPECT_LT(std::abs(c.state().actual_TCP_pose[2] - z0), 1e-4);   // and back on its path
  EXPECT_NEAR(c.state().actual_TCP_speed[0], 0.05, 1e-3);         // still at the commanded twist
}

TEST_P(UrSimMotion, ARegisterStreamingProgramFollowsTheInputsWrittenBetweenSteps) {
  SimController c(GetParam());
  c.submit_script("def rtde_control():\n"
                  "  write_output_integer_register(0, 1)\n"
                  "  while True:\n"
                  "    cmd = read_input_integer_register(0)\n"
                  "    if cmd == 1:\n"
                  "      xd = [read_input_float_register(0), read_input_float_register(1), read_input_float_register(2),\n"
                  "            read_input_float_register(3), read_input_float_register(4), read_input_float_register(5)]\n"
                  "      speedl(xd, 0.8, 0.024)\n"
                  "    elif cmd == 2:\n"
                  "      stopl(1.0)\n"
                  "    else:\n"
                  "      sync()\n"
                  "    end\n"
                  "    write_output_integer_register(1, read_input_integer_register(1))\n"
                  "  end\n"
                  "end\n",
                  30002);
  run_for(c, 0.05);
  EXPECT_EQ(c.state().output_int_register[0], 1);
  EXPECT_EQ(max_abs(c.state().actual_qd), 0.0);
  const Vec6 twist{0.0, 0.03, -0.02, 0, 0, 0};
  for (int k = 0; k < static_cast<int>(1.0 / c.period()); ++k) {
    c.inputs().input_int_register[0] = 1;
    c.inputs().input_int_register[1] = k;
    for (int i = 0; i < 6; ++i) c.inputs().input_double_register[i] = twist[i];
    c.step(c.period());
  }
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(c.state().actual_TCP_speed[i], twist[i], 5e-5) << i;
  // The loop runs once per speedl horizon (0.024 s): the echo lags by at most that.
  EXPECT_GE(c.state().output_int_register[1], static_cast<int>(1.0 / c.period()) - static_cast<int>(0.024 / c.period()) - 2);
  // The client stops streaming (keeps cmd=1 but the program is replaced? no: it writes cmd 2).
  c.inputs().input_int_register[0] = 2;
  run_for(c, 0.3);
  EXPECT_EQ(max_abs(c.state().actual_qd), 0.0);
  c.inputs().input_int_register[0] = 0;
  run_for(c, 0.1);
  EXPECT_TRUE(c.state().program_running);
  EXPECT_EQ(c.state().program_name, "rtde_control");
}

TEST_P(UrSimMotion, PowerOffStopsEverything) {
  SimController c(GetParam());
  c.submit_script(speedl({0, 0, 0.05, 0, 0, 0}, 1.0, 0), 30003);
  run_for(c, 0.3);
  EXPECT_EQ(c.dashboard("power off"), "Powering off");
  c.step(c.period());
  EXPECT_EQ(max_abs(c.state().actual_qd), 0.0);
  EXPECT_EQ(c.state().robot_mode, 3);
  const Vec6 q = c.state().actual_q;
  c.submit_script(speedl({0, 0, 0.05, 0, 0, 0}, 1.0, 0), 30003);
  run_for(c, 0.3);
  EXPECT_EQ(c.state().actual_q, q);
  bool refused = false;
  for (const auto& m : c.take_messages()) refused = refused || m.text.find("Cannot start") != std::string::npos;
  EXPECT_TRUE(refused);
}

TEST(UrSimMotionNoise, NoiseIsOnTheReportedJointsOnlyAndSeeded) {
  SimOptions o;
  o.joint_noise_stddev = 1e-4;
  o.seed = 5;
  SimController a(Model::UR10, o), b(Model::UR10, o);
  run_for(a, 0.1);
  run_for(b, 0.1);
  EXPECT_EQ(a.state().actual_q, b.state().actual_q);
  EXPECT_NE(a.state().actual_q, a.ground_truth().q);
  const Vec6 fk = ur::forward_pose(ur::arm(ur::Model::UR10), a.state().actual_q);
  for (int i = 0; i < 6; ++i) EXPECT_NEAR(a.state().actual_TCP_pose[i], fk[i], 1e-12);
  EXPECT_LT(max_abs([&] {
              Vec6 d;
              for (int i = 0; i < 6; ++i) d[i] = a.state().actual_q[i] - a.ground_truth().q[i];
              return d;
            }()),
            1e-3);
  (void)vec;
}
