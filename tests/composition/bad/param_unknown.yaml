# expect: 7 processes[0].components[0].params.rate | unknown parameter `rate` of component type `ctest_source`; declared parameters: rate_hz, count
processes:
  - name: p
    components:
      - type: ctest_source
        params:
          rate: 10
