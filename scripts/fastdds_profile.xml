<?xml version="1.0" encoding="UTF-8"?>
<!-- Fast DDS profile for regrasp: a 32 MiB shared-memory segment so that 300k-point
     clouds cross processes in tens of ms even on a loaded machine (docs/troubleshooting.md). -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>regrasp_shm</transport_id>
      <type>SHM</type>
      <segment_size>33554432</segment_size>
      <maxMessageSize>33554432</maxMessageSize>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>regrasp_udp</transport_id>
      <type>UDPv4</type>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="regrasp_participant" is_default_profile="true">
    <rtps>
      <!-- A participant killed without goodbye (kill -9) leaves the graph after
           4 s instead of the default 20 s, so nodes notice a dead peer quickly. -->
      <builtin>
        <discovery_config>
          <leaseDuration><sec>4</sec></leaseDuration>
          <leaseAnnouncement><sec>1</sec></leaseAnnouncement>
        </discovery_config>
      </builtin>
      <userTransports>
        <transport_id>regrasp_shm</transport_id>
        <transport_id>regrasp_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
