# expect: 3 dds.qos | qos_xml_broken.xml:4: not valid XML
dds:
  qos: qos_xml_broken.xml
processes:
  - name: a
    components: [{ type: ctest_source }]
