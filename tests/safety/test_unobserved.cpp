// Unobserved space (issue 10): inside the monitored_space, the space the camera cannot see behind the learned
// background (furniture, pillars) counts as occupied. Synthetic geometry: a box occluder's precomputed shadow is the
// one the geometry says (every point hidden behind it lies within Z_d of a cell, every cell lies behind it), the walls
// and the floor cast none, the distances and speeds match the formula, a person wholly hidden behind a pillar is not
// missed, and the arm alone never stops itself.
#include "fixture.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <stdexcept>
#include <string>

using namespace pbd;
using namespace pbd::safety;
using namespace pbd::safety::test;

namespace {

const Box kRoomInside{-2.95, 2.95, -2.95, 2.95, 0.0, 2.95};   // the workcell's room inside its walls

double sq(double x) { return x * x; }

double point_segment(const ur::Vec3& p, const ur::Vec3& a, const ur::Vec3& b) {
  const ur::Vec3 ab{b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ap{p[0] - a[0], p[1] - a[1], p[2] - a[2]};
  const double L = ab[0] * ab[0] + ab[1] * ab[1] + ab[2] * ab[2];
  const double t = L > 0 ? std::clamp((ap[0] * ab[0] + ap[1] * ab[1] + ap[2] * ab[2]) / L, 0.0, 1.0) : 0.0;
  return std::sqrt(sq(ap[0] - t * ab[0]) + sq(ap[1] - t * ab[1]) + sq(ap[2] - t * ab[2]));
}

/// Does the segment a -> b pass through `box` (grown by `grow`) before its end (the ground truth of occlusion)?
bool segment_hits(const ur::Vec3& a, const ur::Vec3& b, const scene::Box& box, double grow, double end = 1.0) {
  double t0 = 0, t1 = end;
  for (int k = 0; k < 3; ++k) {
    const double d = b[k] - a[k], lo = box.min[k] - grow, hi = box.max[k] + grow;
    if (std::abs(d) < 1e-12) {
      if (a[k] < lo || a[k] > hi) return false;
      continue;
    }
    double u = (lo - a[k]) / d, v = (hi - a[k]) / d;
    if (u > v) std::swap(u, v);
    t0 = std::max(t0, u);
    t1 = std::min(t1, v);
  }
  return t1 > t0;
}

bool inside(const scene::Box& b, const ur::Vec3& p, double grow = 0) {
  for (int k = 0; k < 3; ++k)
    if (p[k] < b.min[k] - grow || p[k] > b.max[k] + grow) return false;
  return true;
}

/// Projects a base-frame point into the depth image: in view (and its camera depth) or not.
bool in_view(const scene::Scene& s, const ur::Vec3& p, double& z) {
  const auto& T = s.sensor.camera_to_base;
  const ur::Vec3 d{p[0] - T.p[0], p[1] - T.p[1], p[2] - T.p[2]};
  double c[3];
  for (int i = 0; i < 3; ++i) c[i] = T.R[0][i] * d[0] + T.R[1][i] * d[1] + T.R[2][i] * d[2];
  z = c[2];
  if (z < 0.6) return false;
  const double u = s.sensor.intrinsics.fx * c[0] / z + s.sensor.intrinsics.cx, v = s.sensor.intrinsics.fy * c[1] / z + s.sensor.intrinsics.cy;
  return u >= 8 && u < kDepthWidth - 8 && v >= 8 && v < kDepthHeight - 8;
}

RobotState at(const ur::Vec6& q, double t) {
  RobotState r;
  r.q = q;
  r.stamp_ns = ns(t);
  r.valid = true;
  return r;
}

}  // namespace

TEST(Unobserved, TheWallsAndTheFloorCastNoShadowAndTheArmAloneNeverStopsItself) {
  scene::Scene s = workcell();
  scene::Renderer r(s.sensor);
  MonitorConfig cfg = monitor_config(s);
  cfg.monitored_space = kRoomInside;
  SafetyMonitor m(cfg);
  learn_background(m, r, s, 21);
  EXPECT_TRUE(m.unobserved_cells().empty()) << m.unobserved_cells().size() << " cells of unobserved space in an empty room";
  const UnobservedReport rep = m.unobserved_report(s.robot.q);
  EXPECT_TRUE(rep.watched);
  EXPECT_EQ(rep.cells, 0);
  EXPECT_FALSE(rep.within_protective) << rep.text;
  std::mt19937_64 rng(22);
  std::vector<std::uint16_t> img(kDepthPixels);
  for (int k = 0; k < 30; ++k) {
    s.robot.q = random_pose(rng);
    r.render(s, 0, 23, k + 1, img.data());
    DepthImageView v;
    v.data = img.data();
    v.seq = k + 1;
    v.stamp_ns = ns(k * kPeriod);
    const SafetyResult& res = m.process(v, at(s.robot.q, k * kPeriod), ns(k * kPeriod));
    EXPECT_FALSE(res.min_distance < INFINITY) << "pose " << k << ": " << res.reason_text;   // nothing occupied: nobody seen
    EXPECT_FALSE(res.closest_unobserved) << "pose " << k << ": " << res.reason_text;
  }
}

TEST(Unobserved, ABoxOccludersShadowIsTheOneTheGeometrySaysAndItsDistanceMatchesTheFormula) {
  scene::Scene s = workcell();
  const scene::Box cabinet{{1.0, -0.3, 0.0}, {1.4, 0.3, 1.0}};
  s.boxes = {cabinet};
  s.robot.q = {2.4, -1.5, 1.2, -1.3, -1.57, 0};   // turned away from the cabinet
  scene::Renderer r(s.sensor);
  MonitorConfig cfg = monitor_config(s);
  cfg.monitored_space = kRoomInside;
  SafetyMonitor m(cfg);
  learn_background(m, r, s, 31);
  const auto& cells = m.unobserved_cells();
  ASSERT_GT(cells.size(), 50u);
  const ur::Vec3 cam = s.sensor.camera_to_base.p;
  // Every cell lies behind the cabinet (its segment's middle, seen from the camera, through the cabinet grown by
  // the cell's footprint) and inside the monitored space.
  for (std::size_t i = 0; i < cells.size(); ++i) {
    const auto& c = cells[i];
    const ur::Vec3 mid{(c.near[0] + c.far[0]) / 2, (c.near[1] + c.far[1]) / 2, (c.near[2] + c.far[2]) / 2};
    EXPECT_TRUE(segment_hits(cam, mid, cabinet, c.z_d)) << "cell " << i << " at (" << mid[0] << ", " << mid[1] << ", " << mid[2]
                                                         << ") is not behind the cabinet";
    const Box grown{kRoomInside.x_min - c.z_d, kRoomInside.x_max + c.z_d, kRoomInside.y_min - c.z_d,
                    kRoomInside.y_max + c.z_d, kRoomInside.z_min - c.z_d, kRoomInside.z_max + c.z_d};
    EXPECT_TRUE(grown.contains(c.near) && grown.contains(mid)) << "cell " << i << " outside the monitored space";
    EXPECT_FALSE(inside(cabinet, c.near, -c.z_d)) << "cell " << i << " starts inside the cabinet";
  }
  // Every point the cabinet hides (with 4 cm around it hidden too: not at the shadow's edge) lies within Z_d of a cell.
  std::mt19937_64 rng(32);
  std::uniform_real_distribution<double> X(-2.9, 2.9), Z(0.02, 2.9);
  int hidden = 0;
  for (int k = 0; k < 20000 && hidden < 400; ++k) {
    const ur::Vec3 p{X(rng), X(rng), Z(rng)};
    double zc = 0;
    if (!in_view(s, p, zc) || inside(cabinet, p, 0.04)) continue;
    bool deep = true;
    for (int a = 0; a < 3 && deep; ++a)
      for (double e : {-0.04, 0.04}) {
        ur::Vec3 q = p;
        q[a] += e;
        if (!segment_hits(cam, q, cabinet, 0) || q[2] < 0) deep = false;
      }
    if (!deep) continue;
    ++hidden;
    double best = INFINITY, slack = 0;
    for (const auto& c : cells) {
      const double d = point_segment(p, c.near, c.far);
      if (d - c.z_d < best - slack) {
        best = d;
        slack = c.z_d;
      }
    }
    EXPECT_LE(best, slack) << "hidden point (" << p[0] << ", " << p[1] << ", " << p[2] << ") not covered by any cell";
  }
  EXPECT_GT(hidden, 100);
  // The setup report and the per-frame decision with the arm alone: the nearest cell by the segment-capsule distance,
  // v_max from the formula; the ground truth (sampled hidden points) is never nearer than it by more than its Z_d.
  const ur::Vec6 q{0.0, -1.4, 1.3, -1.5, -1.57, 0};
  const UnobservedReport rep = m.unobserved_report(q);
  std::printf("%s\n", rep.text);
  ASSERT_EQ(rep.cells, static_cast<int>(cells.size()));
  const auto caps = ur::link_capsules(ur::arm(ur::Model::UR10), q);
  double brute = INFINITY, brute_zd = 0;
  for (const auto& c : cells)
    for (const auto& cap : caps) {
      const double d = ur::distance_between_capsules(ur::Capsule{c.near, c.far, 0}, cap);
      if (d - c.z_d < brute - brute_zd) {
        brute = d;
        brute_zd = c.z_d;
      }
    }
  EXPECT_NEAR(rep.distance_to_arm, brute, 1e-6);
  EXPECT_NEAR(rep.sensor_uncertainty, brute_zd, 1e-9);
  const Separation& sep = m.separation();
  EXPECT_DOUBLE_EQ(rep.max_speed, sep.max_speed(rep.distance_to_arm, rep.sensor_uncertainty));
  EXPECT_DOUBLE_EQ(rep.protective_distance, sep.protective_distance(cfg.separation.robot_max_speed, rep.sensor_uncertainty, rep.distance_to_arm));
  EXPECT_EQ(rep.within_protective, rep.distance_to_arm <= rep.protective_distance);
  std::uniform_real_distribution<double> Y(-0.8, 1.6);
  double truth = INFINITY;
  for (int k = 0; k < 200000; ++k) {
    const ur::Vec3 p{Y(rng), Y(rng) - 0.4, 0.02 + 1.2 * (Y(rng) + 0.8) / 2.4};
    double zc = 0;
    if (!in_view(s, p, zc) || inside(cabinet, p) || !segment_hits(cam, p, cabinet, 0)) continue;
    for (const auto& cap : caps) truth = std::min(truth, point_segment(p, cap.a, cap.b) - cap.radius);
  }
  ASSERT_LT(truth, 3.0);
  EXPECT_LE(rep.distance_to_arm - rep.sensor_uncertainty, truth + 0.005) << "the monitor is farther than the ground truth";
  EXPECT_GE(rep.distance_to_arm + 0.15, truth) << "the shadow is much nearer than the ground truth";
  s.robot.q = q;
  const auto img = r.render(s, 0, 33, 1);
  DepthImageView v;
  v.data = img.data();
  v.seq = 1;
  v.stamp_ns = 0;
  const SafetyResult& res = m.process(v, at(q, 0), 0);
  EXPECT_TRUE(res.closest_unobserved) << res.reason_text;
  EXPECT_NEAR(res.min_distance, rep.distance_to_arm, 1e-9) << res.reason_text;
  EXPECT_DOUBLE_EQ(res.max_speed, sep.max_speed(res.min_distance, res.sensor_uncertainty));
  EXPECT_EQ(res.reason, rep.max_speed < cfg.separation.robot_max_speed ? Reason::Unobserved : Reason::Clear) << res.reason_text;
  EXPECT_EQ(res.unobserved_cells, rep.cells);
}

TEST(Unobserved, APersonWhollyHiddenBehindAPillarIsNotMissed) {
  scene::Scene s = workcell();
  const scene::Box pillar{{1.65, 0.75, 0.0}, {2.1, 1.2, 3.0}};   // floor to ceiling (the safety4 measurement's)
  s.boxes = {pillar};
  s.robot.q = {0.0, -1.5708, 1.5708, -1.5708, -1.5708, 0};
  scene::Renderer r(s.sensor);
  MonitorConfig cfg = monitor_config(s);
  MonitorConfig cfg_none = cfg;
  cfg.monitored_space = kRoomInside;
  SafetyMonitor m(cfg), m_none(cfg_none);
  learn_background(m, r, s, 41);
  learn_background(m_none, r, s, 41);
  // A person standing in the pillar's shadow, on the line from the camera's foot through the pillar's centre.
  const ur::Vec3 cam = s.sensor.camera_to_base.p;
  const ur::Vec3 c{1.875, 0.975, 0};
  const double L = std::hypot(c[0] - cam[0], c[1] - cam[1]);
  const ur::Vec3 dir{(c[0] - cam[0]) / L, (c[1] - cam[1]) / L, 0};
  scene::Person p;
  p.path = {{c[0] + 0.55 * dir[0], c[1] + 0.55 * dir[1], 0}, {c[0] + 0.56 * dir[0], c[1] + 0.56 * dir[1], 0}};
  p.height = 1.7;
  p.torso_radius = 0.15;
  const double t = 3;
  const auto empty = r.render(s, t, 42, 1);
  s.people = {p};
  const auto with = r.render(s, t, 42, 1);
  ASSERT_EQ(empty, with) << "the person must be wholly hidden behind the pillar for this test";
  const double truth = true_distance(s, t, 0);
  DepthImageView v;
  v.data = with.data();
  v.seq = 1;
  v.stamp_ns = ns(t);
  const SafetyResult none = m_none.process(v, at(s.robot.q, t), ns(t));
  const SafetyResult& res = m.process(v, at(s.robot.q, t), ns(t));
  std::printf("wholly hidden person, true separation %.3f m: without monitored_space \"%s\"; with: \"%s\"\n", truth, none.reason_text,
              res.reason_text);
  EXPECT_FALSE(none.min_distance < INFINITY) << "without monitored_space the hidden person was seen: nothing tested";
  EXPECT_TRUE(res.closest_unobserved) << res.reason_text;
  EXPECT_EQ(res.reason, Reason::Unobserved) << res.reason_text;
  EXPECT_LE(res.min_distance - res.sensor_uncertainty, truth + 1e-3) << res.reason_text;
  EXPECT_LT(res.max_speed, none.max_speed);
  EXPECT_NE(std::string(res.reason_text).find("unobserved space"), std::string::npos) << res.reason_text;
}

TEST(Unobserved, ABadMonitoredSpaceIsRefusedNamingTheField) {
  MonitorConfig cfg = monitor_config(workcell());
  cfg.monitored_space = {1, 0, -1, 1, 0, 2};
  try {
    SafetyMonitor m(cfg);
    FAIL() << "accepted x_max < x_min";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("monitored_space.x_max"), std::string::npos) << e.what();
  }
  cfg.monitored_space = {-1, 1, -1, 1, 0, NAN};
  EXPECT_THROW(SafetyMonitor{cfg}, std::invalid_argument);
  cfg.monitored_space = {};
  EXPECT_NO_THROW(SafetyMonitor{cfg});   // all 0: not watched
}

