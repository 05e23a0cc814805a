# expect: 10 processes[1].components[0].remap.in | topic `lab/b`: reader snk.in expects pbd::msg::A but writer other.out writes pbd::msg::B
processes:
  - name: p
    components:
      - { type: ctest_other_source, name: other, remap: { out: lab/b } }
  - name: q
    components:
      - name: snk
        type: ctest_sink
        remap: { in: lab/b }
