# A real UR10 / UR10e (or `pbd ursim`) on DDS: the ur10_bridge publishes robot/state at the controller rate
# and takes robot/cmd_twist, robot/cmd_joint_velocity and robot/control. The robot's address and the rest
# are environment variables with defaults (the loader expands ${NAME:-default}; see composition/README.md):
#
#   PBD_ROBOT_HOST=192.168.56.101 pbd launch config/compositions/ur10_real.yaml
#   PBD_ROBOT_HOST=192.168.56.101 PBD_ROBOT_MODEL=ur10e PBD_ROBOT_HZ=500 pbd launch config/compositions/ur10_real.yaml
#   pbd launch config/compositions/ur10_real.yaml          # `pbd ursim` on this machine (127.0.0.1)
#
# then `pbd echo robot/state --domain 30`, `pbd robot status --domain 30`, `pbd robot start --domain 30`.
# The controller's ports (29999, 30001-30004) have no authentication: keep the robot and this machine on
# their own network segment.
name: ur10-real
dds:
  domain: ${PBD_DOMAIN:-30}
  discovery: multicast
  lease_announcement_s: 0.5
machines:
  robot-pc: { address: 127.0.0.1 }
processes:
  - name: robot
    machine: robot-pc
    restart: on-failure
    on_component_error: recover     # connection loss: the bridge fails, recovery reconnects it idle
    recovery: { max_attempts: 1000, window_s: 600, backoff_initial_s: 0.5, backoff_max_s: 5 }
    components:
      - type: ur10_bridge
        name: ur10
        params:
          robot_id: ${PBD_ROBOT_ID:-ur10}
          host: ${PBD_ROBOT_HOST:-127.0.0.1}
          port_base: ${PBD_ROBOT_PORT_BASE:-0}      # a simulator on shifted ports (`pbd ursim --port-base N`)
          model: ${PBD_ROBOT_MODEL:-ur10}           # ur10 (CB3, 125 Hz) or ur10e (e-Series, up to 500 Hz)
          frequency: ${PBD_ROBOT_HZ:-125}
          command_path: ${PBD_COMMAND_PATH:-rtde_registers}   # or script_lines (docs/benchmarks.md)
          connect_timeout_s: 5
          max_linear_speed: 0.25
          max_angular_speed: 1.0
