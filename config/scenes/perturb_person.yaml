# The two person scenarios of the recovery table (issue 10 item 6), for config/compositions/sim_lab_perturb_safety.yaml:
# the same workcell, camera and sensor as walk_in.yaml, and two people who wait outside the room (behind the wall at
# x = 3, out of view) until the perturbation injector's PERSON entry of their name (the scene_camera's
# person_triggers: [person_walk_in, person_reach]); start_time then counts from that moment.
#   0  person_walk_in: in through the door at 1.6 m/s (ISO 13855's walking speed), past the arm at 0.8 m from its base,
#      and out again (a 3.8 s walk, about 3.3 s of it in the room)
#   1  person_reach: in at 1.2 m/s to 1.1 m beside the tool's side of the arm, the right arm reaching toward the tool,
#      and out again (a 5.7 s walk, about 5.0 s of it in the room)
# Units: metres, seconds, radians; the robot's base frame (z up, the floor at z = 0). `pbd scene FILE --camera-pose`
# prints the safety_monitor's camera_pose (the same as walk_in.yaml's).
seed: 11
rate_hz: 30
duration_s: 12
camera_id: kinect
room: { min: [-3, -3, 0], max: [3, 3, 3] }
boxes:
  - { min: [-1.5, 1.8, 0], max: [-0.7, 2.6, 0.9] }        # a table in a corner
camera: { eye: [2.6, 1.8, 2.5], target: [-0.3, -0.1, 0.5] }
sensor: { min_range: 0.5, max_range: 8, noise: 1.4e-3, dropout: 0.002, shadows: true }
robot: { model: ur10, q: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0] }
people:
  - path: [[3.4, -1.2, 0], [2.9, -1.2, 0], [0.8, -0.5, 0], [0.8, 0.2, 0], [2.9, 0.9, 0], [3.4, 0.9, 0]]
    speed: 1.6
    start_time: 0.0
    height: 1.75
  - path: [[3.4, -1.1, 0], [2.9, -1.1, 0], [0.1, -1.1, 0], [0.1, -1.3, 0], [2.9, -1.3, 0], [3.4, -1.3, 0]]
    speed: 1.2
    start_time: 0.0
    height: 1.8
    reach: [-0.6, -0.15, 0.6]
