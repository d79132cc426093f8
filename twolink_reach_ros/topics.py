"""Topic names of the system and their message types (pure: no ROS import)."""

GOAL_TOPIC = '/twolink/goal'
VERDICT_TOPIC = '/twolink/verdict'
TRAJECTORY_TOPIC = '/twolink/trajectory'
JOINT_STATES_TOPIC = '/joint_states'
STATUS_TOPIC = '/twolink/status'
CLOCK_TOPIC = '/clock'

#: Every topic of a run and its message type (what the recorder records).
TOPIC_TYPES = {
    GOAL_TOPIC: 'sensor_msgs/msg/JointState',
    VERDICT_TOPIC: 'std_msgs/msg/String',
    TRAJECTORY_TOPIC: 'trajectory_msgs/msg/JointTrajectory',
    JOINT_STATES_TOPIC: 'sensor_msgs/msg/JointState',
    STATUS_TOPIC: 'std_msgs/msg/String',
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
}
