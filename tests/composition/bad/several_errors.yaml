# expect: 7 dds.domain | value -1 is below the minimum 0
# expect: 10 machines.pc.address | bad address `localhost`
# expect: 14 processes[0].components[0].params.rate_hz | above the maximum 500 [Hz]
# expect: 15 processes[0].components[1].type | unknown component type `nope`
# expect: 17 processes[1].machine | unknown machine `elsewhere`
dds:
  domain: -1
  discovery: multicast
machines:
  pc: { address: localhost }
processes:
  - name: p
    components:
      - { type: ctest_source, params: { rate_hz: 1000 } }
      - { type: nope }
  - name: q
    machine: elsewhere
    components: [{ type: ctest_sink, name: late_sink }]
