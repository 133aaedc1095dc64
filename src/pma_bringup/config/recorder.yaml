# Defaults of the recorder node (pma_bringup/recorder_node.py).
recorder:
  ros__parameters:
    # Bag directory (created; must not exist or be empty). strftime patterns expand to the
    # start time, as ros2 bag record names its bags.
    output_dir: "rosbag2_%Y_%m_%d-%H_%M_%S"
    # Topics to record (docs/interfaces.md). Relative names resolve in the recorder's namespace.
    # A topic outside the contract may be given as NAME:pkg/msg/Type, or by name only: its type
    # and QoS then come from its publishers once they appear.
    topics:
    - joint_states
    - imu/scapula
    - imu/humerus
    - pma/pressure_command
    - pma/pressure
    - pma/tension_command
    - joint_torque_command
    - reference_trajectory
    - sim/ground_truth/joint_states
    - sim/ground_truth/end_point
    - pma/markers
    - /clock
    - /diagnostics
    - robot_description
    storage: mcap
    # The bag is split into one complete .mcap file per period: after a crash (SIGKILL, power
    # loss of the process) at most this much is lost.
    flush_period_s: 1.0
    # Stop and finalize the bag after this long (wall clock); 0 = record until stopped.
    max_duration_s: 0.0
    # Refuse to start (and stop cleanly, with an error) below this much free disk space.
    min_free_space_mb: 100.0
    # Subscription queue depth: how far the writer may fall behind without losing messages.
    queue_depth: 1000
