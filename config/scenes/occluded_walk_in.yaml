# A person walks into the UR10's workcell behind a cabinet: along the arm at 0.75 m from its base, with the cabinet
# between them and the Kinect, so that their legs and hips are hidden (about 44 % of the pixels they would cover
# without the cabinet) while they are closest to the arm, then out again (issue 10: an occluded person still counts).
# The closed-loop test tests/safety/test_safety_lab.cpp (SafetyLab.APersonPartlyHiddenBehindACabinet...) runs it with
# the simulated arm in lockstep; the cabinet is furniture (part of the learned background).
#   pbd scene config/scenes/occluded_walk_in.yaml -o occluded_dump                # a fakenect dump folder
#   pbd scene config/scenes/occluded_walk_in.yaml --background -o empty_dump      # the empty workcell (background_dump)
#   pbd scene config/scenes/occluded_walk_in.yaml --camera-pose                   # the safety_monitor's camera_pose
# Units: metres, seconds, radians; the robot's base frame (z up, the floor at z = 0).
seed: 11
rate_hz: 30
duration_s: 20
camera_id: kinect
room: { min: [-3, -3, 0], max: [3, 3, 3] }
boxes:
  - { min: [1.05, -0.5, 0], max: [1.35, 0.6, 1.2] }       # a cabinet, 1.2 m high, between the Kinect and the path
camera: { eye: [2.6, 1.8, 2.5], target: [-0.3, -0.1, 0.5] }  # the Kinect high in a corner (as in walk_in.yaml)
sensor: { min_range: 0.5, max_range: 8, noise: 1.4e-3, dropout: 0.002, shadows: true }
robot: { model: ur10, q: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0] }
people:
  # Outside the room (behind the wall at x = 3) until start_time, then in, behind the cabinet along the arm at 0.75 m
  # from its base, and out again clear of the cabinet, at 1.2 m/s.
  - path: [[3.4, -1.4, 0], [2.4, -1.4, 0], [0.75, -0.8, 0], [0.75, 0.9, 0], [2.4, 1.2, 0], [3.4, 1.2, 0]]
    speed: 1.2
    start_time: 12.0
    height: 1.75
