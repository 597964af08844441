<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The Fast DDS profile of every colcos process (colcos_interfaces_py.dds.use_profile points
  FASTRTPS_DEFAULT_PROFILES_FILE here unless you set it yourself). ROS QoS (reliability,
  durability, history) still come from colcos_interfaces_py.qos; this only sets how fast a
  reliable writer repairs a lost sample.

  Why: Fast DDS's default heartbeat period is 3 s, so a sample lost on the way (UDP, e.g.
  while a 6 MB pheromone image floods a subscriber's socket) is re-sent only up to 3 s
  later. In a lockstep run that stalls the loop past the arena's 2 s response timeout
  (robots wrongly marked unresponsive) and lets a recorder fall more than the 100-sample
  history behind (messages missing from the bag). A 100 ms heartbeat and immediate
  acknowledgements repair a loss within about 0.1 s. docs/interfaces.md, "Transport".
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <data_writer profile_name="colcos_writer" is_default_profile="true">
    <times>
      <heartbeatPeriod><sec>0</sec><nanosec>100000000</nanosec></heartbeatPeriod>
      <nackResponseDelay><sec>0</sec><nanosec>0</nanosec></nackResponseDelay>
    </times>
  </data_writer>
  <data_reader profile_name="colcos_reader" is_default_profile="true">
    <times>
      <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
