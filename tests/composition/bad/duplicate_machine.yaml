# expect: 4 machines.pc | duplicate key `pc` (first given at line 3)
machines:
  pc: { address: 127.0.0.1 }
  pc: { address: 127.0.0.2 }
processes:
  - { name: p, machine: pc, components: [{ type: ctest_source }] }
