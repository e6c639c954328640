<?xml version="1.0" encoding="UTF-8" ?>
<!--
  The DDS participants of a dcsteer graph: shared memory and UDP on 127.0.0.1 only, nothing reachable from
  the network (docs/security.md). The launcher gives every process of the graph this file
  (FASTRTPS_DEFAULT_PROFILES_FILE) with ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT: under LOCALHOST the
  rmw of Jazzy appends a UDPv4 transport of its own on every interface (measured: sockets on 0.0.0.0 and on
  the external address). A participant with LOCALHOST and no profile (ros2 topic echo) still finds the graph
  through 127.0.0.1. `launch`, `sim` and `truck` derive a second file from this one for their option ros-interface.
-->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>dcsteer_shm</transport_id>
      <type>SHM</type>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>dcsteer_udp</transport_id>
      <type>UDPv4</type>
      <!-- participants of one host found through 127.0.0.1, as the rmw's LOCALHOST range finds them -->
      <maxInitialPeersRange>32</maxInitialPeersRange>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="dcsteer_participant" is_default_profile="true">
    <rtps>
      <!-- unicast discovery on loopback and no multicast locator at all -->
      <builtin>
        <metatrafficUnicastLocatorList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </metatrafficUnicastLocatorList>
        <initialPeersList>
          <locator><udpv4><address>127.0.0.1</address></udpv4></locator>
        </initialPeersList>
      </builtin>
      <userTransports>
        <transport_id>dcsteer_shm</transport_id>
        <transport_id>dcsteer_udp</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
    </rtps>
  </participant>
</profiles>
