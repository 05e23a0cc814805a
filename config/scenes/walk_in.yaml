# A person walks into the UR10's workcell, past the arm at 0.8 m from its base, and out again (issue 10 item 2).
# Used by config/compositions/sim_lab_safety.yaml (scene_camera) and `pbd scene`:
#   pbd scene config/scenes/walk_in.yaml -o walk_in_dump          # a fakenect dump folder
#   fakenect walk_in_dump pbd launch my_kinect.yaml                # replayed through libfreenect by kinect_camera
#   pbd scene config/scenes/walk_in.yaml --publish                 # frames on kinect/depth
#   pbd scene config/scenes/walk_in.yaml --camera-pose             # the safety_monitor's camera_pose
# Units: metres, seconds, radians; the robot's base frame (z up, the floor at z = 0).
seed: 7
rate_hz: 30
duration_s: 12
camera_id: kinect
room: { min: [-3, -3, 0], max: [3, 3, 3] }
boxes:
  - { min: [-1.5, 1.8, 0], max: [-0.7, 2.6, 0.9] }        # a table in a corner
camera: { eye: [2.6, 1.8, 2.5], target: [-0.3, -0.1, 0.5] }  # a Kinect high in a corner looking down at the arm
sensor: { min_range: 0.5, max_range: 8, noise: 1.4e-3, dropout: 0.002, shadows: true }
robot: { model: ur10, q: [0, -1.5708, 1.5708, -1.5708, -1.5708, 0] }
people:
  # Outside the room (behind the wall at x = 3) until start_time, then in through a door, along the arm at 0.8 m
  # from its base, and out again at 1.2 m/s. start_time 29 s: in sim_lab_safety.yaml the monitor has learned the
  # background by 10 s (nobody in view until then) and the lab runner executes from its new starts at about 25-45 s.
  - path: [[3.4, -1.4, 0], [2.4, -1.4, 0], [0.8, -0.6, 0], [0.8, 0.2, 0], [2.4, 0.9, 0], [3.4, 0.9, 0]]
    speed: 1.2
    start_time: 29.0
    height: 1.75
