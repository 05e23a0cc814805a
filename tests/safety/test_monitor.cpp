// The monitor core on synthetic Kinect frames: the arm alone never stops itself, distances and speeds
// match the geometry and the formula, an occluded person still counts, zones / hysteresis / dwell / ramp,
// latched faults until restart, configuration errors, and no allocation per frame once warm.
#include "fixture.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <new>
#include <stdexcept>
#include <string>

// Counts allocations of the whole test program (the per-frame path must not allocate).
static std::atomic<long> g_allocations{0};
void* operator new(std::size_t n) {
  ++g_allocations;
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace pbd;
using namespace pbd::safety;
using namespace pbd::safety::test;

namespace {

struct Rig {
  scene::Scene scene = workcell();
  scene::Renderer renderer{scene.sensor};
  std::vector<std::uint16_t> img = std::vector<std::uint16_t>(kDepthPixels);
  std::uint64_t seq = 0;

  DepthImageView frame(double t, std::uint64_t seed) {
    renderer.render(scene, t, seed, seq + 1, img.data());
    DepthImageView v;
    v.data = img.data();
    v.seq = ++seq;
    v.stamp_ns = ns(t);
    return v;
  }
  RobotState robot(double t, const ur::Vec6& qd = {}) const {
    RobotState r;
    r.q = scene.robot.q;
    r.qd = qd;
    r.stamp_ns = ns(t);
    r.valid = true;
    return r;
  }
};

}  // namespace

TEST(Monitor, TheArmAloneNeverStopsItself) {
  Rig rig;
  MonitorConfig cfg = monitor_config(rig.scene);
  SafetyMonitor m(cfg);
  learn_background(m, rig.renderer, rig.scene, 99);
  EXPECT_GT(m.background_coverage(), 0.95);
  std::mt19937_64 rng(2024);
  std::uniform_real_distribution<double> qd(-1.0, 1.0);
  double t = 0;
  for (int k = 0; k < 40; ++k) {
    rig.scene.robot.q = random_pose(rng);
    ur::Vec6 v{};
    for (double& x : v) x = qd(rng);
    t += kPeriod;
    const SafetyResult& r = m.process(rig.frame(t, 500 + k), rig.robot(t, v), ns(t));
    ASSERT_EQ(r.fault, Fault::None) << r.reason_text;
    EXPECT_EQ(r.occupied_cells, 0) << "pose " << k << ": " << r.reason_text;
    EXPECT_TRUE(std::isinf(r.min_distance)) << "pose " << k << ": " << r.reason_text;
    EXPECT_EQ(r.max_speed, cfg.separation.robot_max_speed);
    EXPECT_GT(r.arm_pixels, 500) << "the arm is in view and filtered";
  }
}

TEST(Monitor, AMovingArmAloneReachesFullSpeedAndStaysThere) {
  Rig rig;
  MonitorConfig cfg = monitor_config(rig.scene);
  cfg.zones.ramp_rate = 1.0;
  SafetyMonitor m(cfg);
  learn_background(m, rig.renderer, rig.scene, 5);
  const ur::Vec6 q0{0.3, -1.2, 1.4, -1.7, -1.57, 0}, qd{0.5, 0.2, -0.3, 0.4, 0.6, 0.8};
  double last_scale = 0;
  bool reached = false;
  for (int k = 1; k <= 80; ++k) {
    const double t = k * kPeriod;
    for (int j = 0; j < 6; ++j) rig.scene.robot.q[j] = q0[j] + qd[j] * t;
    const SafetyResult& r = m.process(rig.frame(t, 77), rig.robot(t, qd), ns(t));
    ASSERT_EQ(r.fault, Fault::None) << r.reason_text;
    ASSERT_TRUE(std::isinf(r.min_distance)) << "frame " << k << ": " << r.reason_text;
    ASSERT_GE(r.speed_scale, last_scale);
    ASSERT_LE(r.speed_scale - last_scale, cfg.zones.ramp_rate * kPeriod + 1e-9);   // ramp
    last_scale = r.speed_scale;
    if (t > cfg.zones.dwell + 1.0 / cfg.zones.ramp_rate + 2 * kPeriod) {
      ASSERT_EQ(r.zone, Zone::Clear);
      ASSERT_EQ(r.speed_scale, 1.0);
      reached = true;
    }
  }
  EXPECT_TRUE(reached);
}

TEST(Monitor, DistancesAndSpeedsMatchGeometryAndFormulaOverSeededPlacements) {
  Rig rig;
  rig.scene.robot.q = {0.4, -1.9, 1.2, -1.0, -1.57, 0};
  MonitorConfig cfg = monitor_config(rig.scene);
  MonitorConfig cfg_no = cfg;
  cfg_no.filter.occlusion = false;
  SafetyMonitor m(cfg), m_no(cfg_no);
  learn_background(m, rig.renderer, rig.scene, 8);
  learn_background(m_no, rig.renderer, rig.scene, 8);
  std::mt19937_64 rng(31337);
  std::uniform_real_distribution<double> U(0, 1);
  const Separation& sep = m.separation();
  int checked = 0;
  for (int k = 0; k < 40; ++k) {
    // A person on the camera's side of the arm, 0.5 - 2.3 m from the base axis, facing anywhere,
    // sometimes reaching toward the tool.
    const double ang = 0.15 + 1.0 * U(rng), rad = 0.6 + 1.7 * U(rng);
    scene::Person p;
    p.path = {{rad * std::cos(ang), rad * std::sin(ang), 0}};
    const double face = 6.28 * U(rng);
    p.path.push_back({p.path[0][0] + 0.01 * std::cos(face), p.path[0][1] + 0.01 * std::sin(face), 0});
    p.height = 1.55 + 0.35 * U(rng);
    p.reaching = U(rng) < 0.4;
    p.reach_target = ur::forward_flange(ur::arm(ur::Model::UR10), rig.scene.robot.q).p;
    rig.scene.people = {p};
    const double t = 100 + k * kPeriod;   // the person stands at the path's end
    const DepthImageView f = rig.frame(t, 4000 + k);
    const RobotState rs = rig.robot(t, {0.2, -0.1, 0.3, 0, 0, 0});
    const SafetyResult r = m.process(f, rs, ns(t));
    const SafetyResult rn = m_no.process(f, rs, ns(t));
    ASSERT_EQ(r.fault, Fault::None) << r.reason_text;
    const double truth = true_distance(rig.scene, t, 0);
    ASSERT_TRUE(std::isfinite(r.min_distance)) << "placement " << k << " not seen";
    // Conservative: never farther than the truth by more than the sensor uncertainty it accounts for.
    EXPECT_LE(r.min_distance - r.sensor_uncertainty, truth + 1e-3) << "placement " << k;
    // Without the occluded space the nearest point is a real surface point of the person.
    EXPECT_GE(rn.min_distance + rn.sensor_uncertainty, truth - 1e-3) << "placement " << k;
    ASSERT_EQ(rn.fault, Fault::None) << rn.reason_text;
    EXPECT_LE(r.min_distance, rn.min_distance + 1e-12);
    // Z_d includes the calibration residual and the depth noise at that range.
    EXPECT_GT(r.sensor_uncertainty, cfg.sensor.calibration_residual);
    // The speed and protective distance are the formula's at that distance.
    EXPECT_DOUBLE_EQ(r.max_speed, sep.max_speed(r.min_distance, r.sensor_uncertainty));
    EXPECT_DOUBLE_EQ(r.protective_distance, sep.protective_distance(r.robot_speed, r.sensor_uncertainty, r.min_distance));
    EXPECT_LE(r.speed_scale, r.max_speed / cfg.separation.robot_max_speed + 1e-12);
    EXPECT_GE(r.robot_speed, 0);
    ++checked;
  }
  EXPECT_EQ(checked, 40);
}

TEST(Monitor, AnOccludedPersonStillCounts) {
  Rig rig;
  rig.scene.robot.q = {0.6, -1.3, 1.0, -1.3, -1.57, 0};
  MonitorConfig cfg = monitor_config(rig.scene);
  MonitorConfig cfg_no = cfg;
  cfg_no.filter.occlusion = false;
  SafetyMonitor m(cfg), m_no(cfg_no);
  learn_background(m, rig.renderer, rig.scene, 3);
  learn_background(m_no, rig.renderer, rig.scene, 3);
  // The line from the camera's foot toward the base: A (tall) stands on it, B (small) right behind A,
  // nearer the arm and reaching toward it.
  const ur::Vec3 cam = rig.scene.sensor.camera_to_base.p;
  const double L = std::hypot(cam[0], cam[1]);
  const ur::Vec3 toward{-cam[0] / L, -cam[1] / L, 0};
  auto on_line = [&](double from_cam) { return ur::Vec3{cam[0] + toward[0] * from_cam, cam[1] + toward[1] * from_cam, 0}; };
  scene::Person a, b;
  a.path = {on_line(1.2), on_line(1.21)};
  a.height = 1.95;
  a.torso_radius = 0.22;
  b.path = {on_line(1.55), on_line(1.56)};
  b.height = 1.15;
  b.torso_radius = 0.12;
  b.limb_radius = 0.045;
  b.arm_length = 0.5;
  b.reaching = true;
  b.reach_target = {0, 0, 0.6};
  const double t = 50;
  rig.scene.people = {a};
  const auto only_a = rig.renderer.render(rig.scene, t, 9, 1);
  rig.scene.people = {a, b};
  const auto both = rig.renderer.render(rig.scene, t, 9, 1);
  ASSERT_EQ(only_a, both) << "B must be fully hidden behind A for this test";
  const double d_a = true_distance(rig.scene, t, 0), d_b = true_distance(rig.scene, t, 1);
  ASSERT_LT(d_b, d_a - 0.25);
  DepthImageView f;
  f.data = both.data();
  f.seq = 1;
  f.stamp_ns = ns(t);
  const SafetyResult r = m.process(f, rig.robot(t), ns(t));
  const SafetyResult rn = m_no.process(f, rig.robot(t), ns(t));
  EXPECT_LE(r.min_distance - r.sensor_uncertainty, d_b + 1e-3) << r.reason_text;
  EXPECT_TRUE(r.closest_occluded) << r.reason_text;
  EXPECT_EQ(r.reason, Reason::Occluded);
  EXPECT_NE(std::string(r.reason_text).find("hidden space"), std::string::npos);
  EXPECT_GT(rn.min_distance - rn.sensor_uncertainty, d_b + 0.1) << "without occlusion B would be missed: " << rn.reason_text;
  EXPECT_LT(r.max_speed, rn.max_speed + 1e-12);
}

TEST(Monitor, APersonWalkingInSlowsAndStopsTheArmAndItResumesAfterDwellAndRamp) {
  Rig rig;
  rig.scene.robot.q = {0.4, -1.9, 1.2, -1.0, -1.57, 0};
  MonitorConfig cfg = monitor_config(rig.scene);
  SafetyMonitor m(cfg);
  learn_background(m, rig.renderer, rig.scene, 12);
  scene::Person p;
  p.path = {{2.6, 0.6, 0}, {0.75, 0.35, 0}, {0.75, 0.35, 0}, {2.6, 0.6, 0}};
  p.speed = 1.2;
  p.start_time = 0.5;
  rig.scene.people = {p};
  const double h = cfg.zones.hysteresis;
  double last_scale = 0, stop_seen = -1, left_stop_at = -1, candidate_since = -1;
  Zone last_zone = Zone::Stop;
  bool slow_seen = false, clear_after = false;
  for (int k = 1; k <= 180; ++k) {
    const double t = k * kPeriod;
    const SafetyResult& r = m.process(rig.frame(t, 123), rig.robot(t, {0.1, 0, 0, 0, 0, 0}), ns(t));
    ASSERT_EQ(r.fault, Fault::None) << r.reason_text;
    const double truth = true_distance(rig.scene, t, 0);
    if (std::isfinite(r.min_distance)) {
      EXPECT_LE(r.min_distance - r.sensor_uncertainty, truth + 1e-3) << t;
    }
    // Never faster than the formula allows, and zone Stop means scale 0.
    ASSERT_LE(r.speed_scale, r.max_speed / cfg.separation.robot_max_speed + 1e-12) << t;
    if (r.zone == Zone::Stop) {
      ASSERT_EQ(r.speed_scale, 0.0);
    }
    if (r.max_speed == 0) {
      ASSERT_EQ(r.zone, Zone::Stop);
    }
    // Increase only by the ramp.
    ASSERT_LE(r.speed_scale - last_scale, cfg.zones.ramp_rate * kPeriod + 1e-9) << t;
    // Leaving a zone needs the hysteresis margin held for the dwell time.
    const Separation& s = m.separation();
    const bool margin_ok = s.max_speed(r.min_distance - h, r.sensor_uncertainty) > 0;
    if (last_zone == Zone::Stop && std::isfinite(r.min_distance)) {
      if (margin_ok) {
        if (candidate_since < 0) candidate_since = t;
      } else {
        candidate_since = -1;
      }
    }
    if (last_zone == Zone::Stop && r.zone != Zone::Stop && stop_seen > 0) {
      left_stop_at = t;
      EXPECT_GE(t - candidate_since + 1e-9, cfg.zones.dwell) << "left Stop before the dwell time";
    }
    if (r.zone == Zone::Slow && stop_seen < 0 && t > 1.0) slow_seen = true;
    if (r.zone == Zone::Stop && t > 1.0 && stop_seen < 0) stop_seen = t;
    if (left_stop_at > 0 && r.zone == Zone::Clear) clear_after = true;
    last_scale = r.speed_scale;
    last_zone = r.zone;
  }
  EXPECT_TRUE(slow_seen) << "slowed before stopping";
  EXPECT_GT(stop_seen, 0) << "stopped when the person came close";
  EXPECT_GT(left_stop_at, stop_seen) << "resumed after the person left";
  EXPECT_TRUE(clear_after);
  EXPECT_GT(last_scale, 0.0);
}

TEST(Monitor, InSteadyStateTheSpeedScaleIsExactlyTheFormulasOverSeededDistances) {
  Rig rig;
  rig.scene.robot.q = {0.4, -1.9, 1.2, -1.0, -1.57, 0};
  MonitorConfig cfg = monitor_config(rig.scene);
  cfg.zones.dwell = 0.2;
  cfg.zones.ramp_rate = 5.0;
  SafetyMonitor m(cfg);
  learn_background(m, rig.renderer, rig.scene, 10);
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> U(0, 1);
  int slow = 0, stop = 0, clear = 0;
  double t = 0;
  for (int k = 0; k < 12; ++k) {
    scene::Person p;
    const double ang = 3.6 + 1.0 * U(rng), rad = 1.5 + 1.1 * U(rng);   // beyond the arm, seen past it
    p.path = {{rad * std::cos(ang), rad * std::sin(ang), 0}};
    rig.scene.people = {p};
    const auto img = rig.renderer.render(rig.scene, 0, 55, k);
    m.restart(ns(t));
    SafetyResult r;
    for (int f = 0; f < 30; ++f) {   // the same image as fresh frames for 1 s: dwell and ramp settle
      t += kPeriod;
      DepthImageView v;
      v.data = img.data();
      v.seq = static_cast<std::uint64_t>(k * 100 + f + 1);
      v.stamp_ns = ns(t);
      r = m.process(v, rig.robot(t), ns(t));
      ASSERT_EQ(r.fault, Fault::None) << r.reason_text;
    }
    ASSERT_TRUE(std::isfinite(r.min_distance)) << "placement " << k << " at " << rad << " m, " << ang << " rad not seen";
    const double v_max = m.separation().max_speed(r.min_distance, r.sensor_uncertainty);
    EXPECT_DOUBLE_EQ(r.max_speed, v_max);
    if (v_max == 0) {
      ++stop;
      EXPECT_EQ(r.zone, Zone::Stop);
      EXPECT_EQ(r.speed_scale, 0.0);
    } else {
      EXPECT_DOUBLE_EQ(r.speed_scale, v_max / cfg.separation.robot_max_speed) << r.reason_text;
      if (v_max < cfg.separation.robot_max_speed) {
        ++slow;
        EXPECT_EQ(r.zone, Zone::Slow);
      } else {
        ++clear;
        // Full speed; the zone is Clear once the distance also clears the hysteresis margin.
        const bool beyond = m.separation().max_speed(r.min_distance - cfg.zones.hysteresis, r.sensor_uncertainty) >=
                            cfg.separation.robot_max_speed;
        EXPECT_EQ(r.zone, beyond ? Zone::Clear : Zone::Slow);
      }
    }
  }
  EXPECT_GT(slow, 0);
  EXPECT_GT(stop + clear, 0);
  std::printf("steady state: %d stop, %d slow, %d clear\n", stop, slow, clear);
}

TEST(Monitor, MillimetreFramesGiveTheSameDecisionAsRawDisparity) {
  Rig rig;
  rig.scene.robot.q = {0.4, -1.9, 1.2, -1.0, -1.57, 0};
  MonitorConfig raw_cfg = monitor_config(rig.scene), mm_cfg = raw_cfg;
  mm_cfg.unit = DepthUnit::Millimetres;
  SafetyMonitor raw(raw_cfg), mm(mm_cfg);
  auto to_mm = [](const std::vector<std::uint16_t>& in) {
    std::vector<std::uint16_t> out(in.size());
    for (std::size_t i = 0; i < in.size(); ++i) out[i] = static_cast<std::uint16_t>(std::lround(raw_to_metres(in[i]) * 1000));
    return out;
  };
  std::mt19937_64 rng(4);
  for (int k = 0; k < 4; ++k) {
    rig.scene.robot.q = random_pose(rng);
    const auto img = rig.renderer.render(rig.scene, 0, 6, 900 + k);
    const auto img_mm = to_mm(img);
    RobotState rs = rig.robot(0);
    DepthImageView a, b;
    a.data = img.data();
    b.data = img_mm.data();
    b.unit = DepthUnit::Millimetres;
    raw.add_background_frame(a, rs);
    mm.add_background_frame(b, rs);
  }
  raw.finish_background();
  mm.finish_background();
  rig.scene.robot.q = {0.4, -1.9, 1.2, -1.0, -1.57, 0};
  scene::Person p;
  p.path = {{1.3, 0.5, 0}};
  rig.scene.people = {p};
  const auto img = rig.renderer.render(rig.scene, 0, 6, 1);
  const auto img_mm = to_mm(img);
  DepthImageView a, b;
  a.data = img.data();
  a.seq = b.seq = 1;
  b.data = img_mm.data();
  b.unit = DepthUnit::Millimetres;
  const SafetyResult ra = raw.process(a, rig.robot(0), 0), rb = mm.process(b, rig.robot(0), 0);
  ASSERT_TRUE(std::isfinite(ra.min_distance)) << ra.reason_text;
  EXPECT_NEAR(rb.min_distance, ra.min_distance, 0.01);
  // Millimetre depth has a finer resolution than one disparity step, so its Z_d is smaller.
  EXPECT_LT(rb.sensor_uncertainty, ra.sensor_uncertainty);
  EXPECT_NEAR(rb.valid_fraction, ra.valid_fraction, 1e-12);
  // A raw frame handed to the millimetre monitor is a bad frame (latched).
  EXPECT_EQ(mm.process(a, rig.robot(0), 0).fault, Fault::BadFrame);
}

TEST(Monitor, FaultsLatchUntilAnExplicitRestart) {
  Rig rig;
  MonitorConfig cfg = monitor_config(rig.scene);
  cfg.faults.processing_deadline = 0.020;   // the fake clock below overruns it; real processing is far below
                                            // it unless the machine is overloaded
  SafetyMonitor m(cfg);
  learn_background(m, rig.renderer, rig.scene, 2);
  const DepthImageView f1 = rig.frame(kPeriod, 1);
  std::vector<std::uint16_t> good = rig.img;
  auto view = [&](std::uint64_t seq, double t) {
    DepthImageView v;
    v.data = good.data();
    v.seq = seq;
    v.stamp_ns = ns(t);
    return v;
  };
  (void)f1;
  // 1. No fresh frame within three periods: the same frame (same seq) again does not count.
  ASSERT_EQ(m.process(view(1, kPeriod), rig.robot(kPeriod), ns(kPeriod)).fault, Fault::None);
  EXPECT_EQ(m.process(view(1, kPeriod), rig.robot(2 * kPeriod), ns(2 * kPeriod)).fault, Fault::None);
  EXPECT_EQ(m.tick(rig.robot(3.9 * kPeriod), ns(3.9 * kPeriod)).fault, Fault::None);
  const SafetyResult& r = m.tick(rig.robot(4.1 * kPeriod), ns(4.1 * kPeriod));
  EXPECT_EQ(r.fault, Fault::NoFrame);
  EXPECT_EQ(r.zone, Zone::Stop);
  EXPECT_EQ(r.speed_scale, 0);
  EXPECT_FALSE(r.sensor_ok);
  EXPECT_NE(std::string(r.reason_text).find("restart required"), std::string::npos);
  // Good frames afterwards do not clear it.
  for (int k = 5; k < 100; ++k) {
    const double t = k * kPeriod;
    ASSERT_EQ(m.process(view(k, t), rig.robot(t), ns(t)).fault, Fault::NoFrame);
  }
  // An explicit restart does; the zone then starts at Stop and opens after the dwell.
  m.restart(ns(100 * kPeriod));
  EXPECT_EQ(m.last().zone, Zone::Stop);
  for (int k = 101; k < 150; ++k) {
    const double t = k * kPeriod;
    const SafetyResult& rr = m.process(view(k, t), rig.robot(t), ns(t));
    ASSERT_EQ(rr.fault, Fault::None);
    if (t - 100 * kPeriod < cfg.zones.dwell - 1e-9) {
      ASSERT_EQ(rr.zone, Zone::Stop);
    }
  }
  EXPECT_EQ(m.last().zone, Zone::Clear);

  // 2. Too many invalid pixels.
  std::vector<std::uint16_t> blind(kDepthPixels, kNoReading);
  for (int i = 0; i < kDepthPixels; i += 3) blind[i] = good[i];
  double t = 150 * kPeriod;
  DepthImageView bv = view(150, t);
  bv.data = blind.data();
  const SafetyResult& rb = m.process(bv, rig.robot(t), ns(t));
  EXPECT_EQ(rb.fault, Fault::InvalidPixels);
  EXPECT_NEAR(rb.valid_fraction, 1.0 / 3.0, 0.05);
  EXPECT_EQ(m.process(view(151, t + kPeriod), rig.robot(t + kPeriod), ns(t + kPeriod)).fault, Fault::InvalidPixels);

  // 3. Stale robot state.
  m.restart(ns(t));
  t += kPeriod;
  EXPECT_EQ(m.process(view(152, t), rig.robot(t), ns(t)).fault, Fault::None);
  t += kPeriod;
  EXPECT_EQ(m.process(view(153, t), rig.robot(t - 0.06), ns(t)).fault, Fault::StaleRobotState);
  m.restart(ns(t));
  t += kPeriod;
  RobotState never;
  EXPECT_EQ(m.process(view(154, t), never, ns(t)).fault, Fault::StaleRobotState);

  // 4. Processing over its deadline (a fake clock advancing 25 ms per reading).
  m.restart(ns(t));
  struct FakeClock {
    std::int64_t now = 0;
  } clock;
  m.set_processing_clock([](void* c) { return static_cast<FakeClock*>(c)->now += 25'000'000; }, &clock);
  t += kPeriod;
  const SafetyResult& rd = m.process(view(155, t), rig.robot(t), ns(t));
  EXPECT_EQ(rd.fault, Fault::Deadline);
  EXPECT_NE(std::string(rd.reason_text).find("deadline 20.00 ms"), std::string::npos) << rd.reason_text;
  m.set_processing_clock(nullptr, nullptr);

  // 5. A frame of the wrong size.
  m.restart(ns(t));
  DepthImageView small = view(156, t);
  small.width = 320;
  EXPECT_EQ(m.process(small, rig.robot(t), ns(t)).fault, Fault::BadFrame);

  // 6. No frame at all after start.
  SafetyMonitor m2(cfg, ns(10));
  EXPECT_EQ(m2.tick(rig.robot(10 + 2 * kPeriod), ns(10 + 2 * kPeriod)).reason, Reason::NoBackground);
  EXPECT_EQ(m2.tick(rig.robot(10 + 3.5 * kPeriod), ns(10 + 3.5 * kPeriod)).fault, Fault::NoFrame);
}

TEST(Monitor, ConfigurationErrorsNameFieldValueAndLimit) {
  const scene::Scene s = workcell();
  auto msg = [&](auto edit) {
    MonitorConfig c = monitor_config(s);
    edit(c);
    try {
      SafetyMonitor m(c);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(msg([](MonitorConfig& c) { c.sensor.calibration_residual = NAN; }).find("sensor.calibration_residual"), std::string::npos);
  EXPECT_NE(msg([](MonitorConfig& c) { c.filter.cell_size = 7; }).find("filter.cell_size = 7"), std::string::npos);
  EXPECT_NE(msg([](MonitorConfig& c) { c.intrinsics.fx = -1; }).find("intrinsics.fx = -1"), std::string::npos);
  EXPECT_NE(msg([](MonitorConfig& c) { c.camera_to_base.R[0][0] = 2; }).find("camera_to_base.R"), std::string::npos);
  EXPECT_NE(msg([](MonitorConfig& c) { c.filter.self_filter_margin = 2.0; }).find("below the protective distance"), std::string::npos);
  EXPECT_NE(msg([](MonitorConfig& c) { c.faults.min_valid_fraction = 1.5; }).find("faults.min_valid_fraction = 1.5"), std::string::npos);
  EXPECT_NE(msg([](MonitorConfig& c) { c.separation.reaction_time = -0.1; }).find("separation.reaction_time = -0.1"), std::string::npos);
  SafetyMonitor m(monitor_config(s));
  EXPECT_THROW(m.finish_background(), std::invalid_argument);
}

TEST(Monitor, ProcessingAllocatesNothingOnceWarm) {
  Rig rig;
  SafetyMonitor m(monitor_config(rig.scene));
  learn_background(m, rig.renderer, rig.scene, 2);
  scene::Person p;
  p.path = {{1.0, 0.6, 0}};
  rig.scene.people = {p};
  std::vector<std::vector<std::uint16_t>> frames;
  for (int k = 0; k < 5; ++k) frames.push_back(rig.renderer.render(rig.scene, 0, 3, k));
  DepthImageView v;
  v.data = frames[0].data();
  v.seq = 1;
  v.stamp_ns = ns(kPeriod);
  m.process(v, rig.robot(kPeriod), ns(kPeriod));
  const long before = g_allocations.load();
  for (int k = 1; k < 5; ++k) {
    const double t = (k + 1) * kPeriod;
    v.data = frames[k].data();
    v.seq = k + 1;
    v.stamp_ns = ns(t);
    m.process(v, rig.robot(t, {0.3, 0.1, 0, 0, 0, 0}), ns(t));
    m.tick(rig.robot(t + 0.01), ns(t + 0.01));
  }
  EXPECT_EQ(g_allocations.load() - before, 0);
  EXPECT_TRUE(std::isfinite(m.last().min_distance));
}
