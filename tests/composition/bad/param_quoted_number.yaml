# expect: 5 processes[0].components[0].params.count | expects an integer, got `12` (a quoted string)
processes:
  - name: p
    components:
      - { type: ctest_source, params: { count: "12" } }
