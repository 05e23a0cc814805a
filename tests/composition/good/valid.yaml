# A valid composition over the test component types (registered by the test, see composition_tests.cpp).
name: valid-test
dds:
  domain: 150
  discovery: unicast
  lease_announcement_s: 0.25
machines:
  robot-pc: { address: 127.0.0.1 }
  vision-pc: { address: 127.0.0.2 }
processes:
  - name: control
    machine: robot-pc
    restart: { when: always, max_restarts: 3, window_s: 10, backoff_initial_s: 0.1, backoff_max_s: 1 }
    components:
      - type: ctest_source
        name: src
        params: { rate_hz: 250, mode: fast, gains: [1, 2.5], tags: [a, b] }
        remap: { out: lab/samples }
      - type: ctest_sink
        name: snk
        remap: { test/samples: lab/samples }
  - name: vision
    machine: vision-pc
    restart: never
    components:
      - { type: ctest_source, name: src2, params: { count: 7, enabled: false } }
      - { type: ctest_sink, name: snk2 }
