<?xml version="1.0" encoding="UTF-8" ?>
<!-- Fast DDS profile of an observer (the bag recorder, the live view) whose discovery is limited to this
     host, loaded through FASTRTPS_DEFAULT_PROFILES_FILE by tf_ros.transport.use_observer_transport
     (which also sets ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT for that process: under LOCALHOST
     rmw_fastrtps adds a shared-memory transport of its own). One UDPv4 transport on 127.0.0.1 only
     and no builtin transports: no shared memory, nothing beyond loopback. Discovery as rmw_fastrtps's
     LOCALHOST does it: a unicast metatraffic locator (so no multicast one is made) and 127.0.0.1 as
     the initial peer. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>tf_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="tf_observer" is_default_profile="true">
    <rtps>
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator>
            <udpv4>
              <address>127.0.0.1</address>
            </udpv4>
          </locator>
        </initialPeersList>
      </builtin>
      <defaultUnicastLocatorList>
        <locator>
          <udpv4>
            <address>127.0.0.1</address>
          </udpv4>
        </locator>
      </defaultUnicastLocatorList>
      <userTransports>
        <transport_id>tf_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
