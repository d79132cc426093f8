<?xml version="1.0" encoding="UTF-8" ?>
<!--
  Fast DDS profile of twolink_reach_ros: every node of the package loads it (through
  FASTRTPS_DEFAULT_PROFILES_FILE) unless a profile of yours is set. Load it in every other
  process of the system too (your own goal publisher, ros2 topic pub) on a lossy network.

  It changes two things. First, a reliable writer's periodic heartbeat, 3 s by default, comes
  every 0.05 s while a reader has not acknowledged everything. A reader learns that it
  missed a sample only from a heartbeat (or from a later sample carrying one), so with
  3 s a verdict, a trajectory or a result lost on the network arrives 3 s late, 6 s if
  the heartbeat or the retransmission is lost as well; with 0.05 s, tens of ms late.
  The heartbeats stop once every reader has acknowledged, so an idle system sends none;
  a stream (joint states at 100 Hz) gets a heartbeat to each reliable reader every
  0.05 s, and once its history is full every sample carries one anyway.
  Second, a participant announces itself every 0.25 s instead of every 3 s. A process just
  started (a goal sent from the command line) learns of each running node only from that
  node's next announcement: with 3 s it discovered the server and the recorder 0 to 2.9 s
  after its start (12 runs here), one of them often a second after the other, and a goal
  sent in between is lost to the one not yet found; with 0.25 s, within 0.6 s (0.9 s once).
  The announcements are a few hundred bytes per peer; the lease stays 20 s.
  The ROS QoS of each topic (reliability, history, depth) is set in the code and is
  not touched here (rmw_fastrtps applies it over this profile).
-->
<dds xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <profiles>
    <participant profile_name="twolink_reach_ros_participant" is_default_profile="true">
      <rtps>
        <builtin>
          <discovery_config>
            <leaseAnnouncement>
              <sec>0</sec>
              <nanosec>250000000</nanosec>
            </leaseAnnouncement>
          </discovery_config>
        </builtin>
      </rtps>
    </participant>
    <data_writer profile_name="twolink_reach_ros_writer" is_default_profile="true">
      <times>
        <heartbeatPeriod>
          <sec>0</sec>
          <nanosec>50000000</nanosec>
        </heartbeatPeriod>
      </times>
    </data_writer>
  </profiles>
</dds>
