# expect: 5 processes[0].components[0].params.mode | value `medium` is not one of the choices of `mode`: fast, slow
processes:
  - name: p
    components:
      - { type: ctest_source, params: { mode: medium } }
