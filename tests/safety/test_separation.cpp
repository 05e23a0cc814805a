// The separation formula: closed forms, roots, ISO 13855 person speeds, stopping time vs deceleration,
// Z_d never 0, and the parameter checks.
#include <pbd/safety/separation.hpp>

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <stdexcept>
#include <string>

using namespace pbd::safety;

namespace {

std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(Separation, ConstantTimeMatchesTheFactsPageFormula) {
  SeparationParams p;
  p.stopping = StoppingModel::ConstantTime;
  p.reaction_time = 0.15;
  p.stopping_time = 0.5;
  p.deceleration = 2.0;
  p.robot_max_speed = 1.0;
  p.intrusion_distance = 0.2;
  p.robot_uncertainty = 0.01;
  const Separation s(p);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> dist(0.0, 4.0), zd(0.001, 0.1);
  int interior = 0;
  for (int i = 0; i < 2000; ++i) {
    const double d = dist(rng), z = zd(rng);
    const double vh = d <= 0.5 ? 2.0 : 1.6;
    const double expected = std::clamp((d - vh * (0.15 + 0.5) - 0.2 - z - 0.01) / (0.15 + 0.5 / 2), 0.0, 1.0);
    ASSERT_NEAR(s.max_speed(d, z), expected, 1e-12) << "d " << d;
    if (expected > 0 && expected < 1) {
      ++interior;
      ASSERT_NEAR(s.protective_distance(expected, z, d), d, 1e-12);
    }
  }
  EXPECT_GT(interior, 150);
}

TEST(Separation, DecelerationModelRootSatisfiesTheFormulaOverRandomParameters) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> U(0, 1);
  int interior = 0, zero = 0, clamped = 0;
  for (int k = 0; k < 200; ++k) {
    SeparationParams p;
    p.reaction_time = 0.05 + 0.3 * U(rng);
    p.deceleration = 0.3 + 3 * U(rng);
    p.stop_delay = 0.1 * U(rng);
    p.robot_max_speed = 0.2 + 1.3 * U(rng);
    p.intrusion_distance = 0.3 * U(rng);
    p.robot_uncertainty = 0.02 * U(rng);
    const Separation s(p);
    for (int i = 0; i < 50; ++i) {
      const double d = 4 * U(rng), z = 0.1 * U(rng);
      const double v = s.max_speed(d, z);
      ASSERT_GE(v, 0);
      ASSERT_LE(v, p.robot_max_speed);
      // T_s and S_s follow the deceleration limit.
      ASSERT_NEAR(s.stopping_time(v), p.stop_delay + v / p.deceleration, 1e-12);
      ASSERT_NEAR(s.stopping_distance(v), v * p.stop_delay + v * v / (2 * p.deceleration), 1e-12);
      if (v == 0) {
        ++zero;
        ASSERT_GE(s.protective_distance(0, z, d), d - 1e-12);
      } else if (v == p.robot_max_speed) {
        ++clamped;
        ASSERT_LE(s.protective_distance(v, z, d), d + 1e-12);
      } else {
        ++interior;
        ASSERT_NEAR(s.protective_distance(v, z, d), d, 1e-9);
        // Any faster speed violates the separation.
        ASSERT_GT(s.protective_distance(v * 1.001, z, d), d);
      }
    }
  }
  EXPECT_GT(interior, 1000);
  EXPECT_GT(zero, 100);
  EXPECT_GT(clamped, 100);
}

TEST(Separation, PersonSpeedFollowsIso13855) {
  const Separation s(SeparationParams{});
  EXPECT_EQ(s.person_speed(0.3), 2.0);
  EXPECT_EQ(s.person_speed(0.5), 2.0);
  EXPECT_EQ(s.person_speed(0.51), 1.6);
  EXPECT_EQ(s.person_speed(3.0), 1.6);
  // Reaching close is faster, so the protective distance at the same robot speed is larger.
  EXPECT_GT(s.protective_distance(0.2, 0.05, 0.4), s.protective_distance(0.2, 0.05, 0.6));
}

TEST(Separation, SensorUncertaintyIsNeverZeroAndGrowsWithDepth) {
  SensorParams sp;
  EXPECT_NE(message_of([&] { validate(sp); }).find("sensor.calibration_residual"), std::string::npos);   // unset (NaN)
  sp.calibration_residual = 0;
  EXPECT_NE(message_of([&] { validate(sp); }).find("never assumed 0"), std::string::npos);
  sp.calibration_residual = 0.012;
  EXPECT_NO_THROW(validate(sp));
  const double z1 = sensor_uncertainty(sp, 1.0), z3 = sensor_uncertainty(sp, 3.0);
  EXPECT_NEAR(z1, 3 * 1.4e-3 + 0.5 * 0.0030711016 + 0.012, 1e-12);
  EXPECT_NEAR(z3, 3 * 1.4e-3 * 9 + 0.5 * 0.0030711016 * 9 + 0.012, 1e-12);
  EXPECT_GT(z3, z1);
  EXPECT_NEAR(sensor_uncertainty(sp, 2.0, 0.02) - sensor_uncertainty(sp, 2.0), 0.02, 1e-15);
}

TEST(Separation, ParameterErrorsNameFieldValueAndLimit) {
  SeparationParams p;
  p.stopping = StoppingModel::ConstantTime;
  p.stopping_time = 0.2;
  p.deceleration = 1.0;
  p.robot_max_speed = 0.5;
  const std::string m = message_of([&] { Separation s(p); });
  EXPECT_NE(m.find("separation.stopping_time = 0.2"), std::string::npos) << m;
  EXPECT_NE(m.find("0.5"), std::string::npos) << m;   // the limit v_max / a
  p = SeparationParams{};
  p.deceleration = 0;
  EXPECT_NE(message_of([&] { Separation s(p); }).find("separation.deceleration = 0"), std::string::npos);
  p = SeparationParams{};
  p.person_speed_reach = 1.0;
  EXPECT_NE(message_of([&] { Separation s(p); }).find("separation.person_speed_reach"), std::string::npos);
}

TEST(Depth, RawConversionRoundTripsAndThresholdsAreExact) {
  EXPECT_EQ(raw_to_metres(kNoReading), 0);
  EXPECT_EQ(raw_to_metres(1084), 0);
  EXPECT_EQ(metres_to_raw(0.2), kNoReading);
  for (int d = 0; d < kRawDisparityLimit; ++d) {
    const double z = raw_to_metres(static_cast<std::uint16_t>(d));
    ASSERT_GT(z, 0);
    ASSERT_EQ(metres_to_raw(z), d);
  }
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> Z(0.5, 8.0);
  for (int i = 0; i < 1000; ++i) {
    const double z = Z(rng);
    const std::uint16_t thr = code_threshold(z, DepthUnit::RawDisparity);
    ASSERT_LT(raw_to_metres(static_cast<std::uint16_t>(thr - 1)), z);
    ASSERT_GE(raw_to_metres(thr), z);
    const std::uint16_t mm = code_threshold(z, DepthUnit::Millimetres);
    ASSERT_LT((mm - 1) * 1e-3, z);
    ASSERT_GE(mm * 1e-3, z);
  }
}
