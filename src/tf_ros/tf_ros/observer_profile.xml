<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of an observer (the bag recorder, the live view) under
     ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, loaded through FASTRTPS_DEFAULT_PROFILES_FILE by
     tf_ros.transport.use_observer_transport. There rmw_fastrtps sets the participant's transports
     itself (UDPv4 on 127.0.0.1 and shared memory) and FASTDDS_BUILTIN_TRANSPORTS is not read; this
     profile gives the participant's endpoints UDP loopback locators only, so no shared-memory input
     port of this process exists for a writer to lock. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="tf_observer" is_default_profile="true">
    <rtps>
      <defaultUnicastLocatorList>
        <locator>
          <udpv4>
            <address>127.0.0.1</address>
          </udpv4>
        </locator>
      </defaultUnicastLocatorList>
    </rtps>
  </participant>
</profiles>
