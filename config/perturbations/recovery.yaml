# The recovery scenario set (issue 10 item 6), one per execution of config/compositions/sim_lab_perturb.yaml (all from
# the same start). The executor's staleness limit there is max_state_age_s = 0.12 s. `pbd recovery` runs it.
# Person scenarios (a person walking in and out, reaching toward the tool) need the safety monitor and `pbd scene`
# (branch safety3): the injector already reads safety/status and reports the minimum separation and the TCP speed
# when closest; their entries come with that branch.
name: recovery
events:
  # execution 0: no perturbation (the baseline)
  - name: push_mid_path
    execution: 1
    kind: push
    at: { progress: 0.5 }
    displacement: [0.0, 0.0, 0.03]
    max_deviation_m: 0.06
  - name: target_jump
    execution: 2
    kind: target_jump
    at: { progress: 0.4 }
    offset: [0.03, 0.03, 0.0]
  - name: state_delay_30ms
    execution: 3
    kind: delay
    at: { time_s: 0.2 }
    topic: robot/state
    delay_s: 0.03
    duration_s: 10
  - name: state_delay_80ms
    execution: 4
    kind: delay
    at: { time_s: 0.2 }
    topic: robot/state
    delay_s: 0.08
    duration_s: 10
  - name: state_drop_20pct
    execution: 5
    kind: drop
    at: { time_s: 0.2 }
    topic: robot/state
    probability: 0.2
    duration_s: 10
    seed: 20
  - name: state_delay_150ms
    execution: 6
    kind: delay
    at: { time_s: 0.5 }
    topic: robot/state
    delay_s: 0.15
    duration_s: 0.5
    expect: stop_until_started
    restart_after_s: 1.0
  - name: state_stall_300ms
    execution: 7
    kind: stall
    at: { progress: 0.3 }
    topic: robot/state
    duration_s: 0.3
    expect: stop_until_started
    restart_after_s: 1.0
  - name: force_push
    execution: 8
    kind: force
    at: { progress: 0.3 }
    velocity: [0.0, 0.0, 0.1]
    duration_s: 0.3
  - name: state_jitter_10_50ms
    execution: 9
    kind: jitter
    at: { time_s: 0.2 }
    topic: robot/state
    delay_s: 0.01
    jitter_s: 0.04
    duration_s: 10
    seed: 9
