# expect: 5 processes[0].components[0] | required input snk.in (pbd::msg::A) has no writer: nobody in the composition writes topic `test/samples`
processes:
  - name: p
    components:
      - { type: ctest_sink, name: snk }
