# The simulated lab with a perturbation schedule AND the Kinect safety layer (issue 10 item 6: the two person
# scenarios of the recovery table): config/compositions/sim_lab_perturb.yaml (taught, learned, executed in lockstep
# on the simulator's clock, the perturbation_injector applying a schedule per execution) plus, as in
# sim_lab_safety.yaml,
#   camera   scene_camera renders config/scenes/perturb_person.yaml at 30 Hz in lockstep, the arm at the joints of
#            robot/state; its people wait outside the room until the injector's PERSON entry of their name
#            (person_triggers), so a person walks in during exactly the execution the schedule says
#   safety   safety_monitor in its own process: kinect/depth + robot/state -> safety/status; the executor runs with
#            safety_required (the arm slows and is held while the person is near, and resumes by itself after the
#            dwell), and the injector reads safety/status for the minimum separation and the TCP speed when closest.
# A Kinect over DDS is not a safety-rated sensor: this is NOT a conforming ISO/TS 15066 (ISO 10218-2:2025)
# speed-and-separation function, but an additional layer following its formula.
# The default schedule is config/perturbations/recovery_person.yaml (baseline, walk in and out, reach toward the tool):
#   pbd recovery --composition config/compositions/sim_lab_perturb_safety.yaml --schedule config/perturbations/recovery_person.yaml
# Timing notes (speed 1, command_timeout_s 0.1, max_state_age_s 0.12) as in sim_lab_perturb.yaml; the monitor learns
# the background from its first 300 frames (10 s of teaching: nobody in view, the people wait behind the wall).
#
#   PBD_PERTURB_SCHEDULE=FILE  another schedule (default config/perturbations/recovery_person.yaml)
name: sim_lab_perturb_safety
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
        params: { robot_id: ur10, model: ur10, address: 127.0.0.1, port_base: ${PBD_LAB_PORT_BASE:-0}, speed: 1.0, wait_for_commands: true,
                  command_timeout_s: 0.1, clock: lockstep, clock_timeout_s: 2.0, ground_truth_every: 0 }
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
                  max_state_age_s: 0.12, horizon_s: 0.1, safety_required: true, max_safety_age_s: 0.2 }
        remap: { state: perturb/robot/state }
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
        params: { robot_id: ur10, dataset: arc, dataset_dir: sim_lab_perturb_safety_output/datasets, segmentation: manual,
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
        params: { objective: mse, stability: parametrised, k: 3, threads: 1, model_dir: sim_lab_perturb_safety_output/models }
  - name: lab
    machine: lab_pc
    restart: never
    ends_launch: true
    clock: topic
    components:
      - type: lab_runner
        name: runner
        params: { robot_id: ur10, report_dir: sim_lab_perturb_safety_output, exit_when_done: true, wait_for_restart_s: 5.0,
                  start_offsets: [0.05, -0.04, 0.0, 0.05, -0.04, 0.0, 0.05, -0.04, 0.0] }
  - name: perturb
    machine: lab_pc
    restart: never
    clock: topic
    components:
      - type: perturbation_injector
        name: injector
        params: { robot_id: ur10, schedule: "${PBD_PERTURB_SCHEDULE:-config/perturbations/recovery_person.yaml}",
                  relay_in: [robot/state], relay_out: [perturb/robot/state], report_dir: sim_lab_perturb_safety_output }
  - name: camera
    machine: lab_pc
    restart: never
    clock: topic
    components:
      - type: scene_camera
        name: camera
        params: { scene: config/scenes/perturb_person.yaml, robot_id: ur10, joints: robot_state,
                  person_triggers: [person_walk_in, person_reach] }
  - name: safety
    machine: lab_pc
    restart: never
    clock: topic
    components:
      - type: safety_monitor
        name: monitor
        # camera_pose: `pbd scene config/scenes/perturb_person.yaml --camera-pose`
        params: { robot_id: ur10, camera_pose: [2.6, 1.8, 2.5, -1.127935, -2.087453, 1.205693], calibration_residual: 0.01,
                  max_range: 8.0, robot_max_speed: 0.25, deceleration: 0.5, background_frames: 300,
                  robot_state_max_age_s: 0.2, processing_deadline_s: 0.1,
                  # the room of perturb_person.yaml inside its walls and ceiling (5 cm), from the floor: the space the camera
                  # cannot see behind its furniture counts as occupied (the corner table's shadow: 1.9 m from the arm)
                  monitored_space: [-2.95, 2.95, -2.95, 2.95, 0.0, 2.95] }
