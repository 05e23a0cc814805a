# `pbd launch` end to end (CTest composition_launch_e2e): example_source → example_sink in two processes.
# The sink writes its report (relative to the test's working directory) when it has every sample.
name: launch-e2e
dds:
  domain: 151
  discovery: multicast
  lease_announcement_s: 0.2
processes:
  - name: producer
    restart: on-failure
    components:
      - type: example_source
        name: source
        params: { rate_hz: 50, count: 40, wait_for_readers: 1 }
  - name: consumer
    restart: on-failure
    components:
      - type: example_sink
        name: sink
        params: { expected_count: 40, expected_source: source, report: launch_e2e_report.yaml }
