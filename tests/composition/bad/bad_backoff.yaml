# expect: 4 processes[0].restart.backoff_max_s | backoff_max_s 0.1 s is below backoff_initial_s 2 s
processes:
  - name: p
    restart: { when: on-failure, backoff_initial_s: 2, backoff_max_s: 0.1 }
    components: [{ type: ctest_source }]
