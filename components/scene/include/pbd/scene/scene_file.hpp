// pbd::scene — a synthetic scene described in YAML (the input of `pbd scene` and of the `scene_camera` component).
//
//   seed: 7                  # noise seed (every frame deterministic in seed and frame index)
//   rate_hz: 30              # frame rate [Hz]
//   duration_s: 10           # length of a written dump / a published stream [s]
//   camera_id: kinect        # DepthFrame.camera_id
//   room: { min: [-3, -3, 0], max: [3, 3, 3] }          # [m], base frame; min z is the floor
//   boxes: [ { min: [1, -2, 0], max: [1.6, -1.2, 0.9] } ]  # furniture [m]
//   camera: { eye: [2.6, 1.8, 2.5], target: [-0.3, -0.1, 0.5] }   # or { pose: [x, y, z, rx, ry, rz] } (camera-to-base)
//   intrinsics: { fx: 594.21, fy: 591.04, cx: 339.5, cy: 242.7 }  # [px] (optional)
//   sensor: { min_range: 0.5, max_range: 8, noise: 1.4e-3, dropout: 0.002, shadows: true }
//   robot: { model: ur10, q: [0, -1.57, 1.57, -1.57, -1.57, 0], visible: true, tool_radius: 0, tcp: [0, 0, 0, 0, 0, 0] }
//   people:
//     - { path: [[3.5, -1, 0], [1.0, 0, 0], [3.5, 1, 0]], speed: 1.2, start_time: 2, height: 1.75,
//         reach: [0.8, 0, 1.0] }   # reach: the right arm reaches toward this point (optional)
//
// Unknown keys, wrong kinds, wrong lengths and out-of-range values throw std::runtime_error
// "FILE:LINE: key `people[0].speed`: ..." naming the value and the limit.
#pragma once

#include <pbd/scene/scene.hpp>

#include <cstdint>
#include <string>

namespace pbd::scene {

struct SceneFile {
  Scene scene;                 ///< room, boxes, robot, people, sensor (camera pose, intrinsics, noise)
  std::uint64_t seed = 1;      ///< noise seed
  double rate_hz = 30.0;       ///< frames per second [Hz], (0, 100]
  double duration_s = 10.0;    ///< length of a dump / a published stream [s], > 0
  std::string camera_id = "kinect";
  std::string source;          ///< the file it came from ("" for a string)
};

/// Reads a scene file. Throws std::runtime_error naming the file, line and key.
SceneFile load_scene_file(const std::string& path);
/// The same from YAML text; `name` stands for the file in messages.
SceneFile parse_scene(const std::string& yaml, const std::string& name = "<scene>");

/// The camera-to-base transform as a pose [x, y, z, rx, ry, rz] (m, rotation vector rad): what the safety
/// monitor's `camera_pose` parameter takes.
ur::Vec6 camera_pose(const Scene& scene) noexcept;

}  // namespace pbd::scene
