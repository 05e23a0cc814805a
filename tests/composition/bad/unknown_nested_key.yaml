# expect: 8 processes[0].components[0].parmas | unknown key `parmas`; allowed keys here: type, name, params, remap, qos
name: nested
processes:
  - name: p
    components:
      - type: ctest_source
        name: src
        parmas: { rate_hz: 10 }
