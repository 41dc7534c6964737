<?xml version="1.0" encoding="UTF-8"?>
<!-- The project's default Cyclone DDS configuration: loopback only, no multicast, unicast discovery of peers on
     127.0.0.1. Every process of the project uses it unless told otherwise. Cyclone DDS 0.10 still binds the
     participant's two unicast receive sockets to 0.0.0.0 (no setting changes that): see host/dds/README.md. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="lo"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
      <EnableMulticastLoopback>false</EnableMulticastLoopback>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="127.0.0.1"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
