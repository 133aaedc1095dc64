# The `recorder` node's parameters: the one source of their types, defaults,
# descriptions and validation (generate_parameter_library's schema;
# pma_description/param_schema.py).
# config/<node>.yaml and the README's table are generated from it:
# `python3 -m pma_description.param_schema --write`. SI units, radians.
recorder:
  # Bag directory (created; must not exist or be empty). strftime patterns expand to the
  # start time, as ros2 bag record names its bags.
  output_dir:
    type: string
    default_value: rosbag2_%Y_%m_%d-%H_%M_%S
    description: Bag directory to create (must not exist or be empty); strftime patterns expand to the
      start time
    read_only: true
  # Topics to record (docs/interfaces.md). Relative names resolve in the recorder's namespace.
  # A topic outside the contract may be given as NAME:pkg/msg/Type, or by name only: its type
  # and QoS then come from its publishers once they appear.
  topics:
    type: string_array
    default_value: [joint_states, imu/scapula, imu/humerus, pma/pressure_command, pma/pressure, pma/tension_command,
      joint_torque_command, reference_trajectory, sim/ground_truth/joint_states, sim/ground_truth/end_point,
      pma/markers, /clock, /diagnostics, robot_description]
    description: 'Topics to record: NAME or NAME:pkg/msg/Type; contract topics (docs/interfaces.md)
      need no type'
    read_only: true
  storage:
    type: string
    default_value: mcap
    description: Bag storage plugin
    read_only: true
    validation:
      one_of<>:
      - [mcap]
  # The bag is split into one complete .mcap file per period: after a crash (SIGKILL, power
  # loss of the process) at most this much is lost.
  flush_period_s:
    type: double
    default_value: 1.0
    description: 'Each period becomes one complete .mcap file: the most a crash can lose (s)'
    read_only: true
    validation:
      bounds<>: [0.05, 3600.0]
  # Stop and finalize the bag after this long (wall clock); 0 = record until stopped.
  max_duration_s:
    type: double
    default_value: 0.0
    description: Stop and finalize after this long, wall clock (s); 0 = until stopped
    read_only: true
    validation:
      bounds<>: [0.0, 10000000.0]
  # Refuse to start (and stop cleanly, with an error) below this much free disk space.
  min_free_space_mb:
    type: double
    default_value: 100.0
    description: Refuse to start, or stop with an error, below this much free disk space (MB)
    read_only: true
    validation:
      bounds<>: [0.0, 1000000000.0]
  # Subscription queue depth: how far the writer may fall behind without losing messages.
  queue_depth:
    type: int
    default_value: 1000
    description: Subscription queue depth (messages the writer may lag behind)
    read_only: true
    validation:
      bounds<>: [1, 100000]
