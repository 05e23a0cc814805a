# Per-component replacement: the simulated lab with the demonstrations played from files instead of taught on the
# robot. `demo_player` takes the place of scripted_teacher + demo_recorder on the same topics (demos/raw, then
# trainer/request); everything downstream is unchanged: preprocessor, trainer, executor, the simulated UR10.
#   tools/run                                       # the simulated lab first: writes sim_lab_output/datasets/arc
#   pbd launch config/compositions/replay_lab.yaml  # replays them: report in replay_lab_output/
name: replay_lab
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
        params: { robot_id: ur10, max_linear_speed: 0.25, max_linear_acceleration: 0.5, converged_tolerance: 0.0005,
                  max_state_age_s: 0.1, horizon_s: 0.1 }
  - name: player
    machine: local
    restart: never
    clock: topic
    components:
      - type: demo_player
        name: player
        params: { path: sim_lab_output/datasets/arc, dataset: arc, period_s: 0.1 }
  - name: learn
    machine: local
    restart: never
    clock: topic
    components:
      - type: preprocessor
        name: preprocessor
        params: { trim_speed: 0.02, min_demos: 3 }
      - type: trainer
        name: trainer
        params: { objective: mse, stability: parametrised, k: 3, threads: 1, model_dir: replay_lab_output/models }
  - name: lab
    machine: local
    restart: never
    ends_launch: true
    clock: topic
    components:
      - type: lab_runner
        name: runner
        params: { robot_id: ur10, report_dir: replay_lab_output, exit_when_done: true }
