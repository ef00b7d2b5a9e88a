<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS settings of every node the wmds launcher starts (FASTRTPS_DEFAULT_PROFILES_FILE;
  a file the user names there instead is left alone). ROS QoS (reliability, durability,
  history, depth) still comes from the interface contract; this file sets only what ROS QoS
  cannot express. Why: docs/node-graph.md#start-and-transport.

  User data over UDP, not shared memory: a shared-memory port is guarded by a process-shared
  mutex that does not survive its owner. A reader killed while its receive thread held it
  (SIGKILL, a crash) leaves every writer that sends to it waiting for that lock: a node of the
  graph then sat in publish() through the launcher's SIGINT and SIGTERM grace periods and was
  killed too. builtinTransports applies with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET (no
  shared-memory transport at all); with LOCALHOST,
  rmw_fastrtps installs its own shared-memory and UDP transports, and the default unicast
  locator makes these participants' readers announce UDP only (any address: the same file
  serves a graph spread over machines).

  heartbeatPeriod: a sample the transport drops below the reliability protocol (a reader's
  socket buffer overflows while its process is not scheduled: a saturated machine) is resent
  only after the writer's next periodic heartbeat: 3 s by default, longer than the plant's 1 s
  lockstep timeout and than a sample stays in its writer's history (the contract's depth, 1 s
  at 1 kHz; past that it is gone for good). 20 ms repairs it within a few steps.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="wmds_participant" is_default_profile="true">
    <rtps>
      <builtinTransports>UDPv4</builtinTransports>
      <defaultUnicastLocatorList>
        <locator>
          <udpv4/>
        </locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
  <data_writer profile_name="wmds_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod>
        <sec>0</sec>
        <nanosec>20000000</nanosec>
      </heartbeatPeriod>
    </times>
  </data_writer>
</profiles>
