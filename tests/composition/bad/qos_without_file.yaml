# expect: 5 processes[0].components[0].qos.out | QoS profile `fast` given but the composition names no QoS file (dds.qos)
processes:
  - name: p
    components:
      - { type: ctest_source, qos: { out: fast } }
