# Vision-based demonstration capture: a person draws a shape with a hand-held ball in front of the Kinect; the
# ball is tracked in depth, mapped to the robot's base frame with the calibrated camera_pose (pbd calibrate camera)
# and published on demos/raw exactly as the demo recorder publishes the robot's TCP, so the same preprocessor and
# trainer learn a stable model from it (models/ds, vision_demo_output/models/drawn.yaml).
#
#   camera    hand_scene_camera: a synthetic Kinect (pbd::scene) watching the person draw 4 takes (30 Hz); with a
#             real Kinect: the kinect_camera component instead, and camera_pose from `pbd calibrate camera
#             --write THIS_FILE --component capture`
#   capture   vision_demo_capture: background of the first frames, the ball found among the foreground, motion
#             segmentation (onset / stillness) like demo_recorder; asks for training after 3 demonstrations (a
#             take refused, e.g. the ball lost for longer than max_gap_s, is made up by the 4th)
#   learn     preprocessor + trainer
#
# camera_pose below is the synthetic camera's pose (look_at from (-0.6, -0.7, 1.3) toward (0.8, 0.1, 0.45)).
#   pbd launch config/compositions/vision_demo.yaml --duration 30
name: vision_demo
dds:
  domain: ${PBD_VISION_DOMAIN:-0}
  transport: { shm_segment_bytes: 16777216 }
processes:
  - name: camera
    restart: never
    components:
      - type: hand_scene_camera
        name: camera
        params: { camera_id: kinect, rate_hz: 30, takes: 4, seed: 1 }
  - name: capture
    restart: never
    components:
      - type: vision_demo_capture
        name: capture
        params: { camera_id: kinect, dataset: drawn, dataset_dir: vision_demo_output/datasets, train_after: 3,
                  camera_pose: [-0.600000, -0.700000, 1.300000, -1.833776, 1.064181, -0.642008] }
  - name: learn
    restart: never
    components:
      - type: preprocessor
        name: preprocessor
        params: { trim_speed: 0.02, min_demos: 3 }
      - type: trainer
        name: trainer
        params: { objective: mse, stability: parametrised, k: 2, threads: 1, model_dir: vision_demo_output/models }
