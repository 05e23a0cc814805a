# Benchmark of the lab's control path at 500 Hz on the system clock (no lockstep: real time): a simulated UR10e
# (free-running), the bridge at 500 Hz, the executor (state-driven, inline), the learning components fed by
# demo_player from a recorded dataset (run `tools/run` first: sim_lab_output/datasets/arc), and one execution by
# the lab runner; the executor then holds the target (Converged: a zero command per state) until the end.
#   pbd launch config/compositions/bench_lab.yaml --duration 70
# (PBD_LAB_DOMAIN=N and PBD_LAB_PORT_BASE=N move it off domain 0 and the controller's standard ports, as in sim_lab.yaml.)
# Figures (docs/benchmarks.md): the executor logs the state -> command latency p50/p99/max at shutdown (inside its
# process: the bridge's receipt of the state to the executor's command), the simulator the same through bridge +
# executor at its sockets (state package flushed -> speedl / register command read; baseline: its step jitter), the
# bridge its states/commands, the runner the time from the last demonstration to the published model.
name: bench_lab
dds:
  domain: ${PBD_LAB_DOMAIN:-0}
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
        params: { robot_id: ur10, model: ur10e, address: 127.0.0.1, port_base: ${PBD_LAB_PORT_BASE:-0}, speed: 1.0, wait_for_commands: false,
                  clock: none, ground_truth_every: 0, measure_reply_latency: true }
  - name: control
    machine: local
    restart: never
    components:
      - type: ur10_bridge
        name: bridge
        params: { robot_id: ur10, model: ur10e, host: 127.0.0.1, port_base: ${PBD_LAB_PORT_BASE:-0}, frequency: 500, connect_timeout_s: 10,
                  max_linear_speed: 0.3, linear_acceleration: 1.0 }
      - type: ds_policy_executor
        name: executor
        params: { robot_id: ur10, arm: ur10e, max_linear_speed: 0.25, max_linear_acceleration: 0.5,
                  converged_tolerance: 0.0005, max_state_age_s: 0.1, horizon_s: 0.05 }
  - name: learn
    machine: local
    restart: never
    components:
      - type: demo_player
        name: player
        params: { path: sim_lab_output/datasets/arc, dataset: arc, period_s: 0.1 }
      - type: preprocessor
        name: preprocessor
        params: { trim_speed: 0.02, min_demos: 3 }
      - type: trainer
        name: trainer
        params: { objective: mse, stability: parametrised, k: 3, threads: 1, model_dir: bench_lab_output/models }
  - name: lab
    machine: local
    restart: never
    components:
      - type: lab_runner
        name: runner
        params: { robot_id: ur10, arm: ur10e, start_offsets: [0.05, -0.04, 0.0], report_dir: bench_lab_output, exit_when_done: false,
                  hold_last: true }
