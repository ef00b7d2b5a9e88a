<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS settings of every node the wmds launcher starts (FASTRTPS_DEFAULT_PROFILES_FILE;
  a file the user names there instead is left alone). ROS QoS (reliability, durability,
  history, depth) still comes from the interface contract; this file sets only what ROS QoS
  cannot express. Why: docs/node-graph.md#transport.

  heartbeatPeriod: a reliable writer sends a heartbeat with every sample, so a sample the
  transport drops (a reader's shared-memory port is full while its process is not scheduled:
  a saturated machine) is noticed at the next sample. In lockstep there is no next sample - the
  partner waits for the dropped one - so only the periodic heartbeat repairs it: 3 s by default,
  longer than the plant's 1 s lockstep timeout and than the 0.05-0.2 s the writers' histories
  hold at 1 kHz (past that the sample is gone for good). 20 ms repairs it within one
  motion-control period.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="wmds_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>20000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
