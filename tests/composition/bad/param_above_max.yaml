# expect: 5 processes[0].components[0].params.gains[1] | value 11 is above the maximum 10 of `gains`
processes:
  - name: p
    components:
      - { type: ctest_source, params: { gains: [1, 11] } }