#include <pbd/scene/scene_file.hpp>

// The setup report for the lab's scenes with the monitored space inside their walls, the background learned at the
// closed-loop test's poses (home and the base swept by +-0.6 rad): printed (the README quotes it) and asserted for
// what the closed-loop tests rely on — the walk-in's corner table and the cabinet leave the arm free at home, the
// floor-to-ceiling pillar's shadow reaches the arm (the monitor keeps it stopped and says so).
TEST(Unobserved, TheLabScenesSetupReports) {
  struct Case {
    const char* file;
    bool within;
  };
  for (const Case& k : {Case{"walk_in.yaml", false}, Case{"occluded_walk_in.yaml", true}, Case{"pillar_walk_in.yaml", true}}) {
    SCOPED_TRACE(k.file);
    const scene::SceneFile f = scene::load_scene_file(std::string(PBD_SOURCE_DIR) + "/config/scenes/" + k.file);
    scene::Scene s = f.scene;
    s.people.clear();
    scene::Renderer r(s.sensor);
    MonitorConfig cfg = monitor_config(s);
    cfg.monitored_space = {s.room.min[0] + 0.05, s.room.max[0] - 0.05, s.room.min[1] + 0.05, s.room.max[1] - 0.05, s.room.min[2],
                           s.room.max[2] - 0.05};
    SafetyMonitor m(cfg);
    const ur::Vec6 home = s.robot.q;
    std::vector<std::uint16_t> img(kDepthPixels);
    int n = 0;
    for (const ur::Vec6& dq : {ur::Vec6{0.6, 0.3, -0.3, 0, 0, 0}, ur::Vec6{-0.6, -0.2, 0.3, 0, 0, 0}, ur::Vec6{}}) {
      for (int i = 0; i < 6; ++i) s.robot.q[i] = home[i] + dq[i];
      r.render(s, 0, 51, ++n, img.data());
      DepthImageView v;
      v.data = img.data();
      m.add_background_frame(v, at(s.robot.q, 0));
    }
    m.finish_background();
    const UnobservedReport rep = m.unobserved_report(home);
    std::printf("%s: %s\n", k.file, rep.text);
    EXPECT_EQ(rep.within_protective, k.within) << rep.text;
  }
}

