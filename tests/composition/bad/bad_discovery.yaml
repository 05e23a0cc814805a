# expect: 3 dds.discovery | unknown discovery mode `broadcast`; allowed: multicast, unicast, server
dds:
  discovery: broadcast
processes:
  - name: p
    components: [{ type: ctest_source }]
