# Defaults of the `recorder` node (pma_bringup).
# Generated from pma_bringup/recorder_parameters.yaml by
# `python3 -m pma_description.param_schema --write`: edit the schema, not this file.
# A parameters file: copy it to override any of them (--params-file).
recorder:
  ros__parameters:
    # Bag directory to create (must not exist or be empty); strftime patterns expand to the start
    # time
    output_dir: rosbag2_%Y_%m_%d-%H_%M_%S
    # Topics to record: NAME or NAME:pkg/msg/Type; contract topics (docs/interfaces.md) need no
    # type
    topics: [joint_states, imu/scapula, imu/humerus, pma/pressure_command, pma/pressure, pma/tension_command, joint_torque_command, reference_trajectory, sim/ground_truth/joint_states, sim/ground_truth/end_point, pma/markers, /clock, /diagnostics, robot_description]
    # Bag storage plugin
    storage: mcap
    # Each period becomes one complete .mcap file: the most a crash can lose (s)
    flush_period_s: 1.0
    # Stop and finalize after this long, wall clock (s); 0 = until stopped
    max_duration_s: 0.0
    # Refuse to start, or stop with an error, below this much free disk space (MB)
    min_free_space_mb: 100.0
    # Subscription queue depth (messages the writer may lag behind)
    queue_depth: 1000
