<?xml version="1.0" encoding="UTF-8"?>
<!--
  Fast DDS defaults for the stack, loaded through FASTRTPS_DEFAULT_PROFILES_FILE
  (thor_wbc.ros.env.apply_local_ros_defaults sets it unless the user already has one).

  Reliable writers repair lost samples only after a heartbeat. Fast DDS's default period
  is 3 s, but a 500 Hz stream keeps just 0.5 s of history (depth 250, thor_wbc/ros/qos.py),
  so a burst dropped in transport (e.g. a reader's shared-memory port queue overflowing
  while the 2-core machine is busy) was gone before the reader could ask for it: the bag
  recorder lost a few samples per run. A 0.1 s period repairs them from history.
  Only the writer timing is set here: transports and discovery stay as the rmw configures
  them (localhost only, see env.py).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <data_writer profile_name="thor_default_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>100000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
