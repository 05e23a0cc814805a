// pbd::vision — a synthetic scene of a person drawing a shape with a hand-held ball (pbd::scene; no DDS).
//
// The ground truth of the vision demo capture: a person stands across the table from the robot; in each
// take the ball appears at a start point, is held still, moves along a quadratic Bezier curve (start ->
// control -> the common end point, a minimum-jerk time law: speed 0 at both ends) and is held still at the
// end, then the hand is lowered out of view. The forearm is a capsule from the ball toward the person's
// shoulder. The Kinect looks at the workspace from behind the robot's base.
#pragma once

#include <pbd/scene/scene.hpp>

#include <vector>

namespace pbd::vision {

struct HandDrawing {
  int takes = 3;                       ///< demonstrations drawn
  ur::Vec3 end{0.65, 0.0, 0.35};       ///< common end point of every take (base frame) [m]
  ur::Vec3 start_offset{0.15, 0.32, 0.12};   ///< start of take 0 relative to `end` [m]
  ur::Vec3 start_step{0.04, -0.05, 0.03};    ///< added per take [m]
  ur::Vec3 control_offset{0.25, 0.05, 0.15}; ///< Bezier control point relative to `end` [m]
  double ball_radius = 0.04;           ///< [m]
  double forearm_radius = 0.035;       ///< [m]
  double lead_in_s = 0.6;              ///< hidden before the first take (the background) [s]
  double hold_start_s = 0.8;           ///< still at the start [s]
  double draw_s = 2.0;                 ///< drawing [s]
  double hold_end_s = 1.0;             ///< still at the end [s]
  double hidden_s = 0.6;               ///< out of view between takes [s]
};

struct HandState {
  bool visible = false;
  int take = -1;                       ///< -1: before the first / after the last
  bool drawing = false;                ///< on the curve (not holding)
  ur::Vec3 ball{};                     ///< centre [m], base frame
};

/// The ball at scene time t.
HandState hand_state(const HandDrawing& drawing, double t) noexcept;
/// The time the last take ends (hidden after it) [s].
double hand_duration(const HandDrawing& drawing) noexcept;
/// The point of take k's curve at phase s in [0, 1].
ur::Vec3 hand_curve(const HandDrawing& drawing, int take, double s) noexcept;

/// The room, a table, the person and the robot (parked), the sensor (noise and dropouts as the facts
/// page; `noise_coefficient` scales the depth noise) looking at the workspace.
scene::Scene hand_scene(const HandDrawing& drawing, double noise_coefficient = 1.4e-3);
/// Sets scene.objects to the ball and forearm at time t (nothing while hidden).
void place_hand(scene::Scene& scene, const HandDrawing& drawing, double t);

}  // namespace pbd::vision
