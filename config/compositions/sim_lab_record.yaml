# The simulated lab (sim_lab.yaml, same processes and parameters) recorded: a `recording` process with the
# `mcap_recorder` component writes every topic of the run to sim_lab_output/sim_lab.mcap (zstd, omgidl schemas;
# `pbd bag info sim_lab_output/sim_lab.mcap`, Foxglove Studio, `pbd replay`). The recorder is active from the
# start of the launch to its end (the lab runner ends the launch); RECORDING_* on recording/control pauses,
# stops or splits it. The processes after `recording` are sim_lab.yaml's, unchanged (tests/bag checks it), so
# the same environment variables apply (PBD_LAB_DOMAIN, PBD_LAB_PORT_BASE, the two machines).
#
#   pbd launch config/compositions/sim_lab_record.yaml
name: sim_lab_record
dds:
  domain: ${PBD_LAB_DOMAIN:-0}
  discovery: ${PBD_LAB_DISCOVERY:-multicast}
  lease_announcement_s: 0.5
machines:
  robot_pc: { address: ${PBD_ROBOT_PC:-127.0.0.1} }
  lab_pc: { address: ${PBD_LAB_PC:-127.0.0.1} }
processes:
  - name: recording
    machine: lab_pc
    restart: never
    components:
      - type: mcap_recorder
        name: bag_recorder
        params: { output: sim_lab_output/sim_lab.mcap, overwrite: true, compression: zstd }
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
