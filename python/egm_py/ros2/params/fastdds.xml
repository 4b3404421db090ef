<?xml version="1.0" encoding="UTF-8" ?>
<!--
  egm's Fast DDS profile: shared memory with a 32 MiB segment per participant (Fast DDS's
  default is 0.5 MiB). With the default, a publisher of several PointCloud2 streams (egm's sim
  with four RGB-D cameras, or camera drivers on the robot) fills its segment, its samples are
  lost, and reliable topics such as /tf come back only at the next heartbeat, in bursts up to
  3 s late: AMCL then found no odometry at its scans' stamps. Measured on the moderate office
  (bringup, AS): /tf lag max 2.0 s -> 0.25 s, AMCL updates 25 -> 70, error median 0.08 -> 0.04 m.
  egm's nodes use it unless FASTDDS_DEFAULT_PROFILES_FILE is set (see docs/ros2.md).
-->
<dds xmlns="http://www.eprosima.com">
  <profiles>
    <transport_descriptors>
      <transport_descriptor>
        <transport_id>egm_shm</transport_id>
        <type>SHM</type>
        <segment_size>33554432</segment_size>
        <port_queue_capacity>4096</port_queue_capacity>
      </transport_descriptor>
      <transport_descriptor>
        <transport_id>egm_udp</transport_id>
        <type>UDPv4</type>
      </transport_descriptor>
    </transport_descriptors>
    <participant profile_name="egm_participant" is_default_profile="true">
      <rtps>
        <userTransports>
          <transport_id>egm_shm</transport_id>
          <transport_id>egm_udp</transport_id>
        </userTransports>
        <useBuiltinTransports>false</useBuiltinTransports>
      </rtps>
    </participant>
  </profiles>
</dds>
