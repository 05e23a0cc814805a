# expect: 7 processes[0].components[0].remap.output | remap of unknown port or topic `output` of component type `ctest_source`; ports: out (test/samples)
processes:
  - name: p
    components:
      - type: ctest_source
        remap:
          output: lab/samples
