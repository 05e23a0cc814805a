# The simulated lab with the Kinect safety layer (issue 10): sim_lab.yaml (taught, learned, executed from new starts,
# the report, exit 0) plus
#   camera   scene_camera: renders config/scenes/walk_in.yaml at 30 Hz on the simulator's clock (lockstep), the arm
#            at the joints of robot/state, a person walking in toward the arm during the executions and out again
#   safety   safety_monitor in its own process: kinect/depth + robot/state -> safety/status (speed scale, zone);
#            the executor runs with safety_required (a missing status stops it, a sensor fault latches it)
# A Kinect over DDS is not a safety-rated sensor: this is NOT a conforming ISO/TS 15066 (ISO 10218-2:2025)
# speed-and-separation function, but an additional layer following its formula, above the robot's own safety
# functions and the bridge's command horizon.
#
#   tools/run config/compositions/sim_lab_safety.yaml        (= pbd launch config/compositions/sim_lab_safety.yaml)
# With a real Kinect, replace the camera process's component by { type: kinect_camera } (or run it under
# `fakenect DUMP_DIR` with a dump written by `pbd scene`); calibration: camera_pose and calibration_residual.
# The monitor learns the background from its first 300 frames (10 s, while the teacher moves the arm: nobody in view).
#
name: sim_lab_safety
dds:
  domain: ${PBD_LAB_DOMAIN:-0}
  discovery: ${PBD_LAB_DISCOVERY:-multicast}
  lease_announcement_s: 0.5
machines:
  robot_pc: { address: ${PBD_ROBOT_PC:-127.0.0.1} }
  lab_pc: { address: ${PBD_LAB_PC:-127.0.0.1} }
processes:
  - name: controller
    machine: robot_pc
    restart: never
    components:
      - type: ursim
        name: ursim
        params: { robot_id: ur10, model: ur10, address: 127.0.0.1, port_base: ${PBD_LAB_PORT_BASE:-0}, speed: 4.0, wait_for_commands: true,
                  command_timeout_s: 0.2, clock: lockstep, clock_timeout_s: 2.0, ground_truth_every: 0 }
  - name: control
    machine: robot_pc
    restart: never
    clock: topic
    components:
      - type: ur10_bridge
        name: bridge
        params: { robot_id: ur10, model: ur10, host: 127.0.0.1, port_base: ${PBD_LAB_PORT_BASE:-0}, frequency: 125, connect_timeout_s: 10,
                  max_linear_speed: 0.3, linear_acceleration: 1.0 }
      - type: ds_policy_executor
        name: executor
        params: { robot_id: ur10, max_linear_speed: 0.25, max_linear_acceleration: 0.5, converged_tolerance: 0.0005,
                  max_state_age_s: 0.1, horizon_s: 0.1, safety_required: true, max_safety_age_s: 0.2 }
  - name: teach
    machine: lab_pc
    restart: never
    clock: topic
    components:
      - type: scripted_teacher
        name: teacher
        params: { robot_id: ur10, dataset: arc, demos: 5, seed: 7 }
      - type: demo_recorder
        name: recorder
        params: { robot_id: ur10, dataset: arc, dataset_dir: sim_lab_safety_output/datasets, segmentation: manual,
                  expected_rate_hz: 125 }
  - name: learn
    machine: lab_pc
    restart: never
    clock: topic
    components:
      - type: preprocessor
        name: preprocessor
        params: { trim_speed: 0.02, min_demos: 3 }
      - type: trainer
        name: trainer
        params: { objective: mse, stability: parametrised, k: 3, threads: 1, model_dir: sim_lab_safety_output/models }
  - name: lab
    machine: lab_pc
    restart: never
    ends_launch: true
    clock: topic
    components:
      - type: lab_runner
        name: runner
        params: { robot_id: ur10, report_dir: sim_lab_safety_output, exit_when_done: true }
  - name: camera
    machine: lab_pc
    restart: never
    clock: topic
    components:
      - type: scene_camera
        name: camera
        params: { scene: config/scenes/walk_in.yaml, robot_id: ur10, joints: robot_state }
  - name: safety
    machine: lab_pc
    restart: never
    clock: topic
    components:
      - type: safety_monitor
        name: monitor
        # camera_pose: `pbd scene config/scenes/walk_in.yaml --camera-pose` (a real lab: the calibration's result)
        params: { robot_id: ur10, camera_pose: [2.6, 1.8, 2.5, -1.127935, -2.087453, 1.205693], calibration_residual: 0.01,
                  max_range: 8.0, robot_max_speed: 0.25, deceleration: 0.5, background_frames: 300,
                  robot_state_max_age_s: 0.2, processing_deadline_s: 0.1,
                  # the room of walk_in.yaml inside its walls and ceiling (5 cm), from the floor: the space the camera
                  # cannot see behind its furniture counts as occupied (the corner table's shadow: 1.9 m from the arm)
                  monitored_space: [-2.95, 2.95, -2.95, 2.95, 0.0, 2.95] }
