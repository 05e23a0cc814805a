# The simulated lab in joint space: sim_lab.yaml with the model learned on the demonstrations' joint positions
# (d = 6, rad) and executed with speedj (robot/cmd_joint_velocity) instead of speedl. The same teacher and recorder
# (demos/raw carries TCP positions, orientations and joints); what changes:
#
#   preprocessor  input: joints — the trajectory of each demo is its joint positions (frame "joints", units rad);
#                 max_end_distance in rad
#   trainer       a 6-D SEDS fit (K and the iteration cap chosen so it trains in a few seconds; docs/benchmarks.md)
#   executor      space: joint — refuses a model that is not in joint space (d, units, frame), speedj at a fraction of
#                 the joint speed limits, converged when ‖q − q*‖ ≤ converged_tolerance [rad]
#   lab_runner    reports the final error in joint terms (‖q − q*‖) and TCP terms (‖TCP − FK(q*)‖), plots the two
#                 joints that move most
#
# Output: sim_lab_joint_output/ in the working directory. Run: pbd launch config/compositions/sim_lab_joint.yaml
name: sim_lab_joint
dds:
  domain: 0
  discovery: multicast
  lease_announcement_s: 0.5
machines:
  local: { address: 127.0.0.1 }
processes:
  - name: controller
    machine: local
    restart: never
    components:
      - type: ursim
        name: ursim
        params: { robot_id: ur10, model: ur10, address: 127.0.0.1, port_base: 0, speed: 4.0, wait_for_commands: true,
                  command_timeout_s: 0.2, clock: lockstep, clock_timeout_s: 2.0, ground_truth_every: 0 }
  - name: control
    machine: local
    restart: never
    clock: topic
    components:
      - type: ur10_bridge
        name: bridge
        params: { robot_id: ur10, model: ur10, host: 127.0.0.1, frequency: 125, connect_timeout_s: 10,
                  max_linear_speed: 0.3, linear_acceleration: 1.0 }
      - type: ds_policy_executor
        name: executor
        params: { robot_id: ur10, space: joint, joint_speed_fraction: 0.2, max_joint_acceleration: 1.0,
                  converged_tolerance: 0.0003, max_state_age_s: 0.1, horizon_s: 0.1 }
  - name: teach
    machine: local
    restart: never
    clock: topic
    components:
      - type: scripted_teacher
        name: teacher
        params: { robot_id: ur10, dataset: arc, demos: 5, seed: 7 }
      - type: demo_recorder
        name: recorder
        params: { robot_id: ur10, dataset: arc, dataset_dir: sim_lab_joint_output/datasets, segmentation: manual,
                  expected_rate_hz: 125 }
  - name: learn
    machine: local
    restart: never
    clock: topic
    components:
      - type: preprocessor
        name: preprocessor
        params: { input: joints, trim_speed: 0.02, min_demos: 3, max_end_distance: 0.05 }
      - type: trainer
        name: trainer
        params: { objective: mse, stability: parametrised, k: 3, threads: 1, model_dir: sim_lab_joint_output/models }
  - name: lab
    machine: local
    restart: never
    ends_launch: true
    clock: topic
    components:
      - type: lab_runner
        name: runner
        params: { robot_id: ur10, report_dir: sim_lab_joint_output, exit_when_done: true }
