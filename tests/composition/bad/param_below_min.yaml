# expect: 8 processes[0].components[0].params.rate_hz | value 0 is below the minimum 1 [Hz] of `rate_hz`
processes:
  - name: p
    components:
      - type: ctest_source
        params:
          count: 3
          rate_hz: 0
