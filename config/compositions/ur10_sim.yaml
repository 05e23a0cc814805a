# A simulated UR10 lab on one machine: the simulated controller (`ursim`, the controller's own ports on
# 127.0.0.1) in one process and the UR10 bridge in another, exactly as the bridge would talk to a real arm.
#   pbd launch config/compositions/ur10_sim.yaml      # then, in another terminal:
#   pbd echo robot/state                              # 125 Hz RobotState of robot "ur10"
# The bridge comes up idle: nothing moves until robot/control START (see components/ur10/bridge/README.md).
name: ur10_sim
dds:
  domain: 0
  discovery: multicast
  lease_announcement_s: 0.5
machines:
  local: { address: 127.0.0.1 }
processes:
  - name: controller
    machine: local
    restart: on-failure
    components:
      - type: ursim
        name: ursim
        params: { robot_id: ur10, model: ur10, address: 127.0.0.1, speed: 1.0 }
  - name: robot
    machine: local
    restart: on-failure
    components:
      - type: ur10_bridge
        name: bridge
        params: { robot_id: ur10, model: ur10, host: 127.0.0.1, frequency: 125, connect_timeout_s: 10 }
