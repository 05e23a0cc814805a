# Two machines with a Fast DDS discovery server: `pbd launch --machine robot-pc` starts
# `fastdds discovery -i 0 -l 127.0.0.1 -p 11811` first (and stops it last); every participant is a client
# of it. Run on each machine:
#   pbd launch config/compositions/two_machines_server.yaml --machine robot-pc
#   pbd launch config/compositions/two_machines_server.yaml --machine vision-pc
name: two-machines-server
dds:
  domain: 22
  discovery: server
  server: { machine: robot-pc, port: 11811 }
  lease_announcement_s: 0.5
machines:
  robot-pc: { address: 127.0.0.1 }
  vision-pc: { address: 127.0.0.1 }
processes:
  - name: producer
    machine: robot-pc
    components:
      - { type: example_source, name: source, params: { rate_hz: 20 } }
  - name: consumer
    machine: vision-pc
    components:
      - { type: example_sink, name: sink }
