"""
Topic and service names of the system and their message types (pure: no ROS).

Every name is relative, so that ``--ros-args -r __ns:=/left`` moves a whole
arm (server, simulator, recorder) into its own namespace; the nodes log the
names as they resolve. The keys of TOPIC_TYPES are the roles of the topics;
a recording's channels carry the resolved names, and a reader finds a role
by the end of the name (:func:`role_of`).
"""

GOAL_TOPIC = 'twolink/goal'
VERDICT_TOPIC = 'twolink/verdict'
TRAJECTORY_TOPIC = 'twolink/trajectory'
RESULT_TOPIC = 'twolink/result'
JOINT_STATES_TOPIC = 'joint_states'
STATUS_TOPIC = 'twolink/status'
CLOCK_TOPIC = 'clock'
MARKERS_TOPIC = 'twolink/markers'
STOP_SERVICE = 'twolink/stop'
#: Streamed targets (sensor_msgs/JointState, positions by name; the frame id names the
#: stream), up to 100 Hz: each replaces the last (control/stream.py).
TARGET_TOPIC = 'twolink/target'
#: The recorder's word that a file is closed (std_msgs/String, records.RecordedRecord): not
#: a topic of a run, so not recorded.
RECORDED_TOPIC = 'twolink/recorded'

#: Every topic of a run and its message type (what the recorder records).
TOPIC_TYPES = {
    GOAL_TOPIC: 'sensor_msgs/msg/JointState',
    VERDICT_TOPIC: 'std_msgs/msg/String',
    TRAJECTORY_TOPIC: 'trajectory_msgs/msg/JointTrajectory',
    RESULT_TOPIC: 'std_msgs/msg/String',
    JOINT_STATES_TOPIC: 'sensor_msgs/msg/JointState',
    STATUS_TOPIC: 'std_msgs/msg/String',
    CLOCK_TOPIC: 'rosgraph_msgs/msg/Clock',
    MARKERS_TOPIC: 'visualization_msgs/msg/MarkerArray',
    TARGET_TOPIC: 'sensor_msgs/msg/JointState',
}


#: The stream topics: messages stamped in the arm's clock, continuous. A recording
#: takes those stamped within a run's motion (the rest are event topics, found by
#: goal id). The markers are stamped like the joint state they draw.
STREAM_TOPICS = (
    JOINT_STATES_TOPIC,
    CLOCK_TOPIC,
    MARKERS_TOPIC,
)


def role_of(name: str) -> str | None:
    """
    Return the relative topic name (the role) that a resolved name ends with.

    ``/left/twolink/goal`` -> ``twolink/goal``; None for a topic of no role.
    The longest match wins, so ``/a/twolink/status`` is never ``clock``.
    """
    best: str | None = None
    for role in TOPIC_TYPES:
        if name == role or name.endswith('/' + role):
            if best is None or len(role) > len(best):
                best = role
    return best
