// pbd::scene — synthetic Kinect v1 depth scenes of the UR10 workcell (no DDS).
//
// A room (an axis-aligned box in the robot's base frame, floor = room.min z), optional boxes (furniture),
// the robot as its link capsules at given joint positions, and people (capsule bodies: two legs, torso,
// head, two arms) walking along polyline paths at known speeds, optionally reaching toward a point.
// Rendered to 640x480 raw 11-bit disparity with the facts page's intrinsics and conversion
// (z = 1 / (d * -0.0030711016 + 3.3309495161)), Gaussian depth noise of sigma = 1.4e-3 z^2, and invalid
// pixels (kNoReading = 2047) where a Kinect has none: nearer than min_range or beyond max_range, in the
// IR projector's shadow beside near objects (baseline 7.5 cm), and random dropouts. Every frame is
// deterministic in (seed, frame index): the noise of a pixel is a hash of the three, so frames can be
// rendered in any order.
#pragma once

#include <pbd/safety/depth.hpp>
#include <pbd/ur/kinematics.hpp>

#include <array>
#include <cstdint>
#include <vector>

namespace pbd::scene {

using ur::Capsule;
using ur::Vec3;

struct Room {
  Vec3 min{-3.0, -3.0, 0.0};   ///< [m], base frame; min z is the floor
  Vec3 max{3.0, 3.0, 3.0};
};

struct Box {
  Vec3 min{};
  Vec3 max{};
};

struct Robot {
  ur::Model model = ur::Model::UR10;
  ur::Vec6 q{0, -1.5707963267948966, 1.5707963267948966, -1.5707963267948966, -1.5707963267948966, 0};
  bool visible = true;
  ur::Vec6 tcp{};            ///< tool offset (flange frame) [m, rad]
  double tool_radius = 0;    ///< > 0: a tool capsule flange -> TCP
};

/// A person: walks along `path` (points on the floor: their z is the floor height) at `speed` from
/// `start_time`, and stands still at the last point. Faces the walking direction (+x for a single point).
struct Person {
  std::vector<Vec3> path;      ///< at least one point [m]
  double speed = 1.0;          ///< [m/s] along the path
  double start_time = 0;       ///< [s] before: at the first point
  double height = 1.75;        ///< [m]
  double torso_radius = 0.16;  ///< [m]
  double limb_radius = 0.06;   ///< arms [m]; legs are 1.25x
  bool reaching = false;       ///< the right arm reaches toward reach_target (up to its length)
  Vec3 reach_target{};
  double arm_length = 0.65;    ///< shoulder to fingertip [m]
};

inline constexpr int kPersonParts = 6;   ///< left leg, right leg, torso, head (a sphere), left arm, right arm
/// The person's body at time t as capsules (base frame).
std::array<Capsule, kPersonParts> person_capsules(const Person& person, double t) noexcept;
/// Position on the floor at time t and the walking velocity there [m, m/s].
Vec3 person_position(const Person& person, double t) noexcept;
Vec3 person_velocity(const Person& person, double t) noexcept;

/// The Kinect's depth-image formation (what the facts page describes).
struct SensorModel {
  safety::Intrinsics intrinsics{};
  int width = safety::kDepthWidth;
  int height = safety::kDepthHeight;
  ur::Transform camera_to_base{};   ///< optical frame (x right, y down, z forward) in the base frame
  double min_range = 0.5;           ///< nearer: no reading [m]
  double max_range = 5.0;           ///< farther: no reading [m]
  double noise_coefficient = 1.4e-3;   ///< sigma = this * z^2 [m]; 0: noise-free
  double dropout = 0.002;           ///< probability of a random invalid pixel
  bool shadows = true;              ///< IR projector shadows
  double baseline = 0.075;          ///< projector offset along the camera's +x [m]
};

struct Scene {
  Room room{};
  std::vector<Box> boxes;
  Robot robot{};
  std::vector<Person> people;
  std::vector<Capsule> objects;   ///< further shapes as they are at the frame's time (a == b: a sphere), e.g. a marker
  SensorModel sensor{};
};

/// A camera pose looking from `eye` at `target` (base frame), image "up" toward +z.
ur::Transform look_at(const Vec3& eye, const Vec3& target) noexcept;

/// Everything the scene contains as capsules at time t (robot links (+ tool) first, then people, then objects).
std::vector<Capsule> scene_capsules(const Scene& scene, double t, bool robot = true, bool people = true);

/// Renders frames of one sensor. Construction precomputes the pixel rays (setup, allocates); render()
/// allocates nothing once warm (its scratch buffers keep their size).
class Renderer {
 public:
  explicit Renderer(const SensorModel& sensor);
  const SensorModel& sensor() const noexcept { return sensor_; }

  /// Renders the scene at time t into `raw` (width*height raw disparity values). `true_depth`
  /// (optional, width*height): the noise-free depth [m] before invalidation (0: nothing hit).
  void render(const Scene& scene, double t, std::uint64_t seed, std::uint64_t frame_index, std::uint16_t* raw,
              float* true_depth = nullptr);
  /// The same into a new vector.
  std::vector<std::uint16_t> render(const Scene& scene, double t, std::uint64_t seed, std::uint64_t frame_index);

 private:
  void cast_capsule(const Capsule& c);
  void cast_box(const Box& b);
  SensorModel sensor_;
  ur::Transform base_to_camera_{};
  std::vector<float> dir_;      // 3 per pixel: R * (x, y, 1), base frame
  std::vector<float> zbuf_;     // depth along the optical axis [m]
  std::vector<std::uint8_t> shadow_;
  std::vector<Capsule> caps_;
};

}  // namespace pbd::scene
