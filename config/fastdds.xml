<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of the package's node processes (sma-levitation run, ros2 launch of the
  package's launch files, the tests and benchmarks), unless FASTRTPS_DEFAULT_PROFILES_FILE
  or FASTDDS_DEFAULT_PROFILES_FILE is set already.

  A reliable writer asks its readers to acknowledge every heartbeat period; Fast DDS's
  default is 3 s. At 50 ms, a node's last messages on its way out (the final diagnostics,
  the safe output) are acknowledged within a tenth of a second and a lost sample is
  repaired as fast, instead of the shutdown waiting out its ack timeout (1 s).
  ROS QoS (history, reliability, durability) still comes from the nodes.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="sma_levitation_ros_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>50000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
