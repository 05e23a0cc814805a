# expect: 3 dds.domain | value 233 is above the maximum 232
dds:
  domain: 233
processes:
  - name: p
    components: [{ type: ctest_source }]
