# expect: 5 - | YAML syntax error
processes:
  - name: p
    components: [{ type: ctest_source }
  - name: q
