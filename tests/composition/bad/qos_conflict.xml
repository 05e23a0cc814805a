<?xml version="1.0" encoding="UTF-8"?>
<!-- Profiles whose writer and reader cannot match (tests/composition/bad/qos_profile_conflict.yaml). -->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="exclusive.writer">
      <qos>
        <ownership><kind>EXCLUSIVE</kind></ownership>
        <deadline><period><sec>1</sec></period></deadline>
      </qos>
    </data_writer>
    <data_reader profile_name="shared.reader">
      <qos>
        <reliability><kind>RELIABLE</kind></reliability>
        <deadline><period><sec>0</sec><nanosec>500000000</nanosec></period></deadline>
      </qos>
    </data_reader>
  </profiles>
</dds>
