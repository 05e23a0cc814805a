# expect: 9 processes[1].components[1] | duplicate component name `ctest_source` (first used at line 5, key `processes[0].components[0]`)
processes:
  - name: a
    components:
      - { type: ctest_source }
  - name: b
    components:
      - { type: ctest_sink }
      - { type: ctest_source }
