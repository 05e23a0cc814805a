# The simulated lab, the main job (`pbd launch` without a file, `tools/run`): a simulated UR10 is taught by
# demonstration, a stable model is learned, and the arm executes it from new start poses, then the run ends with
# a report (a table per start, a PNG plot) and exits 0 by itself.
#
#   controller  ursim: the simulated UR10 controller on its own TCP ports, and the lab's clock (lockstep: every
#               other process runs on the simulated time and acknowledges each tick, so the machine's load
#               changes the wall time, not the motion)
#   control     ur10_bridge (RTDE/URScript client, exactly as for a real arm) + ds_policy_executor (inline on
#               robot/state: one command per state)
#   teach       scripted_teacher (a scripted person: freedrive, sim/hand, recorder/control) + demo_recorder
#   learn       preprocessor + trainer (the solve on the trainer's own thread)
#   lab         lab_runner: MOVE_JOINTS to each new start, EXECUTOR_START, waits for CONVERGED; the report. It then
#               ends its process (exit code 0: every execution converged), and `ends_launch: true` makes that
#               the end of the whole launch, on every machine.
#
# Two machines: `robot_pc` (the controller and the control process: the bridge talks to the controller over
# TCP on 127.0.0.1, as a bridge next to its arm) and `lab_pc` (teach, learn, lab). On one host, plain
# `pbd launch` runs both. Across two hosts (addresses, DDS domain and discovery from the environment):
#   robot PC:  PBD_ROBOT_PC=10.0.0.2 PBD_LAB_PC=10.0.0.3 pbd launch config/compositions/sim_lab.yaml --machine robot_pc
#   lab PC:    PBD_ROBOT_PC=10.0.0.2 PBD_LAB_PC=10.0.0.3 pbd launch config/compositions/sim_lab.yaml --machine lab_pc
# (PBD_LAB_DISCOVERY=unicast where multicast does not cross the network; PBD_LAB_DOMAIN=N for another domain;
# PBD_LAB_PORT_BASE=N shifts the simulated controller's TCP ports, e.g. for two labs on one host.)
# The report is written on the lab PC; when the lab ends, the lab PC's launcher tells the robot PC's launcher
# (topic system/launch) and both exit with the lab's exit code.
#
# Output: sim_lab_output/ in the working directory of the lab PC's launcher (datasets/, models/, report.md,
# report.csv, sim_lab.png).
name: sim_lab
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
                  max_state_age_s: 0.1, horizon_s: 0.1 }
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
        params: { robot_id: ur10, dataset: arc, dataset_dir: sim_lab_output/datasets, segmentation: manual,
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
        params: { objective: mse, stability: parametrised, k: 3, threads: 1, model_dir: sim_lab_output/models }
  - name: lab
    machine: lab_pc
    restart: never
    ends_launch: true
    clock: topic
    components:
      - type: lab_runner
        name: runner
        params: { robot_id: ur10, report_dir: sim_lab_output, exit_when_done: true }
