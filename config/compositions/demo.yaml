# The embedded default composition of `pbd launch` (compiled into the binary at configure time, so this file
# is the one source). An example source feeding an example sink in another process.
name: demo
dds:
  domain: 0
  discovery: multicast
  lease_announcement_s: 0.5
machines:
  local: { address: 127.0.0.1 }
processes:
  - name: producer
    machine: local
    restart: on-failure
    components:
      - { type: example_source, name: source }
  - name: consumer
    machine: local
    restart: on-failure
    components:
      - { type: example_sink, name: sink }
