# expect: 3 machines.pc.address | bad address `192.168.1.300`: expected an IPv4 address
machines:
  pc: { address: 192.168.1.300 }
processes:
  - name: p
    components: [{ type: ctest_source }]
