# expect: 3 dds.qos | QoS file `../qos/nowhere.xml` not found
dds:
  qos: ../qos/nowhere.xml
processes:
  - name: p
    components: [{ type: ctest_source }]
