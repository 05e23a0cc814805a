// pbd::vision — the synthetic hand-drawing scene (see hand_scene.hpp).
#include <pbd/vision/hand_scene.hpp>

#include <algorithm>
#include <cmath>

namespace pbd::vision {

namespace {
ur::Vec3 add(const ur::Vec3& a, const ur::Vec3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
ur::Vec3 scale(const ur::Vec3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double take_period(const HandDrawing& d) { return d.hold_start_s + d.draw_s + d.hold_end_s + d.hidden_s; }
}  // namespace

ur::Vec3 hand_curve(const HandDrawing& d, int take, double s) noexcept {
  s = std::clamp(s, 0.0, 1.0);
  const ur::Vec3 p0 = add(d.end, add(d.start_offset, scale(d.start_step, take)));
  const ur::Vec3 p1 = add(d.end, d.control_offset);
  const ur::Vec3& p2 = d.end;
  const double a = (1 - s) * (1 - s), b = 2 * (1 - s) * s, c = s * s;
  return add(add(scale(p0, a), scale(p1, b)), scale(p2, c));
}

double hand_duration(const HandDrawing& d) noexcept { return d.lead_in_s + d.takes * take_period(d); }

HandState hand_state(const HandDrawing& d, double t) noexcept {
  HandState h;
  const double T = take_period(d);
  const double rel = t - d.lead_in_s;
  if (rel < 0 || d.takes <= 0) return h;
  const int k = static_cast<int>(std::floor(rel / T));
  if (k >= d.takes) return h;
  const double u = rel - k * T;
  h.take = k;
  if (u >= d.hold_start_s + d.draw_s + d.hold_end_s) return h;   // hidden
  h.visible = true;
  double s = 0;
  if (u < d.hold_start_s) s = 0;
  else if (u < d.hold_start_s + d.draw_s) {
    const double x = (u - d.hold_start_s) / d.draw_s;
    s = x * x * x * (10 - 15 * x + 6 * x * x);   // minimum jerk
    h.drawing = true;
  } else {
    s = 1;
  }
  h.ball = hand_curve(d, k, s);
  return h;
}

scene::Scene hand_scene(const HandDrawing& d, double noise_coefficient) {
  (void)d;
  scene::Scene s;
  s.room.min = {-1.5, -2.0, 0.0};
  s.room.max = {3.5, 2.0, 2.8};
  s.boxes.push_back({{0.45, -0.6, 0.0}, {1.05, 0.6, 0.05}});   // a low platform in front of the robot
  s.robot.q = {3.14159, -2.2, 2.2, -1.57, -1.57, 0};            // parked, turned away from the table
  scene::Person p;
  p.path = {{1.55, 0.05, 0.0}};
  p.speed = 0;
  s.people.push_back(p);
  s.sensor.camera_to_base = scene::look_at({-0.6, -0.7, 1.3}, {0.8, 0.1, 0.45});
  s.sensor.noise_coefficient = noise_coefficient;
  return s;
}

void place_hand(scene::Scene& s, const HandDrawing& d, double t) {
  s.objects.clear();
  const HandState h = hand_state(d, t);
  if (!h.visible) return;
  s.objects.push_back({h.ball, h.ball, d.ball_radius});
  // forearm: from just behind the ball toward the person's right shoulder (1.55, -0.15, 1.4)
  const ur::Vec3 shoulder{1.50, -0.15, 1.40};
  ur::Vec3 dir{shoulder[0] - h.ball[0], shoulder[1] - h.ball[1], shoulder[2] - h.ball[2]};
  const double l = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
  dir = scale(dir, 1.0 / l);
  const ur::Vec3 wrist = add(h.ball, scale(dir, d.ball_radius + 0.02));
  const ur::Vec3 elbow = add(h.ball, scale(dir, std::min(l, 0.32)));
  s.objects.push_back({wrist, elbow, d.forearm_radius});
}

}  // namespace pbd::vision
