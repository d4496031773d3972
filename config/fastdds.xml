<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the package's node processes (sma-levitation run, ros2 launch of the
  package's launch files, the tests and benchmarks), unless FASTRTPS_DEFAULT_PROFILES_FILE
  or FASTDDS_DEFAULT_PROFILES_FILE is set already. ROS QoS (history, reliability,
  durability) and ROS's discovery settings (range, static peers) still come from ROS.

  Participants: a new participant announces itself 5 times, 0.1 s apart (Fast DDS's
  default), then every 3 s. The nodes of a loop start over a second or two, so most of
  them were seen only at the next 3 s announcement. Announcing for the first 5 s instead
  lets them find each other as they come up.

  Writers: a reliable writer asks its readers to acknowledge once per heartbeat period;
  Fast DDS's default is 3 s. At 50 ms a node's last messages on its way out (the final
  diagnostics, the safe output) are acknowledged within a tenth of a second, and a lost
  sample is repaired as fast, instead of the shutdown waiting out its ack timeout (1 s).
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="sma_levitation_ros_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <initialAnnouncements>
            <count>50</count>
            <period>
              <sec>0</sec>
              <nanosec>100000000</nanosec>
            </period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
  <data_writer profile_name="sma_levitation_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
