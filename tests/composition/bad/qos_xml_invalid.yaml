# expect: 5 dds.qos | QoS file
# expect: 5 dds.qos | qos_xml_invalid.xml:6: reliability kind `SOMETIMES` is not one of BEST_EFFORT, RELIABLE
# expect: 5 dds.qos | qos_xml_invalid.xml:7: profile `w`: <representation> is not accepted by Fast DDS 2.9's XML parser
dds:
  qos: qos_xml_invalid.xml
processes:
  - name: a
    components: [{ type: ctest_source }]
