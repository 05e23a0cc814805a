# The simulated lab with a perturbation schedule (issue 10 items 5 and 6): sim_lab.yaml (taught, learned, run in lockstep
# on the simulator's clock) plus the `perturbation_injector`, which applies a schedule to the executions:
#   - pushes and force pushes of the simulated arm through the simulator's input (perturbation/events),
#     target jumps on task/target;
#   - delay, jitter, drop and stall of robot/state through a raw relay: the bridge writes robot/state, the relay
#     (process `perturb`) reads it and writes perturb/robot/state, and the executor's input is remapped to that topic;
#     the lab runner and the injector still see the robot's own robot/state;
#   - an entry expecting a stop gets the operator's restart (EXECUTOR_START) restart_after_s after the stop.
# The lab runner runs the same start `start_offsets` once per scenario (10 executions) and waits for a restart
# after a stop (wait_for_restart_s); the injector writes the recovery table (recovery.md, recovery.csv) in
# sim_lab_perturb_output/ when the lab ends. `pbd recovery` runs this file and prints the table.
# The simulator's command_timeout_s is 0.1 s here (0.2 in sim_lab.yaml): a dropped state leaves a step without a
# command, and the simulator waits that long before it steps on (so 20 % drops do not slow the run tenfold).
# The executor's staleness limit is 0.12 s here (0.1 in sim_lab.yaml): the onset of a delay leaves the executor
# without a state for the delay plus up to three ticks (the relay releases on a tick, the delivery, the executor's
# clock), so an 80 ms delay needs more than 20 ms of margin to be ridden through; 150 ms stays above it.
# It then runs free until the next command at `speed` × real time: 1.0 here (4.0 in sim_lab.yaml). At 4.0 a process
# lagging 25-30 ms under load while the simulator ran free saw the simulated time pass the staleness limit without a
# state, and a ride-through (drops, jitter) stopped: seen under the full test suite and with two labs at once. The cost:
# teaching and the moves between starts run at real time, and the taught model differs more from run to run (some
# approach the target faster and overshoot it after CONVERGED: final errors up to 1.8 mm unperturbed, 11 mm under a
# 30 ms delay were seen).
#
#   PBD_PERTURB_SCHEDULE=FILE  another schedule (default config/perturbations/recovery.yaml, relative to the
#                              launcher's working directory)
name: sim_lab_perturb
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
                  max_state_age_s: 0.12, horizon_s: 0.1 }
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
        params: { robot_id: ur10, dataset: arc, dataset_dir: sim_lab_perturb_output/datasets, segmentation: manual,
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
        params: { objective: mse, stability: parametrised, k: 3, threads: 1, model_dir: sim_lab_perturb_output/models }
  - name: lab
    machine: lab_pc
    restart: never
    ends_launch: true
    clock: topic
    components:
      - type: lab_runner
        name: runner
        params: { robot_id: ur10, report_dir: sim_lab_perturb_output, exit_when_done: true, wait_for_restart_s: 5.0,
                  start_offsets: [0.05, -0.04, 0.0, 0.05, -0.04, 0.0, 0.05, -0.04, 0.0, 0.05, -0.04, 0.0, 0.05, -0.04, 0.0,
                                  0.05, -0.04, 0.0, 0.05, -0.04, 0.0, 0.05, -0.04, 0.0, 0.05, -0.04, 0.0, 0.05, -0.04, 0.0] }
  - name: perturb
    machine: lab_pc
    restart: never
    clock: topic
    components:
      - type: perturbation_injector
        name: injector
        params: { robot_id: ur10, schedule: "${PBD_PERTURB_SCHEDULE:-config/perturbations/recovery.yaml}",
                  relay_in: [robot/state], relay_out: [perturb/robot/state], report_dir: sim_lab_perturb_output }
