# expect: 4 processes[0].restart | `ends_launch: true` needs a process that ends: `restart: always` restarts it after every exit
processes:
  - name: runner
    restart: always
    ends_launch: true
    components: [{ type: ctest_source }]
