<?xml version="1.0" encoding="UTF-8"?>
<!-- For viewers and recorders on other machines of a lab network. NOT used by the tests or by default.
     Copy it, put the lab interface name and the addresses of the machines that take part, and point the
     simulator and the viewers at it (hapticsim --dds-config FILE, or CYCLONEDDS_URI=file://FILE).
     Discovery stays unicast: list every peer; multicast stays off. -->
<CycloneDDS xmlns="https://cdds.io/config">
  <Domain Id="any">
    <General>
      <Interfaces>
        <NetworkInterface name="LAB_INTERFACE_NAME"/>
      </Interfaces>
      <AllowMulticast>false</AllowMulticast>
    </General>
    <Discovery>
      <ParticipantIndex>auto</ParticipantIndex>
      <MaxAutoParticipantIndex>30</MaxAutoParticipantIndex>
      <Peers>
        <Peer Address="SIMULATOR_HOST_ADDRESS"/>
        <Peer Address="VIEWER_HOST_ADDRESS"/>
      </Peers>
    </Discovery>
  </Domain>
</CycloneDDS>
