<?xml version="1.0"?>
<dds>
  <profiles>
    <data_writer profile_name="w">
  </profiles>
</dds>
