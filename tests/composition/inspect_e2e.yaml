# `pbd topics / echo / status` end to end (CTest composition_inspect_e2e): a slow endless source and a sink.
name: inspect-e2e
dds:
  domain: 152
  lease_announcement_s: 0.2
processes:
  - name: producer
    components:
      - { type: example_source, name: source, params: { rate_hz: 20, payload_bytes: 8 } }
  - name: consumer
    components:
      - { type: example_sink, name: sink }
