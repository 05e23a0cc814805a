# expect: 5 processes[0].ends_launch | expected true or false (true: this process ending ends the launch), got `yes please`
processes:
  - name: p
    restart: never
    ends_launch: yes please
    components: [{ type: ctest_source }]
