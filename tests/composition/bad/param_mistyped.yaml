# expect: 7 processes[0].components[0].params.rate_hz | parameter `rate_hz` expects a number [Hz], got `fast`
processes:
  - name: p
    components:
      - type: ctest_source
        params:
          rate_hz: fast
