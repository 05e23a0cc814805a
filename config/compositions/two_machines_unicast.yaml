# Two machines without multicast: every participant gets the machines' addresses as initial peers and a
# unicast metatraffic locator on its own machine's address. Run on each machine:
#   pbd launch config/compositions/two_machines_unicast.yaml --machine robot-pc
#   pbd launch config/compositions/two_machines_unicast.yaml --machine vision-pc
# (on one host, `pbd launch FILE` runs both; 127.0.0.x addresses are all local.)
name: two-machines-unicast
dds:
  domain: 21
  discovery: unicast
  lease_announcement_s: 0.5
machines:
  robot-pc: { address: 127.0.0.1 }
  vision-pc: { address: 127.0.0.1 }
processes:
  - name: producer
    machine: robot-pc
    restart: { when: on-failure, max_restarts: 5, window_s: 60, backoff_initial_s: 0.2, backoff_max_s: 5 }
    components:
      - type: example_source
        name: source
        params: { rate_hz: 20, payload_bytes: 64 }
        remap: { out: lab/samples }
  - name: consumer
    machine: vision-pc
    restart: always
    components:
      - type: example_sink
        name: sink
        remap: { in: lab/samples }
