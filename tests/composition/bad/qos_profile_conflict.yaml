# expect: 13 processes[1].components[0].qos.in | cannot match: ownership: the writer is exclusive, the reader shared (kinds must be equal)
# expect: 13 processes[1].components[0].qos.in | writer source.out (profile `exclusive.writer` (
# expect: 13 processes[1].components[0].qos.in | cannot match: deadline: the reader asks for a sample at least every 0.5 s, the writer offers only every 1 s
# expect: 14 processes[1].components[1].qos.in | QoS profile `exclusive.writer` is a data_writer profile but port `in` is an input
dds: { qos: qos_conflict.xml }
processes:
  - name: a
    components:
      - { type: ctest_source, name: source, qos: { out: exclusive.writer } }
  - name: b
    components:
      - type: ctest_sink
        qos: { in: shared.reader }
      - { type: ctest_sink, name: sink2, qos: { in: exclusive.writer }, remap: { in: test/other } }
