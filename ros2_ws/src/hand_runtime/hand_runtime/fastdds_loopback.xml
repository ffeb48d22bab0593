<?xml version="1.0" encoding="UTF-8" ?>
<!-- The hand stack's default Fast DDS profile: every participant stays on this machine.
     UDPv4 only on 127.0.0.1 (no builtin transports, so no multicast on another interface),
     discovery by unicast to 127.0.0.1 across 50 participant indices (Fast DDS scans 4 by
     default, too few for a hand's dozen processes), plus shared memory, which is host-local.
     Opt in to the network with ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET or a profile of your
     own in FASTRTPS_DEFAULT_PROFILES_FILE. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <transport_descriptors>
    <transport_descriptor>
      <transport_id>hand_udp_loopback</transport_id>
      <type>UDPv4</type>
      <interfaceWhiteList>
        <address>127.0.0.1</address>
      </interfaceWhiteList>
      <maxInitialPeersRange>50</maxInitialPeersRange>
    </transport_descriptor>
    <transport_descriptor>
      <transport_id>hand_shm</transport_id>
      <type>SHM</type>
      <!-- room for a few 0.9 MB RGB-D frames: with the 512 KB default a best-effort
           reader got 2.5 of 15 images/s (measured), at 4 MB all of them -->
      <segment_size>4194304</segment_size>
    </transport_descriptor>
  </transport_descriptors>
  <participant profile_name="hand_loopback" is_default_profile="true">
    <rtps>
      <userTransports>
        <transport_id>hand_shm</transport_id>
        <transport_id>hand_udp_loopback</transport_id>
      </userTransports>
      <useBuiltinTransports>false</useBuiltinTransports>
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
    </rtps>
  </participant>
</profiles>
