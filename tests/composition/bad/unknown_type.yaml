# expect: 6 processes[0].components[0].type | unknown component type `ctest_sorce`; registered types:
# expect: 6 processes[0].components[0].type | ctest_source
processes:
  - name: p
    components:
      - type: ctest_sorce
