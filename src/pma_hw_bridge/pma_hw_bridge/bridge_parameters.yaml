# The `bridge` node's parameters: the one source of their types, defaults,
# descriptions and validation (generate_parameter_library's schema;
# pma_description/param_schema.py).
# config/<node>.yaml and the README's table are generated from it:
# `python3 -m pma_description.param_schema --write`. SI units, radians.
bridge:
  # dry_run | iio | modbus
  backend:
    type: string
    default_value: dry_run
    description: 'Valve output: dry_run (no device), iio (Linux IIO DAC/ADC in sysfs), modbus (Modbus
      TCP analog I/O module)'
    read_only: true
    validation:
      one_of<>:
      - [dry_run, iio, modbus]
  calibration_file:
    type: string
    default_value: ''
    description: 'Valve calibration YAML (channels, V per Pa, offsets, ranges, Modbus registers); empty:
      config/valves_vppm.yaml'
    read_only: true
  params_file:
    type: string
    default_value: ''
    description: 'Shoulder parameters YAML (p_max per muscle); empty: pma_description''s shoulder.yaml'
    read_only: true
  iio_device_path:
    type: string
    default_value: /sys/bus/iio/devices/iio:device0
    description: IIO device directory of the D/A outputs
    read_only: true
  iio_feedback_device_path:
    type: string
    default_value: ''
    description: 'IIO device directory of the A/D inputs (valve actual values); empty: iio_device_path'
    read_only: true
  modbus_host:
    type: string
    default_value: 127.0.0.1
    description: Modbus TCP I/O module address
    read_only: true
  modbus_port:
    type: int
    default_value: 502
    description: Modbus TCP port
    read_only: true
    validation:
      bounds<>: [1, 65535]
  modbus_unit:
    type: int
    default_value: 1
    description: Modbus unit (device) id
    read_only: true
    validation:
      bounds<>: [0, 255]
  modbus_timeout_s:
    type: double
    default_value: 0.05
    description: Modbus request timeout (s)
    read_only: true
    validation:
      bounds<>: [0.005, 5.0]
  # serial | topics | none
  imu_source:
    type: string
    default_value: serial
    description: 'Gyroscopes: serial (WitMotion protocol on two serial ports), topics (sensor_msgs/Imu
      from any driver), none (no attitude, no IMU watchdog)'
    read_only: true
    validation:
      one_of<>:
      - [serial, topics, none]
  scapula_serial_port:
    type: string
    default_value: /dev/ttyUSB0
    description: Serial device of the scapula sensor
    read_only: true
  scapula_serial_baud:
    type: int
    default_value: 115200
    description: Baud rate of the scapula sensor
    read_only: true
    validation:
      bounds<>: [1200, 4000000]
  humerus_serial_port:
    type: string
    default_value: /dev/ttyUSB1
    description: Serial device of the humerus sensor
    read_only: true
  humerus_serial_baud:
    type: int
    default_value: 115200
    description: Baud rate of the humerus sensor
    read_only: true
    validation:
      bounds<>: [1200, 4000000]
  scapula_imu_topic:
    type: string
    default_value: sensors/scapula/imu
    description: sensor_msgs/Imu topic of the scapula sensor (imu_source topics; best-effort subscription,
      matches any publisher)
    read_only: true
  humerus_imu_topic:
    type: string
    default_value: sensors/humerus/imu
    description: sensor_msgs/Imu topic of the humerus sensor
    read_only: true
  scapula_mounting_euler_xyz:
    type: double_array
    default_value: [0.0, 0.0, 0.0]
    description: Scapula sensor frame in the scapula frame, X-Y-Z Euler angles (rad, R = Rx Ry Rz)
    read_only: true
    per_element: euler_xyz
    validation:
      element_bounds<>: [-3.141592653589793, 3.141592653589793]
  humerus_mounting_euler_xyz:
    type: double_array
    default_value: [0.0, 0.0, 0.0]
    description: Humerus sensor frame in the humerus frame, X-Y-Z Euler angles (rad)
    read_only: true
    per_element: euler_xyz
    validation:
      element_bounds<>: [-3.141592653589793, 3.141592653589793]
  command_timeout_s:
    type: double
    default_value: 0.1
    description: Safe state when no valid pressure command arrives for this long (s)
    read_only: true
    validation:
      bounds<>: [0.005, 10.0]
  imu_timeout_s:
    type: double
    default_value: 0.1
    description: 'Safe state when a gyroscope gives no valid sample for this long (s); 0: no gyroscope
      watchdog'
    read_only: true
    validation:
      bounds<>: [0.0, 10.0]
  # 0.8 MPa in 8 ms (at most 0.5 MPa per 5 ms write): far faster than the valves' own step (a
  # 30 ms lag), so the limit bounds a jump without adding a lag the controller does not know.
  # 5e6 (0.8 MPa in 160 ms) rate-limited the controller's lead-compensated commands whenever
  # the arm moved fast (the vented arm falling at start-up) into a limit cycle between the
  # stops (pma_bringup test_hardware_launch.py: 28-300 recoveries in 2 runs of 3; 0-5 now).
  slew_rate_pa_s:
    type: double
    default_value: 100000000.0
    description: Largest pressure change per second of any valve (Pa/s)
    read_only: true
    validation:
      bounds<>: [1000.0, 1000000000.0]
  # vent | hold_pretension
  safe_state:
    type: string
    default_value: vent
    description: 'What the valves get on a fault or exit: vent (0 Pa) or hold_pretension (pretension_pa);
      an emergency stop always vents'
    read_only: true
    validation:
      one_of<>:
      - [vent, hold_pretension]
  pretension_pa:
    type: double_array
    default_value: [100000.0]
    description: 'Pretension pressure (Pa): one value, or one per muscle; never above the muscle''s
      p_max'
    read_only: true
    validation:
      element_bounds<>: [0.0, 800000.0]
  auto_resume:
    type: bool
    default_value: true
    description: 'After a watchdog fault clears, resume on a new command (ramping at the slew rate); false:
      only ~/reset leaves the safe state'
    read_only: true
  rate_hz:
    type: double
    default_value: 200.0
    description: 'Main loop rate: serial polling, slew limit, feedback, publishing (Hz)'
    read_only: true
    validation:
      bounds<>: [1.0, 2000.0]
  best_effort_qos:
    type: bool
    default_value: false
    description: Best-effort instead of reliable QoS on the state topics
    read_only: true
  # configure + activate at start; false: ros2 lifecycle set
  autostart:
    type: bool
    default_value: true
    description: 'Lifecycle: configure and activate at start-up, as a plain node starts; false: wait in
      UNCONFIGURED, valves untouched, for `ros2 lifecycle set /bridge configure`, then `activate`'
    read_only: true
