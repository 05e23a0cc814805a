# expect: 5 processes[0].components[0].params.count | parameter `count` expects an integer (no fraction), got `2.5`
processes:
  - name: p
    components:
      - { type: ctest_source, params: { count: 2.5 } }