// Why the arm's own shadow is not counted (measured): the space hidden behind the self-filtered arm points begins at
// the arm's surface, so beyond the self-filter volume (capsule + self_filter_margin + noise) its nearest point is a few
// centimetres from the arm, below C: counted, it would make v_max 0 — the arm would stop itself at every pose. Over 12
// seeded random poses, with the room as the monitored space: the nearest point of the arm's shadow outside the
// self-filter volume (sampled at 1 cm along the ray of every other arm pixel, up to the background or the box's exit)
// is asserted below C at every pose, and v_max there 0.
TEST(Unobserved, TheArmsOwnShadowWouldStopTheArmAtEveryPose) {
  scene::Scene s = workcell();
  scene::Renderer r(s.sensor);
  MonitorConfig cfg = monitor_config(s);
  cfg.monitored_space = kRoomInside;
  SafetyMonitor m(cfg);
  learn_background(m, r, s, 61);
  const auto& T = s.sensor.camera_to_base;
  const ur::Arm& arm = ur::arm(ur::Model::UR10);
  std::mt19937_64 rng(62);
  double worst = 0;
  for (int k = 0; k < 12; ++k) {
    s.robot.q = random_pose(rng);
    const auto img = r.render(s, 0, 63, k + 1);
    scene::Scene hidden = s;
    hidden.robot.visible = false;
    const auto bg = r.render(hidden, 0, 63, k + 1);
    DepthImageView v;
    v.data = img.data();
    v.seq = k + 1;
    v.stamp_ns = ns(k * kPeriod);
    m.process(v, at(s.robot.q, k * kPeriod), ns(k * kPeriod));
    const auto& labels = m.last_labels();
    const auto caps = ur::link_capsules(arm, s.robot.q);
    double nearest = INFINITY;
    int arm_px = 0;
    for (int px = 0; px < kDepthPixels; px += 2) {
      if (labels[px] != 2) continue;
      ++arm_px;
      const double za = raw_to_metres(img[px]), zb = raw_to_metres(bg[px]);
      const int u = px % kDepthWidth, w = px / kDepthWidth;
      const double rx = (u - cfg.intrinsics.cx) / cfg.intrinsics.fx, ry = (w - cfg.intrinsics.cy) / cfg.intrinsics.fy;
      const ur::Vec3 d{T.R[0][0] * rx + T.R[0][1] * ry + T.R[0][2], T.R[1][0] * rx + T.R[1][1] * ry + T.R[1][2],
                       T.R[2][0] * rx + T.R[2][1] * ry + T.R[2][2]};
      const double margin = cfg.filter.self_filter_margin + cfg.filter.noise_sigmas * depth_noise_sigma(za);
      const double end = zb > 0 ? zb : cfg.filter.max_range;
      for (double z = za; z < end; z += 0.01) {
        const ur::Vec3 p{T.p[0] + z * d[0], T.p[1] + z * d[1], T.p[2] + z * d[2]};
        if (!kRoomInside.contains(p)) break;
        double dist = INFINITY;
        for (const auto& c : caps) dist = std::min(dist, point_segment(p, c.a, c.b) - c.radius);
        if (dist <= margin) continue;   // inside the self-filter volume: the arm
        nearest = std::min(nearest, dist);
        break;   // the ray's first point outside is its nearest to the arm (within 1 cm)
      }
    }
    ASSERT_GT(arm_px, 100) << "pose " << k << ": the arm is not in view";
    std::printf("pose %d: %d arm pixels (every other), the arm's shadow outside the self-filter volume begins %.3f m from the arm\n",
                k, arm_px, nearest);
    EXPECT_LT(nearest, cfg.separation.intrusion_distance) << "pose " << k;
    EXPECT_EQ(m.separation().max_speed(nearest, cfg.sensor.calibration_residual), 0.0) << "pose " << k;
    worst = std::max(worst, nearest);
  }
  std::printf("the arm's own shadow, counted, would begin at most %.3f m from the arm (C = %.2f m): v_max 0 at every pose\n", worst,
              cfg.separation.intrusion_distance);
}
