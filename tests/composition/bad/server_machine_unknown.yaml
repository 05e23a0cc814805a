# expect: 5 dds.server.machine | unknown discovery server machine `hub`; machines: pc
dds:
  discovery: server
  server:
    machine: hub
    port: 11811
machines:
  pc: { address: 127.0.0.1 }
processes:
  - name: p
    components: [{ type: ctest_source }]
