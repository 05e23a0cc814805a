# expect: 7 processes[0].machine | unknown machine `vision`; machines: robot, laptop
machines:
  robot: { address: 127.0.0.1 }
  laptop: { address: 127.0.0.1 }
processes:
  - name: p
    machine: vision
    components: [{ type: ctest_source }]
