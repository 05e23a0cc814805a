<?xml version="1.0" encoding="UTF-8"?>
<!-- QoS profiles of the late-joiner integration test: reliable transient-local, with a full history (keep
     the last 10) and with only the last sample (keep-last 1). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="itest_latched_all_writer">
    <qos>
      <reliability><kind>RELIABLE</kind></reliability>
      <durability><kind>TRANSIENT_LOCAL</kind></durability>
    </qos>
    <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos></topic>
  </data_writer>
  <data_reader profile_name="itest_latched_all_reader">
    <qos>
      <reliability><kind>RELIABLE</kind></reliability>
      <durability><kind>TRANSIENT_LOCAL</kind></durability>
    </qos>
    <topic><historyQos><kind>KEEP_LAST</kind><depth>10</depth></historyQos></topic>
  </data_reader>
  <data_writer profile_name="itest_latched_last_writer">
    <qos>
      <reliability><kind>RELIABLE</kind></reliability>
      <durability><kind>TRANSIENT_LOCAL</kind></durability>
    </qos>
    <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
  </data_writer>
  <data_reader profile_name="itest_latched_last_reader">
    <qos>
      <reliability><kind>RELIABLE</kind></reliability>
      <durability><kind>TRANSIENT_LOCAL</kind></durability>
    </qos>
    <topic><historyQos><kind>KEEP_LAST</kind><depth>1</depth></historyQos></topic>
  </data_reader>
</profiles>
