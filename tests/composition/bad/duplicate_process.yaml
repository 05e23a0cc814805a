# expect: 5 processes[1].name | duplicate process name `p` (first used at line 3)
processes:
  - name: p
    components: [{ type: ctest_source }]
  - name: p
    components: [{ type: ctest_sink }]
