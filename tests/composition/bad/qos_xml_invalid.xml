<?xml version="1.0" encoding="UTF-8"?>
<dds>
  <profiles>
    <data_writer profile_name="w">
      <qos>
        <reliability><kind>SOMETIMES</kind></reliability>
        <representation><value>XCDR2</value></representation>
      </qos>
    </data_writer>
  </profiles>
</dds>
