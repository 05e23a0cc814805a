# expect: 4 processes[0].restart | unknown restart policy `sometimes`; allowed: never, on-failure, always
processes:
  - name: p
    restart: sometimes
    components: [{ type: ctest_source }]
