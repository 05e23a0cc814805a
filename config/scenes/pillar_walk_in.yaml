# A person walks into the UR10's workcell wholly hidden behind a floor-to-ceiling pillar for about 1.9 s, past the arm
# at 0.8 m from its base (the walk_in.yaml path), and out again (issue 10: space the camera cannot see counts as
# occupied). The pillar is furniture (part of the learned background); its shadow, seen from the Kinect high in the
# corner, reaches the arm's base at floor level, so with a monitored_space the monitor keeps the arm stopped and
# says so ("unobserved space behind furniture"), and its setup report warns: move the camera. Without a
# monitored_space the person is "nobody seen" while hidden (0.46 m from the arm at closest).
# The closed-loop test tests/safety/test_safety_lab.cpp (SafetyLab.APillarsShadow...) runs it with the simulated arm
# in lockstep.
#   pbd scene config/scenes/pillar_walk_in.yaml -o pillar_dump                  # a fakenect dump folder
#   pbd scene config/scenes/pillar_walk_in.yaml --background -o empty_dump      # the empty workcell (background_dump)
#   pbd scene config/scenes/pillar_walk_in.yaml --camera-pose                   # the safety_monitor's camera_pose
# Units: metres, seconds, radians; the robot's base frame (z up, the floor at z = 0).
seed: 13
rate_hz: 30
duration_s: 20
camera_id: kinect
room: { min: [-3, -3, 0], max: [3, 3, 3] }
boxes:
  - { min: [1.65, 0.75, 0], max: [2.1, 1.2, 3] }          # a pillar, 0.45 x 0.45 m, floor to ceiling
camera: { eye: [2.6, 1.8, 2.5], target: [-0.3, -0.1, 0.5] }  # the Kinect high in a corner (as in walk_in.yaml)
sensor: { min_range: 0.5, max_range: 8, noise: 1.4e-3, dropout: 0.002, shadows: true }
robot: { model: ur10, q: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0] }
people:
  # Outside the room (behind the wall at x = 3) until start_time, then in along the walk_in.yaml path at 1.2 m/s.
  - path: [[3.4, -1.4, 0], [2.4, -1.4, 0], [0.8, -0.6, 0], [0.8, 0.2, 0], [2.4, 0.9, 0], [3.4, 0.9, 0]]
    speed: 1.2
    start_time: 12.0
    height: 1.75
